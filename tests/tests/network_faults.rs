//! The bot against `sim serve` and against real TORCS (through the
//! project's SCR robot) behind a fault-injecting proxy on loopback:
//! duplicated, reordered and stalled datagrams leave the laps as they are
//! on a clean network, and a fifth of them lost still gives two clean laps.
//! Both servers wait 10 ms for each answer, as TORCS's SCR robot does.

use std::{sync::Mutex, time::Duration};

use bot::{Client, ClientError, EndReason, Summary};
use runtime::{Driver, DriverConfig};
use sim::session::SCR_FAN;
use tests::{
    proxy::{Faults, Proxy, ProxyConfig, ProxyStats},
    race::{loopback_client, start_server_with},
    torcs,
};

const TRACK: &str = "g-track-1";

#[derive(Clone, Copy)]
enum Server {
    Sim,
    /// Real TORCS on this port.
    Torcs(u16),
}

/// Two laps of g-track-1 with the built-in driver through a proxy with
/// `faults` both ways. Prints a row of the README's table (`-- --nocapture`
/// shows them).
fn race_through(server: Server, faults: Faults) -> (Summary, ProxyStats, u32) {
    let (summary, stats, server_laps) = race_through_quietly(server, faults);
    let laps: Vec<String> = summary.lap_times.iter().map(|t| format!("{t:.3}")).collect();
    let name = match server {
        Server::Sim => "sim serve",
        Server::Torcs(_) => "real TORCS",
    };
    println!(
        "| {name} | {} | {} s | {:.3} | {:.0} | {} |",
        describe(&faults),
        laps.join(" / "),
        summary.max_abs_track_pos,
        summary.damage,
        summary.stale_dropped
    );
    (summary, stats, server_laps)
}

fn describe(f: &Faults) -> String {
    let mut parts = Vec::new();
    if f.drop > 0.0 {
        parts.push(format!("{:.0} % dropped", f.drop * 100.0));
    }
    if f.duplicate > 0.0 {
        parts.push(format!("{:.0} % duplicated", f.duplicate * 100.0));
    }
    if f.jitter > Duration::ZERO || f.delay > Duration::ZERO {
        parts.push(format!("{} +- {} ms delay", f.delay.as_millis(), f.jitter.as_millis()));
    }
    if let Some(every) = f.stall_every {
        parts.push(format!("{} ms stall every {} ms", f.stall_for.as_millis(), every.as_millis()));
    }
    if parts.is_empty() {
        return "clean".into();
    }
    parts.join(", ") + " (both ways)"
}

/// One race at a time: each answer has 10 ms, so races sharing the cores
/// with each other would measure the CPU's load, not the network's faults.
static ONE_RACE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Also the laps the server counted for the car.
fn race_through_quietly(server: Server, faults: Faults) -> (Summary, ProxyStats, u32) {
    // A race that failed in another test leaves the lock poisoned, not held.
    let _turn = ONE_RACE_AT_A_TIME.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let (port, finished): (u16, Box<dyn FnOnce() -> u32>) = match server {
        Server::Sim => {
            let (ports, race) = start_server_with(TRACK, 2, 1, Duration::from_millis(10));
            (ports[0], Box::new(move || race.join().unwrap().cars[0].laps))
        }
        Server::Torcs(port) => {
            let race = torcs::race_for_client(TRACK, 2, port);
            let check = move || {
                let out = race.join().unwrap();
                assert!(out.status.success(), "torcs/race: {}", String::from_utf8_lossy(&out.stderr));
                scr_laps(&String::from_utf8_lossy(&out.stdout))
            };
            (port, Box::new(check))
        }
    };
    let proxy = Proxy::start(ProxyConfig::both_ways(([127, 0, 0, 1], port).into(), faults, 11)).unwrap();
    // TORCS takes a moment to load.
    let config = loopback_client(proxy.addr().port(), Duration::from_secs(60), Duration::from_secs(30));
    let mut driver = Driver::new(None, DriverConfig { angles: SCR_FAN, ..DriverConfig::default() });
    let summary = match Client::connect(config).unwrap().run(&mut driver) {
        Ok(summary) => {
            assert_eq!(summary.ended_by, Some(EndReason::Shutdown), "{summary}");
            summary
        }
        // A lost `***shutdown***` (when datagrams are dropped) leaves the
        // bot waiting out its idle timeout; it still reports what it drove.
        Err(ClientError::SilentMidRace { summary, .. }) if faults.drop > 0.0 => *summary,
        Err(e) => panic!("{e}"),
    };
    let server_laps = finished();
    let stats = proxy.stop().unwrap();
    (summary, stats, server_laps)
}

/// The SCR car's laps in `torcs/race --json`'s results.
fn scr_laps(json: &str) -> u32 {
    let race: serde_json::Value = serde_json::from_str(json).expect("torcs/race --json prints JSON");
    let rows = race["results"].as_array().expect("its results");
    let scr = rows.iter().find(|r| r["module"] == "scr").expect("an scr row in the results");
    scr["laps"].as_u64().expect("a lap count") as u32
}

/// Each lap within 1 % of the clean network's, never off the track.
fn assert_as_clean(faults: Faults) -> (Summary, ProxyStats) {
    assert_as_clean_on(Server::Sim, &race_through(Server::Sim, Faults::default()).0, faults)
}

fn assert_as_clean_on(server: Server, clean: &Summary, faults: Faults) -> (Summary, ProxyStats) {
    let (faulty, stats, _) = race_through(server, faults);
    assert!(faulty.max_abs_track_pos <= 1.0, "left the track: {faulty}");
    assert_eq!(faulty.lap_times.len(), 2, "{faulty}");
    for (lap, (f, c)) in faulty.lap_times.iter().zip(&clean.lap_times).enumerate() {
        assert!((f - c).abs() <= 0.01 * c, "lap {lap}: {f:.3} s against {c:.3} s on a clean network; {stats:?}");
    }
    (faulty, stats)
}

#[test]
fn ten_percent_duplicates_change_nothing() {
    let (summary, stats) = assert_as_clean(DUPLICATES);
    assert!(stats.duplicated.iter().all(|&d| d > 100), "{stats:?}");
    assert!(summary.stale_dropped > 0, "the bot saw duplicates: {summary}");
}

#[test]
fn jitter_that_reorders_datagrams_changes_nothing() {
    assert_as_clean(JITTER);
}

#[test]
fn stalls_of_50_ms_change_nothing() {
    assert_as_clean(STALLS);
}

#[test]
fn a_fifth_of_the_datagrams_lost_still_gives_two_clean_laps() {
    assert_two_clean_laps_losing_a_fifth(Server::Sim);
}

fn assert_two_clean_laps_losing_a_fifth(server: Server) {
    let (summary, stats, server_laps) = race_through(server, LOSSY);
    assert!(stats.dropped.iter().all(|&d| d > 500), "{stats:?}");
    assert!(summary.max_abs_track_pos <= 1.0, "left the track: {summary}");
    assert_eq!(server_laps, 2, "the server's count; the bot's: {summary}");
    // The second lap's time reaches the bot only in the race's last sensor
    // message, which is dropped a fifth of the time.
    assert!((1..=2).contains(&summary.laps), "{summary}");
}

const DUPLICATES: Faults = Faults { duplicate: 0.1, drop: 0.0, delay: Duration::ZERO, jitter: Duration::ZERO, stall_every: None, stall_for: Duration::ZERO };
const LOSSY: Faults = Faults { drop: 0.2, ..NONE };
const NONE: Faults = Faults { duplicate: 0.0, ..DUPLICATES };
/// 3 +- 3 ms each way: datagrams overtake each other.
const JITTER: Faults = Faults { delay: Duration::from_millis(3), jitter: Duration::from_millis(3), ..NONE };
/// The races run faster than real time, so the 50 ms stalls come every
/// 500 ms of wall time rather than every 2 s: several a lap all the same.
const STALLS: Faults = Faults { stall_every: Some(Duration::from_millis(500)), stall_for: Duration::from_millis(50), ..NONE };

#[test]
fn real_torcs_keeps_control_through_the_same_faults() {
    if !torcs::available("real_torcs_keeps_control_through_the_same_faults") {
        return;
    }
    // One TORCS at a time, on a port of this test's own.
    let server = Server::Torcs(3121);
    let (clean, ..) = race_through(server, NONE);
    assert!(clean.max_abs_track_pos <= 1.0, "{clean}");
    for faults in [DUPLICATES, JITTER, STALLS] {
        assert_as_clean_on(server, &clean, faults);
    }
    assert_two_clean_laps_losing_a_fifth(server);
}
