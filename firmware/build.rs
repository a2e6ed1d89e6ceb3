//! Puts what the firmware embeds into OUT_DIR: the linker's memory map, a
//! full-size policy (export::sample_policy, the same bytes the host test
//! rebuilds), and a few hundred sensor messages of the real TORCS capture.

use std::{
    env, fs,
    io::{BufRead, BufReader},
    path::PathBuf,
};

/// Every 13th sensor message of the g-track-1 capture, 300 of them (a lap's
/// worth: standing start, corners, straights). The host test picks the same.
const EVERY: usize = 13;
const MESSAGES: usize = 300;
const MODEL_SEED: u64 = 7;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap());
    fs::copy("memory.x", out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");

    let model = export::sample_policy(MODEL_SEED);
    let weights = export::weights_needed(&model).unwrap();
    fs::write(out.join("policy.model"), &model).unwrap();

    let trace = "../tests/data/torcs/g-track-1.scr-trace.gz";
    println!("cargo:rerun-if-changed={trace}");
    let file = fs::File::open(trace).unwrap();
    let lines = BufReader::new(flate2::read::GzDecoder::new(file)).lines().map(Result::unwrap);
    let messages: Vec<String> =
        lines.filter_map(|l| l.strip_prefix("S ").map(str::to_string)).step_by(EVERY).take(MESSAGES).collect();
    assert_eq!(messages.len(), MESSAGES);
    fs::write(out.join("messages.txt"), messages.join("\n")).unwrap();

    fs::write(
        out.join("embedded.rs"),
        format!("/// f32 values the embedded model's networks need.\npub const WEIGHTS_LEN: usize = {weights};\n"),
    )
    .unwrap();
}
