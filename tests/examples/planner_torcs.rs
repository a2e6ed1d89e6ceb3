//! The planner (`sim::planner`) in real TORCS: each track's plan is learned
//! in the simulator, then driven alone in TORCS and in the simulator, lap
//! by lap: how far a plan fitted to the simulator's car holds in TORCS.
//!
//!     cargo run --release -p tests --example planner_torcs -- TRACKS [LAPS [EDGE]]
//!
//! LAPS defaults to 3, EDGE (`PlannerConfig::edge`) to 1; TORCS must be
//! built (`make torcs`). Uses UDP port 3911.

use std::sync::Arc;

use runtime::{Driver, DriverConfig};
use sim::{
    planner::{Plan, PlannerConfig},
    session::SCR_FAN,
    Track,
};
use tests::{drive, torcs};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let tracks = args.first().expect("usage: planner_torcs TRACKS [LAPS [EDGE]]").clone();
    let laps: u32 = args.get(1).map_or(3, |s| s.parse().expect("LAPS is a number"));
    let edge: f64 = args.get(2).map_or(1.0, |s| s.parse().expect("EDGE is a number"));
    assert!(torcs::available("planner_torcs"), "build TORCS first: make torcs");
    println!("| track | learning rounds | simulator laps | TORCS laps | TORCS max abs(trackPos) | TORCS damage |");
    println!("|---|---|---|---|---|---|");
    for track in tracks.split(',') {
        let t = Arc::new(Track::load(track).unwrap_or_else(|e| panic!("{track}: {e}")));
        let (plan, learned) = Plan::learn(&t, &PlannerConfig { laps, edge, ..PlannerConfig::default() });
        let mut driver = Driver::new(None, DriverConfig { angles: SCR_FAN, ..DriverConfig::default() });
        let stream = drive::in_torcs(track, laps, 3911, |s| driver.complete(s, plan.pedals(s)));
        let worst = stream.iter().map(|(s, _)| s.track_pos.abs()).fold(0.0f32, f32::max);
        let damage = stream.last().map_or(0.0, |(s, _)| s.damage);
        let fmt = |laps: &[f64]| laps.iter().map(|l| format!("{l:.3}")).collect::<Vec<_>>().join(", ");
        let torcs_laps: Vec<f64> = drive::lap_times(&stream).iter().map(|&l| l as f64).collect();
        let sim_laps = if learned.clean { fmt(&learned.lap_times) } else { format!("{} (not clean)", fmt(&learned.lap_times)) };
        println!("| {track} | {} | {sim_laps} | {} | {worst:.2} | {damage:.0} |", learned.rounds, fmt(&torcs_laps));
    }
}
