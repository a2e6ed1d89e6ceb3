//! `torcs/race --serve` stopped with SIGTERM (as a service manager or
//! `timeout` stops it) ends its TORCS process too: no orphan torcs-bin.

use std::{
    process::{Command, Stdio},
    time::{Duration, Instant},
};

use tests::torcs;

/// (pid, parent pid, session id) of every live process, from /proc (a
/// zombie has ended; reaping it is its new parent's business).
fn processes() -> Vec<(u32, u32, u32)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else { continue };
        // `pid (comm) state ppid pgrp session ...`; comm may hold spaces.
        let Some((_, rest)) = stat.rsplit_once(')') else { continue };
        let f: Vec<&str> = rest.split_whitespace().collect();
        if f.first() == Some(&"Z") {
            continue;
        }
        if let (Some(ppid), Some(sid)) = (f.get(1).and_then(|v| v.parse().ok()), f.get(3).and_then(|v| v.parse().ok())) {
            out.push((pid, ppid, sid));
        }
    }
    out
}

#[test]
fn sigterm_to_race_serve_ends_torcs_too() {
    if !torcs::available("sigterm_to_race_serve_ends_torcs_too") {
        return;
    }
    let mut race = Command::new(torcs::root().join("torcs/race"))
        .args(["--serve", "--track", "g-track-1", "--port", "3141"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // TORCS runs in a session of its own, led by the race's child.
    let started = Instant::now();
    let session = loop {
        if let Some(&(pid, _, _)) = processes().iter().find(|p| p.1 == race.id()) {
            break pid;
        }
        assert!(started.elapsed() < Duration::from_secs(30), "torcs/race started no TORCS");
        std::thread::sleep(Duration::from_millis(100));
    };
    // Let it load the track (torcs execs torcs-bin, which waits for a client).
    std::thread::sleep(Duration::from_secs(3));
    assert!(processes().iter().any(|p| p.2 == session), "TORCS is running");
    let status = Command::new("kill").args(["-TERM", &race.id().to_string()]).status().unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(20);
    while race.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "torcs/race did not stop on SIGTERM");
        std::thread::sleep(Duration::from_millis(100));
    }
    let left: Vec<_> = processes().into_iter().filter(|p| p.2 == session).collect();
    assert!(left.is_empty(), "TORCS processes left after SIGTERM: {left:?}");
}
