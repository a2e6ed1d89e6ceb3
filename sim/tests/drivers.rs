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
