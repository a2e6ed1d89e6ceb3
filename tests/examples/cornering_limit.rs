//! Cornering grip, TORCS against the simulator: the steady-speed client
//! (`tests::cornering`) laps a track at each given speed in both, and each
//! 50 m stretch prints how far off the centre line the car was pushed
//! (mean and largest `trackPos`): where the two part, and at what speed.
//!
//!     cargo run --release -p tests --example cornering_limit -- [TRACK] [KMH,KMH,...]
//!
//! TRACK defaults to g-track-1, the speeds to 100,120,140; TORCS must be
//! built (`make torcs`).

use tests::{
    cornering::{stretches, SteadySpeedDriver},
    drive, torcs,
};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let track = args.first().map_or("g-track-1", |s| s.as_str()).to_string();
    let speeds: Vec<f32> =
        args.get(1).map_or("100,120,140", |s| s.as_str()).split(',').map(|v| v.parse().expect("speeds in km/h")).collect();
    assert!(torcs::available("cornering_limit"), "build TORCS first: make torcs");
    for (k, &kmh) in speeds.iter().enumerate() {
        let driver = SteadySpeedDriver { target_kmh: kmh };
        let real = stretches(&drive::in_torcs(&track, 1, 3701 + k as u16, |s| driver.act(s)), 50.0);
        let ours = stretches(&drive::in_sim(&track, 1, |s| driver.act(s)), 50.0);
        println!("{track} at {kmh} km/h: stretch, then TORCS and simulator: mean km/h, mean trackPos, max |trackPos|");
        for (t, s) in real.iter().zip(&ours) {
            let flag = if (t.max_abs_track_pos > 1.0) != (s.max_abs_track_pos > 1.0) { "  <- off in one only" } else { "" };
            println!(
                "{:>6.0} m  {:>6.1} {:>+6.2} {:>5.2}  | {:>6.1} {:>+6.2} {:>5.2}  d {:>+5.2}{flag}",
                t.from_m, t.mean_kmh, t.mean_track_pos, t.max_abs_track_pos, s.mean_kmh, s.mean_track_pos, s.max_abs_track_pos,
                s.mean_track_pos - t.mean_track_pos
            );
        }
    }
}
