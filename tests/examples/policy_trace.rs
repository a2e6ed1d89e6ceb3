//! Where a policy's lap parts between TORCS and the simulator: the model
//! drives 2 laps of a track in each (through the runtime's `Driver`, as
//! the bot does), and each 50 m stretch of one lap (the second unless
//! LAP says; 1 is the first from the start line) prints both
//! cars' mean speed and `trackPos`, and how far the simulator's car is
//! ahead when it enters the stretch (it grows where TORCS's is slower).
//!
//!     cargo run --release -p tests --example policy_trace -- MODEL [TRACK] [LAP]
//!
//! TRACK defaults to g-track-1; TORCS must be built (`make torcs`).

use runtime::{Driver, DriverConfig, Model};
use tests::{cornering::lap_stretches, drive, torcs};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().expect("usage: policy_trace MODEL [TRACK]");
    let track = args.get(1).map_or("g-track-1", |s| s.as_str());
    let lap: u32 = args.get(2).map_or(Ok(2), |s| s.parse()).expect("a lap number");
    assert!(torcs::available("policy_trace"), "build TORCS first: make torcs");
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut weights = vec![0.0; export::weights_needed(&bytes).expect("a model file")];
    let model = Model::load(&bytes, &mut weights).expect("a model file");
    let mut real_driver = Driver::new(Some(model), DriverConfig::default());
    let real = drive::in_torcs(track, 2, 3771, |s| real_driver.tick(s));
    let mut sim_driver = Driver::new(Some(model), DriverConfig::default());
    let ours = drive::in_sim(track, 2, |s| sim_driver.tick(s));
    println!("laps: TORCS {:?}, simulator {:?}", drive::lap_times(&real), drive::lap_times(&ours));
    println!("{track}, 50 m stretches of lap {lap}: mean km/h, trackPos, lowest gear, TORCS | simulator");
    for (t, s) in lap_stretches(&real, lap, 50.0).iter().zip(&lap_stretches(&ours, lap, 50.0)) {
        println!(
            "{:>6.0} m  {:>6.1} {:>+6.2} g{}  | {:>6.1} {:>+6.2} g{}   simulator ahead by {:>+6.2} s",
            t.from_m,
            t.mean_kmh,
            t.mean_track_pos,
            t.min_gear,
            s.mean_kmh,
            s.mean_track_pos,
            s.min_gear,
            t.entered_s - s.entered_s
        );
    }
}
