//! Races in real TORCS through the project's SCR robot (`torcs/race`, after
//! `make torcs`): for tests that need the real thing.

use std::{
    path::PathBuf,
    process::{Command, Output},
    time::Duration,
};

use bot::Client;
use runtime::scr;

/// The repository's root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// Whether `make torcs` has built the robot here. When it has not, tests
/// that need TORCS skip with a note, unless `OPGD_REQUIRE_TORCS` is set
/// (`make test` sets it, and builds the robot first).
pub fn available(test: &str) -> bool {
    let built = root().join(".cache/torcs/libdir").exists();
    if !built {
        assert!(std::env::var_os("OPGD_REQUIRE_TORCS").is_none(), "{test}: TORCS robot not built (make torcs)");
        eprintln!("{test}: skipped, the TORCS robot is not built (make torcs)");
    }
    built
}

/// Runs `torcs/race ARGS...` and waits for it (with the bot of
/// `target/debug`, which `make test` builds first).
pub fn race(args: &[&str]) -> Output {
    if !args.contains(&"--no-bot") {
        assert!(root().join("target/debug/bot").exists(), "no target/debug/bot: cargo build -p bot");
    }
    Command::new(root().join("torcs/race")).args(args).output().expect("torcs/race runs")
}

/// A race on `port` for a client of the test's own: `torcs/race --no-bot`
/// in a thread, its JSON output when it ends.
pub fn race_for_client(track: &str, laps: u32, port: u16) -> std::thread::JoinHandle<Output> {
    race_in_thread(track, laps, port, &[])
}

/// [`race_for_client`] with the robot waiting up to a second for each
/// answer (`--timeout-us`), where TORCS waits 10 ms and then goes on with
/// the last action: a drive compared with the simulator's tick for tick
/// stays in lockstep on a loaded machine too (on an idle one nothing
/// times out and the laps are the same to the millisecond).
pub fn race_in_lockstep(track: &str, laps: u32, port: u16) -> std::thread::JoinHandle<Output> {
    race_in_thread(track, laps, port, &["--timeout-us", "1000000"])
}

fn race_in_thread(track: &str, laps: u32, port: u16, extra: &[&'static str]) -> std::thread::JoinHandle<Output> {
    let (track, laps, port, extra) = (track.to_string(), laps.to_string(), port.to_string(), extra.to_vec());
    std::thread::spawn(move || {
        let mut args = vec!["--track", &track, "--laps", &laps, "--port", &port, "--no-bot", "--json"];
        args.extend(extra);
        race(&args)
    })
}

/// Drives with `act` until `***shutdown***`, returning every sensor
/// datagram as received (NUL included).
pub fn record(port: u16, mut act: impl FnMut(&runtime::Sensors) -> runtime::Action) -> Vec<Vec<u8>> {
    // TORCS takes a moment to load; then it answers every 20 ms of race time.
    let config = crate::race::loopback_client(port, Duration::from_secs(60), Duration::from_secs(30));
    let mut client = Client::connect(config).expect("socket");
    client.identify().expect("the robot identifies the client");
    let mut messages = Vec::new();
    loop {
        client.receive_newest().expect("the robot keeps sending");
        let m = client.newest().to_vec();
        match scr::ServerMessage::parse(&m) {
            Ok(scr::ServerMessage::Sensors(s)) => {
                messages.push(m);
                client.send_action(&act(&s)).expect("send");
            }
            Ok(scr::ServerMessage::Shutdown) => return messages,
            other => panic!("unexpected message {other:?}"),
        }
    }
}
