//! How hard car1-trb1 stops at a constant brake level, in real TORCS and
//! in the simulator: a model drives the track (as the bot does) until it
//! passes FROM m at over 200 km/h, a lap's first kilometre excepted; then
//! the pedals go to LEVEL of brake and THROTTLE of throttle (default none),
//! the steering holds the track's axis, until the car is under 100 km/h.
//! Prints the entry speed, the distance, the mean deceleration and the
//! rear wheels' mean spin less the fronts' (rad/s: over 0 the drive turns
//! them faster than the road, under 0 the brakes hold them slower) in
//! both.
//!
//!     cargo run --release -p tests --example braking -- MODEL TRACK FROM LEVEL [THROTTLE]
//!
//! `make torcs` first. Pick FROM at the start of a long straight (forza:
//! 4100).

use runtime::{driver::STEER_LOCK_RAD, Action, Driver, DriverConfig, Model, Sensors};
use tests::{drive, torcs};

/// What one stop measured: entry speed (km/h), distance (m), mean
/// deceleration (m/s^2), mean rear-minus-front wheel spin (rad/s).
type Stop = Option<(f32, f32, f32, f32)>;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (path, track, from, level) = match &args[..] {
        [path, track, from, level, ..] if args.len() <= 5 => (path, track, from, level),
        _ => panic!("usage: braking MODEL TRACK FROM LEVEL [THROTTLE]"),
    };
    let from: f32 = from.parse().expect("FROM in m");
    let level: f32 = level.parse().expect("LEVEL in 0..1");
    let throttle: f32 = args.get(4).map_or(Ok(0.0), |t| t.parse()).expect("THROTTLE in 0..1");
    assert!(torcs::available("braking"), "build TORCS first: make torcs");
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut weights = vec![0.0; export::weights_needed(&bytes).expect("a model file")];
    let model = Model::load(&bytes, &mut weights).expect("a model file");
    let stop_in = |in_torcs: bool| -> Stop {
        let mut driver = Driver::new(Some(model), DriverConfig::default());
        let (mut entry, mut stop): (Option<(f32, f32)>, Stop) = (None, None);
        let (mut spin_gap, mut ticks) = (0.0, 0);
        let mut act = |s: &Sensors| -> Action {
            let braking = stop.is_none() && (entry.is_some() || (s.dist_raced > 1000.0 && (from..from + 400.0).contains(&s.dist_from_start) && s.speed_x > 200.0));
            if !braking {
                return driver.tick(s);
            }
            let (speed, at) = *entry.get_or_insert((s.speed_x, s.dist_raced));
            let [fr, fl, rr, rl] = s.wheel_spin_vel;
            spin_gap += (rr + rl - fr - fl) / 2.0;
            ticks += 1;
            if s.speed_x < 100.0 {
                let d = s.dist_raced - at;
                stop = Some((speed, d, ((speed / 3.6).powi(2) - (s.speed_x / 3.6).powi(2)) / 2.0 / d, spin_gap / ticks as f32));
            }
            let steer = ((s.angle - s.track_pos * 0.5) / STEER_LOCK_RAD).clamp(-1.0, 1.0);
            driver.complete(s, [steer, throttle, level])
        };
        if in_torcs {
            drive::in_torcs(track, 1, 3791, &mut act);
        } else {
            drive::in_sim(track, 1, &mut act);
        }
        stop
    };
    let show = |stop: Stop| stop.map_or("no stop (never over 200 km/h past FROM)".to_string(), |(v, d, a, gap)| format!("from {v:.0} km/h in {d:.1} m, {a:.1} m/s^2, rear-front {gap:+.1} rad/s"));
    println!("{track}, brake {level}, throttle {throttle}: simulator {} | TORCS {}", show(stop_in(false)), show(stop_in(true)));
}
