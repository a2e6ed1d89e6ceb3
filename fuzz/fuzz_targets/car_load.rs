//! Any bytes as a TORCS car XML: a typed error, or a car whose dynamics stay
//! finite through a hundred steps at full throttle, the steering swinging.
#![no_main]
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use sim::{
    car::{first_non_finite_step, CarParams, CarSpec},
    params::Params,
    Track,
};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let path = Path::new("/nonexistent/fuzz.xml");
    let Ok(params) = Params::parse(&text, path.parent().unwrap(), path) else { return };
    let Ok(spec) = CarSpec::from_params(&params, &CarSpec::car1_trb1()) else { return };
    let track = Track::load("opgd-oval").expect("a bundled track");
    if let Some((step, car)) = first_non_finite_step(CarParams::from_spec(&spec), &track, 100) {
        panic!("step {step}: {car:?}");
    }
});
