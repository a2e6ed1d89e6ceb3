//! The traction-control client (`tests::traction`) in real TORCS and in the
//! simulator, lap by lap: how far the simulator's wheel dynamics are from
//! TORCS's where a client reacts to wheel spin.
//!
//!     cargo run --release -p tests --example traction_laps -- [TRACKS] [LAPS] [--trace DIR]
//!
//! TRACKS defaults to g-track-1,e-track-4,forza and LAPS to 2; TORCS must be
//! built (`make torcs`). With --trace, each run's sensor stream is written to
//! DIR/{track}-{torcs,sim}.csv (time, speed, gear, rpm, wheel spins, throttle).

use std::fmt::Write as _;

use runtime::{Action, Sensors};
use tests::{
    drive::lap_times,
    torcs,
    traction::{drive_sim, drive_torcs},
};

fn write_trace(path: &str, stream: &[(Sensors, Action)]) {
    let mut csv = String::from("t,dist,speed_x,gear,rpm,spin_fr,spin_fl,spin_rr,spin_rl,accel,brake,track_pos,angle,steer,speed_y,damage\n");
    for (s, a) in stream {
        let w = s.wheel_spin_vel;
        writeln!(
            csv,
            "{:.3},{:.2},{:.3},{},{:.0},{:.3},{:.3},{:.3},{:.3},{:.2},{:.2},{:.4},{:.4},{:.3},{:.3},{:.0}",
            s.cur_lap_time, s.dist_raced, s.speed_x, s.gear, s.rpm, w[0], w[1], w[2], w[3], a.accel, a.brake, s.track_pos, s.angle, a.steer, s.speed_y, s.damage
        )
        .unwrap();
    }
    std::fs::write(path, csv).unwrap_or_else(|e| panic!("{path}: {e}"));
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let trace = args.iter().position(|a| a == "--trace").map(|i| args[i + 1].clone());
    let plain: Vec<&String> = args.iter().filter(|a| !a.starts_with("--") && Some(*a) != trace.as_ref()).collect();
    let tracks = plain.first().map_or("g-track-1,e-track-4,forza", |s| s.as_str()).to_string();
    let laps: u32 = plain.get(1).map_or(2, |s| s.parse().expect("LAPS is a number"));
    assert!(torcs::available("traction_laps"), "build TORCS first: make torcs");
    println!("{:<12} {:>4} {:>10} {:>10} {:>8}", "track", "lap", "TORCS s", "sim s", "gap");
    for (k, track) in tracks.split(',').enumerate() {
        let real = drive_torcs(track, laps, 3501 + k as u16);
        let ours = drive_sim(track, laps);
        if let Some(dir) = &trace {
            std::fs::create_dir_all(dir).unwrap();
            write_trace(&format!("{dir}/{track}-torcs.csv"), &real);
            write_trace(&format!("{dir}/{track}-sim.csv"), &ours);
        }
        let (lt, ls) = (lap_times(&real), lap_times(&ours));
        for (n, (t, s)) in lt.iter().zip(&ls).enumerate() {
            println!("{track:<12} {:>4} {t:>10.3} {s:>10.3} {:>+7.2}%", n + 1, (s / t - 1.0) * 100.0);
        }
        if lt.len() != ls.len() {
            println!("{track:<12} laps completed: TORCS {}, sim {}", lt.len(), ls.len());
        }
    }
}
