//! Any bytes as a TORCS car XML: a typed error, or a car whose dynamics stay
//! finite through a hundred steps at full throttle, the steering swinging.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use sim::{
    car::{Car, CarParams, CarSpec, Controls},
    params::Params,
    Track,
};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let path = Path::new("/nonexistent/fuzz.xml");
    let Ok(params) = Params::parse(&text, path.parent().unwrap(), path) else { return };
    let Ok(spec) = CarSpec::from_params(&params, &CarSpec::car1_trb1()) else { return };
    let track = Track::load("opgd-oval").expect("a bundled track");
    let (pos, yaw) = track.grid_slot(0);
    let mut car = Car::new(CarParams::from_spec(&spec), &track, pos, yaw);
    for tick in 0..100 {
        let ctl = Controls { steer: (tick as f64 * 0.1).sin(), accel: 1.0, brake: 0.0, clutch: 0.0, gear: 1 + tick / 40 };
        let surfaces = car.surfaces(&track);
        car.step(&ctl, &track, &surfaces);
        let state = [car.pos[0], car.pos[1], car.vel[0], car.vel[1], car.yaw, car.yaw_rate, car.engine];
        assert!(state.iter().chain(&car.spin).all(|v| v.is_finite()), "tick {tick}: {car:?}");
    }
});
