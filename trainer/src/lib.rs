//! The trainer: OPGD (the paper's method), DDPG (its baseline) and TD3 in
//! tch (libtorch), on the embedded simulator or any SCR server, exporting the
//! model file the runtime drives with.
//!
//! * [`env`]: Gymnasium-style environments over the SCR sensor stream;
//! * [`agent`]: what the algorithms share (config, networks, interface);
//! * [`opgd`], [`ddpg`], [`td3`]: one algorithm per file, readable top to
//!   bottom;
//! * [`nets`], [`replay`], [`noise`], [`average`]: the shared pieces;
//! * [`train`]: the loop, metrics, checkpoints, export;
//! * [`eval`]: driving an exported model with the runtime;
//! * [`grad_fit`]: whether OPGD's f_grad can follow its critic, measured
//!   from a run's checkpoint;
//! * [`compare`]: algorithms x seeds on one budget, `summary.md`;
//! * [`sweep`]: the same on Ray Tune (grids, search spaces, ASHA, clusters);
//! * [`metrics`], [`plot`]: `metrics.csv` read back, drawn as PNGs.
pub mod agent;
pub mod average;
pub mod compare;
pub mod ddpg;
pub mod env;
pub mod eval;
pub mod grad_fit;
pub mod metrics;
pub mod nets;
pub mod noise;
pub mod opgd;
pub mod plot;
pub mod progress;
pub mod replay;
pub mod sweep;
pub mod td3;
pub mod tensorboard;
pub mod train;

/// Tells glibc's allocator to keep freed blocks up to 256 MiB for reuse
/// instead of returning them to the kernel. libtorch on the CPU allocates
/// every intermediate tensor with malloc; past the default mmap threshold
/// each one is a fresh mapping whose pages fault in again on every update
/// (profiled: 8 % of an OPGD update at batch 256 in page faults). Call once,
/// before the first tensor; elsewhere than glibc it does nothing.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator tunables; called before any
    // other thread allocates.
    unsafe {
        const LIMIT: libc::c_int = 256 << 20;
        libc::mallopt(libc::M_MMAP_THRESHOLD, LIMIT);
        libc::mallopt(libc::M_TRIM_THRESHOLD, LIMIT);
    }
}
