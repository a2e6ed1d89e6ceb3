//! Where a policy's lap parts between TORCS and the simulator: the model
//! drives 2 laps of a track in each (through the runtime's `Driver`, as
//! the bot does), and each 50 m stretch of one lap (the second unless
//! LAP says; 1 is the first from the start line) prints both
//! cars' mean speed and `trackPos`, and how far the simulator's car is
//! ahead when it enters the stretch (it grows where TORCS's is slower).
//!
//!     cargo run --release -p tests --example policy_trace -- MODEL [TRACK] [LAP] [FROM TO]
//!
//! TRACK defaults to g-track-1; TORCS must be built (`make torcs`). With
//! FROM and TO (metres from the start line) it also prints every TORCS tick
//! of that lap between them beside the simulator's first tick that far
//! along: where a car that the stretches show leaving the track starts
//! to part from the other.

use runtime::{obs::TrackProfile, Action, Driver, DriverConfig, Model, Sensors};
use tests::{
    cornering::{lap_stretches, lap_ticks},
    drive, torcs,
};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().expect("usage: policy_trace MODEL [TRACK]");
    let track = args.get(1).map_or("g-track-1", |s| s.as_str());
    let lap: u32 = args.get(2).map_or(Ok(2), |s| s.parse()).expect("a lap number");
    let window: Option<(f32, f32)> = args.get(3).zip(args.get(4)).map(|(a, b)| (a.parse().expect("FROM in m"), b.parse().expect("TO in m")));
    assert!(torcs::available("policy_trace"), "build TORCS first: make torcs");
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut weights = vec![0.0; export::weights_needed(&bytes).expect("a model file")];
    let model = Model::load(&bytes, &mut weights).expect("a model file");
    // A model that reads the road ahead reads it from the track's file.
    let curvature = sim::Track::load(track).expect("the track").curvature_profile();
    let profile = TrackProfile::new(&curvature).expect("a curvature profile");
    let mut real_driver = Driver::new(Some(model), DriverConfig::default()).with_track(profile);
    let real = drive::in_torcs(track, lap.max(2), 3771, |s| real_driver.tick(s));
    let mut sim_driver = Driver::new(Some(model), DriverConfig::default()).with_track(profile);
    let ours = drive::in_sim(track, lap.max(2), |s| sim_driver.tick(s));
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

    for (name, stream) in [("TORCS", &real), ("simulator", &ours)] {
        print_damage(name, stream);
    }
    if let Some((from, to)) = window {
        print_ticks(&lap_ticks(&real, lap), &lap_ticks(&ours, lap), from, to);
    }
}

/// Every tick on which the car took damage: where, how much, and what it
/// was doing (a barrier far off the centre line, or the body bottoming out
/// on its springs in a dip: TORCS damages both).
fn print_damage(name: &str, stream: &[(Sensors, Action)]) {
    let (mut last, mut shown) = (0.0, 0);
    for (s, _) in stream {
        if s.damage > last && shown == 12 {
            println!("{name}: more damage after this, not shown");
            shown += 1;
        }
        if s.damage > last && shown < 12 {
            shown += 1;
            println!(
                "{name} damage +{:.0} at {:.1} m (lap time {:.2} s): {:.1} km/h, trackPos {:+.3}, z {:.3} m, vertical {:+.1} km/h",
                s.damage - last,
                s.dist_from_start,
                s.cur_lap_time,
                s.speed_x,
                s.track_pos,
                s.z,
                s.speed_z
            );
        }
        last = s.damage;
    }
}

fn print_ticks(real: &[&(Sensors, Action)], ours: &[&(Sensors, Action)], from: f32, to: f32) {
    println!("ticks of the lap at {from}-{to} m: m, km/h, lateral km/h, trackPos, angle, rpm, gear, steer, accel, brake, rear-front spin rad/s, z m, vertical km/h; TORCS | simulator (its first tick that far)");
    let row = |(s, a): &&(Sensors, Action)| {
        let [fr, fl, rr, rl] = s.wheel_spin_vel;
        format!(
            "{:>7.1} {:>6.1} {:>+6.1} {:>+6.3} {:>+6.3} {:>5.0} g{} {:>+6.3} {:>5.2} {:>5.2} {:>+6.1} {:>6.2} {:>+5.1}",
            s.dist_from_start, s.speed_x, s.speed_y, s.track_pos, s.angle, s.rpm, s.gear, a.steer, a.accel, a.brake, (rr + rl) - (fr + fl), s.z, s.speed_z
        )
    };
    for tick in real.iter().filter(|(s, _)| (from..=to).contains(&s.dist_from_start)) {
        let d = tick.0.dist_from_start;
        // The first pass: a car that crashed and backs up passes again.
        let first = ours.iter().find(|x| x.0.dist_from_start >= d);
        println!("{} | {}", row(tick), first.map_or(String::new(), row));
    }
}
