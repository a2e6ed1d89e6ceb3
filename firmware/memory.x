/* QEMU's mps2-an386 (Cortex-M4): 4 MiB of SSRAM for code, 4 MiB for data. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
