//! The bot against `sim serve` over loopback UDP, as a user runs them: the
//! built-in controller completes laps; two cars see each other and both
//! finish.

use std::{thread, time::Duration};

use bot::EndReason;
use tests::race::{drive, start_server};

#[test]
fn built_in_driver_completes_two_laps_over_udp() {
    let (ports, server) = start_server("opgd-speedway", 2, 1);
    let summary = drive(ports[0]).join().unwrap();
    let report = server.join().unwrap();
    assert_eq!(summary.ended_by, Some(EndReason::Shutdown));
    assert_eq!(summary.laps, 2, "{summary}");
    assert_eq!(report.cars[0].laps, 2);
    assert!(summary.max_abs_track_pos <= 1.0, "stayed on the track: {summary}");
    // The bot's lap times are the server's.
    for (a, b) in summary.lap_times.iter().zip(&report.cars[0].lap_times) {
        assert!((a - b).abs() < 0.01, "{a} vs {b}");
    }
    assert_eq!(report.timeouts[0], 0);
}

#[test]
fn two_cars_see_each_other() {
    let (ports, server) = start_server("opgd-speedway", 1, 2);
    let first = drive(ports[0]);
    // The second client identifies after the first, as TORCS requires.
    thread::sleep(Duration::from_millis(100));
    let second = drive(ports[1]);
    let a = first.join().unwrap();
    let b = second.join().unwrap();
    let report = server.join().unwrap();
    // As in TORCS, the leader's finish lets the other car complete its lap,
    // and each result is frozen at its own finish.
    assert!(report.cars.iter().all(|c| c.laps == 1), "both cars finish the lap: {:?}", report.cars);
    assert_eq!(a.ended_by, Some(EndReason::Shutdown));
    assert_eq!(b.ended_by, Some(EndReason::Shutdown));
    assert!(a.ticks > 100 && b.ticks > 100);
}
