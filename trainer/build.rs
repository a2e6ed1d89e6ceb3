//! Bakes libtorch's folder into the binaries' rpath, so `trainer` runs
//! without LD_LIBRARY_PATH (torch-sys exports the folder to crates that
//! depend on it directly).
fn main() {
    if let Some(lib) = std::env::var_os("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.to_string_lossy());
    }
}
