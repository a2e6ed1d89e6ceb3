//! The `bot` binary as a user runs it: errors they can act on, a summary at
//! the end, exit code 0 on `***shutdown***`.

use std::{net::UdpSocket, process::Command, thread};

fn bot() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bot"))
}

fn stderr_of(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn unreachable_server_is_a_clear_error() {
    // Bind then drop: the port is free, nothing listens.
    let port = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let out = bot()
        .args(["--server", &format!("127.0.0.1:{port}"), "--connect-timeout-s", "1.5"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = stderr_of(&out);
    assert!(err.contains("no SCR server answered at 127.0.0.1:"), "{err}");
    assert!(err.contains("connection refused"), "{err}");
}

#[test]
fn bad_server_address() {
    let out = bot().args(["--server", "nowhere.invalid:x"]).output().unwrap();
    assert!(!out.status.success());
    assert!(stderr_of(&out).contains("cannot resolve server address"), "{}", stderr_of(&out));
}

#[test]
fn bad_model_files_are_named_and_explained() {
    let dir = std::env::temp_dir().join(format!("bot-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let garbage = dir.join("garbage.model");
    std::fs::write(&garbage, b"definitely not a model").unwrap();
    let out = bot().arg("--model").arg(&garbage).output().unwrap();
    assert!(!out.status.success());
    let err = stderr_of(&out);
    assert!(err.contains("garbage.model") && err.contains("bad magic"), "{err}");

    let out = bot().arg("--model").arg(dir.join("missing.model")).output().unwrap();
    assert!(stderr_of(&out).contains("cannot read model"), "{}", stderr_of(&out));
}

#[test]
fn a_model_that_reads_the_road_ahead_needs_the_track() {
    use export::{Activation, Header, ModelFile, Network, Role};
    let dir = std::env::temp_dir().join(format!("bot-cli-v2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("v2.model");
    let policy = Network::random(Role::Policy, &[39, 8, 3], Activation::Relu, Activation::SteerPedals, 1);
    let header = Header { obs_spec_version: 2, ..Header::default() };
    std::fs::write(&path, export::encode(&ModelFile { header, networks: vec![policy] }).unwrap()).unwrap();
    let out = bot().arg("--model").arg(&path).output().unwrap();
    assert!(!out.status.success());
    assert!(stderr_of(&out).contains("ObsSpec v2") && stderr_of(&out).contains("--track"), "{}", stderr_of(&out));
    let out = bot().arg("--model").arg(&path).args(["--track", "no-such-track"]).output().unwrap();
    assert!(!out.status.success());
    assert!(stderr_of(&out).contains("cannot load --track no-such-track"), "{}", stderr_of(&out));
}

#[test]
fn wrong_angle_count() {
    let out = bot().args(["--angles", "-45,0,45"]).output().unwrap();
    assert!(!out.status.success());
    assert!(stderr_of(&out).contains("angles"), "{}", stderr_of(&out));
}

#[test]
fn shutdown_ends_with_success_and_a_json_summary() {
    let server = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = server.local_addr().unwrap();
    let serving = thread::spawn(move || {
        let mut buf = [0u8; 1024];
        let (_, from) = server.recv_from(&mut buf).unwrap();
        server.send_to(b"***identified***\0", from).unwrap();
        server.send_to(b"***shutdown***\0", from).unwrap();
    });
    let out = bot().args(["--server", &addr.to_string(), "--json"]).output().unwrap();
    serving.join().unwrap();
    assert!(out.status.success(), "{}", stderr_of(&out));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["ended_by"], "shutdown");
    assert_eq!(summary["ticks"], 0);
    assert!(summary["compute"]["p99_us"].is_number());
}

#[test]
fn help_explains_the_flags() {
    let out = bot().arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    for flag in ["--server", "--model", "--budget-us", "--strict", "--json", "--max-ticks", "--angles"] {
        assert!(help.contains(flag), "{flag} missing from --help");
    }
}
