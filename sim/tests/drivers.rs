//! The runtime's built-in controller (what the bot drives with when no model
//! is given) laps the bundled tracks and real TORCS tracks in the simulator
//! without leaving the track; the session is deterministic.

use std::sync::Arc;

use runtime::{Driver, DriverConfig, Sensors};
use sim::{Session, SessionConfig, Track};

/// Drives `laps` laps with the built-in controller; returns lap times, the
/// largest |trackPos| and the whole sensor stream.
fn drive(track: &str, laps: u32, max_ticks: usize) -> (Vec<f64>, f32, Vec<Sensors>) {
    let track = Arc::new(Track::load(track).unwrap());
    let mut session = Session::new(SessionConfig::new(track));
    let mut driver = Driver::new(None, DriverConfig { angles: sim::session::SCR_FAN, ..DriverConfig::default() });
    let mut s = session.reset(7);
    let mut worst: f32 = 0.0;
    let mut stream = Vec::new();
    for _ in 0..max_ticks {
        let a = driver.tick(&s);
        s = session.step(&a);
        worst = worst.max(s.track_pos.abs());
        stream.push(s);
        if session.laps(0) >= laps {
            break;
        }
    }
    (session.results()[0].lap_times.clone(), worst, stream)
}

#[test]
fn built_in_driver_laps_the_bundled_tracks() {
    for track in ["opgd-speedway", "opgd-oval"] {
        let (laps, worst, _) = drive(track, 2, 20_000);
        eprintln!("{track}: laps {laps:?}, max |trackPos| {worst:.3}");
        assert_eq!(laps.len(), 2, "{track}: {laps:?}");
        assert!(worst <= 1.0, "{track}: left the track (|trackPos| {worst})");
    }
}

#[test]
fn built_in_driver_laps_g_track_1() {
    let (laps, worst, _) = drive("g-track-1", 1, 20_000);
    eprintln!("g-track-1: laps {laps:?}, max |trackPos| {worst:.3}");
    assert_eq!(laps.len(), 1);
    assert!(worst <= 1.0, "left the track (|trackPos| {worst})");
}

#[test]
fn same_seed_same_actions_bit_identical_stream() {
    let (_, _, a) = drive("opgd-speedway", 1, 3000);
    let (_, _, b) = drive("opgd-speedway", 1, 3000);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        let mut bx = [0u8; 2048];
        let mut by = [0u8; 2048];
        // Bit-level: compare the float bits of every field through the debug
        // form of the bit patterns.
        assert_eq!(x.emit(&mut bx), y.emit(&mut by));
        assert_eq!(x.track.map(f32::to_bits), y.track.map(f32::to_bits));
        assert_eq!(
            [x.speed_x, x.speed_y, x.angle, x.track_pos, x.rpm, x.dist_raced].map(f32::to_bits),
            [y.speed_x, y.speed_y, y.angle, y.track_pos, y.rpm, y.dist_raced].map(f32::to_bits)
        );
    }
}

#[test]
fn opponents_and_race_position_show_the_other_car() {
    let track = Arc::new(Track::load("opgd-speedway").unwrap());
    let mut session = Session::new(SessionConfig { cars: 2, ..SessionConfig::new(track) });
    session.reset(1);
    let pole = session.sensors(0);
    let second = session.sensors(1);
    let seen = |s: &Sensors| s.opponents.iter().copied().fold(200.0f32, f32::min);
    // Grid: the second car is 10 m behind and one column over.
    assert!((seen(&pole) - 11.2).abs() < 1.0, "pole sees {:?}", pole.opponents);
    assert!((seen(&second) - 11.2).abs() < 1.0);
    // Sectors run from straight behind (0 and 35) through ahead (17, 18).
    let behind = pole.opponents.iter().position(|&d| d < 200.0).unwrap();
    let ahead = second.opponents.iter().position(|&d| d < 200.0).unwrap();
    assert!(!(9..27).contains(&behind) && (9..27).contains(&ahead), "sectors {behind} and {ahead}");
    assert_eq!((pole.race_pos, second.race_pos), (1, 1), "no distance raced yet");
}

#[test]
fn car1_trb1_from_torcs_data_equals_the_built_in_values() {
    let data = sim::track::torcs_data_dir();
    let loaded = sim::car::CarSpec::load("car1-trb1", &data).expect("torcs-data's car1-trb1 (make test installs it)");
    let built_in = sim::car::CarSpec::car1_trb1();
    let (a, b) = (sim::car::CarParams::from_spec(&loaded), sim::car::CarParams::from_spec(&built_in));
    // Same numbers up to unit-conversion rounding.
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-6 * x.abs().max(1.0);
    assert!(close(a.mass, b.mass) && close(a.izz, b.izz) && close(a.drag, b.drag), "{a:?}\n{b:?}");
    for k in 0..2 {
        assert!(close(a.tyre_radius[k], b.tyre_radius[k]));
        assert!(close(a.brake_torque[k], b.brake_torque[k]), "brakes {:?} {:?}", a.brake_torque, b.brake_torque);
        assert!(close(a.wing_z[k], b.wing_z[k]) && close(a.axle_x[k], b.axle_x[k]));
    }
    assert!(close(a.wheel_rate, b.wheel_rate) && close(a.steer_lock, b.steer_lock));
    assert_eq!(a.gear_ratios, b.gear_ratios);
    assert_eq!(a.torque_curve.len(), b.torque_curve.len());
}

/// The trainer's exploring starts: a car put down mid-track at speed rolls
/// on in a gear that fits that speed, the built-in controller takes it over
/// without a lurch, and its first crossing of the line is no lap.
#[test]
fn a_rolling_start_drives_on_from_where_it_was_put() {
    let track = Arc::new(Track::load("opgd-speedway").unwrap());
    let mut session = Session::new(SessionConfig::new(track.clone()));
    let mut driver = Driver::new(None, DriverConfig { angles: sim::session::SCR_FAN, ..DriverConfig::default() });
    let start = 1500.0;
    let mut s = session.reset_rolling(3, start, 1.0, 30.0);
    assert!(s.cur_lap_time >= 0.0, "the race is under way: {}", s.cur_lap_time);
    assert!((s.speed_x - 108.0).abs() < 1.0, "30 m/s = 108 km/h: {}", s.speed_x);
    assert!((s.dist_from_start as f64 - start).abs() < 1.0, "{}", s.dist_from_start);
    assert!(s.gear >= 3 && (5000.0..9000.0).contains(&s.rpm), "gear {} at {} rpm", s.gear, s.rpm);
    let gear = s.gear;
    let mut slowest = f32::MAX;
    let mut worst: f32 = 0.0;
    for tick in 0..20_000 {
        s = session.step(&driver.tick(&s));
        if tick < 25 {
            // No shift down to first: the driver starts from the car's gear.
            assert!(s.gear >= gear - 1, "tick {tick}: gear {}", s.gear);
            slowest = slowest.min(s.speed_x);
        }
        worst = worst.max(s.track_pos.abs());
        if session.laps(0) >= 1 {
            break;
        }
    }
    assert!(slowest > 90.0, "no lurch after the take-over: {slowest} km/h");
    assert!(worst <= 1.0, "left the track: {worst}");
    // One lap counted means the line was crossed twice: the first crossing
    // ended a partial lap and counts for nothing.
    let r = &session.results()[0];
    assert_eq!(r.laps, 1);
    assert!(r.dist_raced > track.length, "{} m raced for one lap", r.dist_raced);
}
