//! An ensemble of policies in the simulator: every tick each model's driver
//! decides on the same sensors and the car gets the mean of their steer,
//! accel and brake (gear, clutch and focus are the first driver's, which
//! every driver chooses alike from the same sensors). Measures whether
//! students that fail on different tracks fail less together
//! (docs/RESULTS.md section 24).
//!
//!     cargo run --release -p tests --example ensemble_tour -- TRACKS LAPS MODEL...
//!
//! Prints, per track, the laps done, each lap's time, the largest
//! |trackPos|, the damage and whether the drive was clean (the sim tour's
//! rule: every lap, no tick off the track, no damage).

use std::sync::Arc;

use runtime::{obs::TrackProfile, Driver, DriverConfig, Model};
use sim::{session::SCR_FAN, Session, SessionConfig, Track};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    assert!(args.len() >= 3, "usage: ensemble_tour TRACKS LAPS MODEL...");
    let laps: u32 = args[1].parse().expect("LAPS is a number");
    let files: Vec<Vec<u8>> = args[2..].iter().map(|p| std::fs::read(p).unwrap_or_else(|e| panic!("{p}: {e}"))).collect();
    let mut clean_tracks = 0;
    for track in args[0].split(',') {
        let t = Arc::new(Track::load(track).unwrap_or_else(|e| panic!("{track}: {e}")));
        let curvature = t.curvature_profile();
        let mut weights: Vec<Vec<f32>> = files.iter().map(|f| vec![0.0; export::weights_needed(f).expect("a model file")]).collect();
        let mut drivers: Vec<Driver> = files
            .iter()
            .zip(weights.iter_mut())
            .map(|(f, w)| {
                let model = Model::load(f, w).expect("a model file");
                Driver::new(Some(model), DriverConfig { angles: SCR_FAN, ..DriverConfig::default() }).with_track(TrackProfile::new(&curvature).expect("a curvature profile"))
            })
            .collect();
        let mut session = Session::new(SessionConfig::new(t.clone()));
        let mut s = session.reset(0);
        let (mut off, mut worst, mut ticks) = (0u64, 0.0f32, 0u64);
        while session.laps(0) < laps && ticks < 40_000 {
            let actions: Vec<_> = drivers.iter_mut().map(|d| d.tick(&s)).collect();
            let k = actions.len() as f32;
            let mut a = actions[0];
            a.steer = actions.iter().map(|a| a.steer).sum::<f32>() / k;
            a.accel = actions.iter().map(|a| a.accel).sum::<f32>() / k;
            a.brake = actions.iter().map(|a| a.brake).sum::<f32>() / k;
            s = session.step(&a);
            ticks += 1;
            off += u64::from(s.track_pos.abs() > 1.0);
            worst = worst.max(s.track_pos.abs());
        }
        let r = &session.results()[0];
        let clean = r.laps == laps && off == 0 && r.damage == 0.0;
        clean_tracks += usize::from(clean);
        let times: Vec<String> = r.lap_times.iter().map(|t| format!("{t:.2}")).collect();
        println!("{track:12} laps {} [{}] best {:?} max|pos| {worst:.2} damage {} clean {clean}", r.laps, times.join(", "), r.best_lap, r.damage);
    }
    println!("clean on {clean_tracks} of {}", args[0].split(',').count());
}
