//! The longitudinal load transfer rides the springs, as TORCS's body pitches
//! on them (car.cpp: the tyres' forces times the CG's height are a pitch
//! moment): a brake loads the front over the next ticks and overshoots the
//! quasi-static share, where the load moved at once before.

use sim::{Session, SessionConfig, Track};
use std::sync::Arc;

#[test]
fn a_brake_loads_the_front_axle_through_its_springs() {
    let flat = Arc::new(Track::load("opgd-speedway").unwrap());
    let mut s = Session::new(SessionConfig::new(flat));
    s.reset_rolling(0, 100.0, 0.0, 150.0 / 3.6);
    let front = |s: &Session| s.cars()[0].wheels[..2].iter().map(|w| w.load).sum::<f64>();
    let coast = runtime::Action { gear: 4, ..runtime::Action::default() };
    for _ in 0..50 {
        s.step(&coast);
    }
    let before = front(&s);
    let brake = runtime::Action { brake: 1.0, ..coast };
    let mut rise = Vec::new();
    let mut speed = Vec::new();
    for _ in 0..50 {
        speed.push(s.step(&brake).speed_x as f64 / 3.6);
        rise.push(front(&s) - before);
    }
    let car = &s.cars()[0];
    let p = &car.params;
    let m = p.mass + car.fuel;
    // The deceleration over the first 0.2 s, while the speed (and with it
    // the downforce) has barely changed, asks this much of the front.
    let decel = (speed[0] - speed[10]) / (10.0 * 0.02);
    let quasi_static = m * decel * (p.gc_height + p.ride_height.iter().sum::<f64>() / 2.0) / p.wheelbase;
    let (peak_tick, peak) = rise[..15].iter().cloned().enumerate().fold((0, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
    assert!(rise[0] < 0.3 * peak, "the first tick took {:.0} N of the peak's {peak:.0} N", rise[0]);
    assert!((3..=10).contains(&peak_tick), "the peak came {peak_tick} ticks in");
    assert!(peak > quasi_static && peak < 1.6 * quasi_static, "peak {peak:.0} N, quasi-static {quasi_static:.0} N");
    assert!(rise[14] < 0.9 * peak, "0.3 s in {:.0} N, the peak {peak:.0} N", rise[14]);
}
