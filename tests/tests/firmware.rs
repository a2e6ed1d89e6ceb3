//! The firmware (`firmware/`, a bare-metal Cortex-M4 binary) in QEMU's
//! mps2-an386 against the x86 runtime on the same 300 recorded TORCS sensor
//! messages and the same model: the reference backend's actions are
//! bit-identical, the SIMD and faer backends' within a measured bound, and
//! faer's pass runs under a global allocator that panics.
//!
//! Skipped with a note where qemu-system-arm is missing, unless
//! `OPGD_REQUIRE_QEMU` is set (`make test` sets it and installs QEMU).

use std::{path::Path, process::Command, time::Duration};

use runtime::{policy::Backend, scr, Driver, DriverConfig, Model};
use tests::torcs::root;

/// What `firmware/build.rs` embeds: every 13th sensor message of the
/// g-track-1 capture, 300 of them, and `export::sample_policy(7)`.
const EVERY: usize = 13;
const MESSAGES: usize = 300;
const MODEL_SEED: u64 = 7;

fn qemu_available() -> bool {
    let found = Command::new("qemu-system-arm").arg("--version").output().is_ok_and(|o| o.status.success());
    if !found {
        assert!(std::env::var_os("OPGD_REQUIRE_QEMU").is_none(), "qemu-system-arm not installed (make test installs it)");
        eprintln!("firmware test skipped: no qemu-system-arm (apt-get install qemu-system-arm)");
    }
    found
}

/// Builds the firmware (`features`, into `target_dir`) and runs it in QEMU:
/// its lines of output.
fn run_firmware(features: &[&str], target_dir: &str) -> Vec<String> {
    let dir = root().join("firmware");
    // Both tests build at once, one target dir inside the other: made here
    // first, because cargo creates a missing one by renaming a temporary
    // folder, and the two renames race on a fresh clone.
    std::fs::create_dir_all(dir.join(target_dir)).expect("the firmware's target dir can be made");
    let mut build = Command::new(env!("CARGO"));
    build.current_dir(&dir).args(["build", "--release", "--target-dir", target_dir]).args(features);
    let built = build.status().expect("cargo runs");
    assert!(built.success(), "the firmware builds");
    let elf = dir.join(target_dir).join("thumbv7em-none-eabi/release/firmware");
    let out = run_with_timeout(&elf, Duration::from_secs(300));
    String::from_utf8_lossy(&out).lines().map(str::to_string).collect()
}

fn run_with_timeout(elf: &Path, limit: Duration) -> Vec<u8> {
    let mut qemu = Command::new("timeout");
    qemu.arg(limit.as_secs().to_string()).arg("qemu-system-arm");
    qemu.args(["-M", "mps2-an386", "-nographic", "-semihosting-config", "enable=on,target=native", "-kernel"]).arg(elf);
    let out = qemu.output().expect("qemu runs");
    assert!(out.status.success(), "the firmware exits cleanly: {}", String::from_utf8_lossy(&out.stdout));
    out.stdout
}

/// The x86 runtime's actions for the same messages: (accel, brake, steer,
/// clutch) bits, gear, emitted length.
fn on_x86(backend: Backend) -> Vec<([u32; 4], i32, usize)> {
    let model_file = export::sample_policy(MODEL_SEED);
    let mut weights = vec![0.0; export::weights_needed(&model_file).unwrap()];
    let model = Model::load(&model_file, &mut weights).unwrap().with_backend(backend);
    let mut driver = Driver::new(Some(model), DriverConfig::default());
    let mut out = [0u8; 256];
    tests::torcs_trace("g-track-1.scr-trace.gz")
        .iter()
        .filter_map(|l| l.strip_prefix("S "))
        .step_by(EVERY)
        .take(MESSAGES)
        .map(|m| {
            let a = driver.tick(&scr::parse_sensors(m.as_bytes()).unwrap());
            let len = a.emit(&mut out).unwrap();
            ([a.accel, a.brake, a.steer, a.clutch].map(f32::to_bits), a.gear, len)
        })
        .collect()
}

/// The firmware's lines for one backend, parsed like [`on_x86`]'s.
fn on_cortex_m(lines: &[String], backend: &str) -> Vec<([u32; 4], i32, usize)> {
    lines
        .iter()
        .filter_map(|l| l.strip_prefix(backend)?.strip_prefix(' '))
        .map(|l| {
            let f: Vec<&str> = l.split(' ').collect();
            assert_eq!(f.len(), 7, "{l}");
            let bits = [1, 2, 3, 4].map(|i| u32::from_str_radix(f[i], 16).unwrap());
            (bits, f[5].parse().unwrap(), f[6].parse().unwrap())
        })
        .collect()
}

/// Largest difference per action component (accel, brake, steer, clutch).
fn largest_difference(a: &[([u32; 4], i32, usize)], b: &[([u32; 4], i32, usize)]) -> [f32; 4] {
    let mut worst = [0.0f32; 4];
    for (x, y) in a.iter().zip(b) {
        for (w, (xk, yk)) in worst.iter_mut().zip(x.0.iter().zip(&y.0)) {
            *w = w.max((f32::from_bits(*xk) - f32::from_bits(*yk)).abs());
        }
    }
    worst
}

#[test]
fn the_firmware_ticks_as_x86_does() {
    if !qemu_available() {
        return;
    }
    let lines = run_firmware(&[], "target");
    let reference = on_cortex_m(&lines, "reference");
    assert_eq!(reference.len(), MESSAGES, "{lines:?}");
    assert_eq!(reference, on_x86(Backend::Reference), "the reference backend is bit-identical across targets");
    let pulp = on_cortex_m(&lines, "pulp");
    assert_eq!(pulp.len(), MESSAGES);
    let x86_pulp = on_x86(Backend::ActiveColumns);
    let worst = largest_difference(&pulp, &x86_pulp);
    let gears_equal = pulp.iter().zip(&x86_pulp).all(|(a, b)| a.1 == b.1);
    println!("active columns (pulp), Cortex-M4 against x86: largest difference accel {:e}, brake {:e}, steer {:e}, clutch {:e}; gears equal: {gears_equal}", worst[0], worst[1], worst[2], worst[3]);
    assert!(worst.iter().all(|&d| d <= 1e-5), "{worst:?}");
    for line in lines.iter().filter(|l| l.contains("stack") || l.starts_with("model")) {
        println!("firmware: {line}");
    }
}

#[test]
fn faer_in_firmware_never_allocates() {
    if !qemu_available() {
        return;
    }
    // A global allocator that panics is linked in: a clean exit means no
    // allocation, and the actions are there.
    let lines = run_firmware(&["--features", "faer"], "target/faer");
    let faer = on_cortex_m(&lines, "faer");
    assert_eq!(faer.len(), MESSAGES, "{lines:?}");
    let worst = largest_difference(&faer, &on_x86(Backend::Faer));
    println!("faer, Cortex-M4 against x86: largest difference accel {:e}, brake {:e}, steer {:e}, clutch {:e}", worst[0], worst[1], worst[2], worst[3]);
    assert!(worst.iter().all(|&d| d <= 1e-5), "{worst:?}");
}
