//! `torcs/race --serve` stopped with SIGTERM (as a service manager or
//! `timeout` stops it) ends its TORCS process too: no orphan torcs-bin.

use std::{
    process::{Command, Stdio},
    time::{Duration, Instant},
};

use tests::{procs, torcs};

#[test]
fn sigterm_to_race_serve_ends_torcs_too() {
    if !torcs::available("sigterm_to_race_serve_ends_torcs_too") {
        return;
    }
    let race = Command::new(torcs::root().join("torcs/race"))
        .args(["--serve", "--track", "g-track-1", "--port", "3141"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // Killed if an assertion fails, so that a failure leaves nothing behind.
    let mut race = KillOnDrop(race);
    // TORCS runs in a session of its own, led by the race's child (not the
    // build check the race runs first, in the race's own session).
    let started = Instant::now();
    let session = loop {
        let leader = procs::all().into_iter().find(|p| p.parent == race.0.id() && p.session == p.pid);
        if let Some(p) = leader {
            break p.pid;
        }
        assert!(started.elapsed() < Duration::from_secs(60), "torcs/race started no TORCS");
        std::thread::sleep(Duration::from_millis(100));
    };
    // Let it load the track (torcs execs torcs-bin, which waits for a client).
    std::thread::sleep(Duration::from_secs(3));
    assert!(procs::all().iter().any(|p| p.session == session), "TORCS is running");
    let status = Command::new("kill").args(["-TERM", &race.0.id().to_string()]).status().unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(20);
    while race.0.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "torcs/race did not stop on SIGTERM");
        std::thread::sleep(Duration::from_millis(100));
    }
    let left: Vec<_> = procs::all().into_iter().filter(|p| p.session == session).collect();
    assert!(left.is_empty(), "TORCS processes left after SIGTERM: {left:?}");
}

/// A child process killed (with its TORCS session) when dropped.
struct KillOnDrop(std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = Command::new("kill").args(["-TERM", &self.0.id().to_string()]).status();
            let _ = self.0.wait();
        }
    }
}
