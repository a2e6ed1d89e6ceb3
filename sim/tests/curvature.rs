//! The curvature profile ObsSpec v2 reads ahead of the car.

use sim::Track;
use std::f64::consts::PI;

#[test]
fn a_laps_curvature_turns_the_car_once_round() {
    for name in ["opgd-speedway", "g-track-1", "forza"] {
        let track = Track::load(name).expect("track (Debian's torcs-data)");
        let profile = track.curvature_profile();
        assert_eq!(profile.len(), track.length.ceil() as usize, "{name}");
        // The heading turns by one full turn over a lap: the sum of a metre's
        // curvature over the lap is 2 pi (a counter-clockwise lap) or -2 pi.
        let turned: f64 = profile.iter().map(|&k| k as f64).sum();
        // (Sampled at each metre's middle: within 2 %.)
        assert!((turned.abs() - 2.0 * PI).abs() < 0.12, "{name}: turned {turned:.3} rad");
    }
}
