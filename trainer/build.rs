//! Bakes libtorch's folder into the binaries' rpath, so `trainer` runs
//! without LD_LIBRARY_PATH (torch-sys exports the folder to crates that
//! depend on it directly), and the revision the trainer is built from into
//! `TRAINER_GIT_REVISION` (a model file's provenance names the code that
//! trained it, not whatever the work tree holds when the file is written).
use std::process::Command;

fn main() {
    if let Some(lib) = std::env::var_os("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.to_string_lossy());
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let revision = Command::new("git")
        .args(["describe", "--always", "--dirty"])
        .current_dir(&root)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=TRAINER_GIT_REVISION={revision}");
    // A commit, a checkout or an edit to the code that trains.
    for path in [".git/HEAD", ".git/index", "trainer/src", "sim/src", "runtime/src", "export/src"] {
        println!("cargo:rerun-if-changed={}", root.join(path).display());
    }
}
