//! How fast a policy drives for the road it can see: each model drives
//! LAPS laps of each track in the simulator (through the runtime's
//! `Driver`, as the bot does), and every tick after the first lap's first
//! 200 m goes into a bin of its free distance ahead (the longest
//! rangefinder within 10 degrees of the nose, as SCR reads it; 200 m is
//! its end), up to the first tick off the track or stopped. Per bin: the ticks, the
//! mean and 90th-percentile speed, the shares of them flat out (throttle
//! over 0.95, no brake) and on the brake, and the speed
//! from which a car brakes to a stop within that distance at 15 m/s^2. A
//! driver that only ever goes as fast as it can stop within sight stays
//! under that speed; a fast sweeper's longest beam is 110-150 m, where
//! berniw runs 250-297 km/h (docs/RESULTS.md section 12).
//!
//!     cargo run --release -p tests --example sight_speed -- MODEL[,MODEL...] [TRACKS] [LAPS]
//!
//! TRACKS (comma-separated) default to the generalist's 14 training tracks.
//! Then, per model, how it brakes over 150 km/h: the share of those ticks
//! at each tenth of brake and the deceleration it got (the car does
//! 29 m/s^2 at full brake from 200 km/h, 21 at half, in TORCS as in the
//! simulator: `tests/examples/braking.rs`).

use runtime::{Driver, DriverConfig, Model};
use tests::drive;

const TRAINING_TRACKS: &str =
    "g-track-2,g-track-3,e-track-1,e-track-2,e-track-3,e-track-6,eroad,ruudskogen,brondehach,alpine-2,street-1,wheel-1,wheel-2,ole-road-1";
/// Bins of free distance, m: [0, 25), [25, 50), ..., [175, 200), then 200.
const BIN_M: f32 = 25.0;
const BINS: usize = 9;
/// The deceleration of the reference stopping speed, m/s^2.
const DECEL: f32 = 15.0;

#[derive(Default)]
struct Bin {
    speeds_kmh: Vec<f32>,
    flat_out: usize,
    braking: usize,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let models = args.first().expect("usage: sight_speed MODEL[,MODEL...] [TRACKS] [LAPS]");
    let tracks = args.get(1).map_or(TRAINING_TRACKS, |s| s.as_str());
    let laps: u32 = args.get(2).map_or(Ok(2), |s| s.parse()).expect("a lap count");
    for path in models.split(',') {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let mut weights = vec![0.0; export::weights_needed(&bytes).expect("a model file")];
        let model = Model::load(&bytes, &mut weights).expect("a model file");
        let mut bins: Vec<Bin> = (0..BINS).map(|_| Bin::default()).collect();
        let (mut brake_tenths, mut decel) = ([0usize; 10], Vec::new());
        for track in tracks.split(',') {
            let mut driver = Driver::new(Some(model), DriverConfig::default());
            let stream = drive::in_sim(track, laps, |s| driver.tick(s));
            // Up to the first tick off the track or stopped after the start
            // (a car stuck in a barrier or stalled would fill the short bins).
            let driving = |s: &runtime::Sensors| s.track_pos.abs() <= 1.0 && (s.dist_raced < 50.0 || s.speed_x > 5.0);
            let on_track: Vec<_> = stream.iter().take_while(|(s, _)| driving(s)).collect();
            for pair in on_track.windows(2) {
                let ((s, a), (next, _)) = (pair[0], pair[1]);
                if a.brake > 0.0 && s.speed_x > 150.0 {
                    brake_tenths[((a.brake * 10.0) as usize).min(9)] += 1;
                    decel.push((s.speed_x - next.speed_x) / 3.6 / runtime::scr::TICK_S);
                }
            }
            for (s, a) in on_track.iter().map(|pair| (&pair.0, &pair.1)) {
                if s.dist_raced < 200.0 {
                    continue;
                }
                // The fan's beams at -10..10 degrees (SCR_FAN).
                let ahead = s.track[7..12].iter().copied().fold(-1.0f32, f32::max);
                if ahead < 0.0 {
                    continue;
                }
                let bin = &mut bins[((ahead / BIN_M) as usize).min(BINS - 1)];
                bin.speeds_kmh.push(s.speed_x);
                bin.flat_out += (a.accel > 0.95 && a.brake == 0.0) as usize;
                bin.braking += (a.brake > 0.0) as usize;
            }
        }
        println!("{path} on {tracks}, {laps} laps each:");
        println!("{:>12} {:>7} {:>9} {:>9} {:>9} {:>9} {:>14}", "free ahead", "ticks", "mean", "p90", "flat out", "braking", "stops within");
        for (i, bin) in bins.iter_mut().enumerate() {
            if bin.speeds_kmh.is_empty() {
                continue;
            }
            bin.speeds_kmh.sort_by(f32::total_cmp);
            let n = bin.speeds_kmh.len();
            let mean = bin.speeds_kmh.iter().sum::<f32>() / n as f32;
            let p90 = bin.speeds_kmh[(n * 9 / 10).min(n - 1)];
            let from = i as f32 * BIN_M;
            let label = if i == BINS - 1 { format!("{from:.0}-200 m") } else { format!("{from:.0}-{:.0} m", from + BIN_M) };
            let stop_kmh = (2.0 * DECEL * (from + BIN_M / 2.0)).sqrt() * 3.6;
            println!(
                "{label:>12} {n:>7} {mean:>5.0} km/h {p90:>4.0} km/h {:>8.0} % {:>8.0} % {stop_kmh:>9.0} km/h",
                100.0 * bin.flat_out as f32 / n as f32,
                100.0 * bin.braking as f32 / n as f32
            );
        }
        decel.sort_by(f32::total_cmp);
        let n = decel.len().max(1);
        let shares: Vec<String> = brake_tenths.iter().map(|&k| format!("{:.0}", 100.0 * k as f32 / n as f32)).collect();
        println!(
            "braking over 150 km/h: {} ticks; % at brake 0-0.1, 0.1-0.2, ..., 0.9-1: {}; deceleration median {:.1}, p90 {:.1} m/s^2",
            decel.len(),
            shares.join(" "),
            decel.get(decel.len() / 2).copied().unwrap_or(0.0),
            decel.get(decel.len() * 9 / 10).copied().unwrap_or(0.0)
        );
    }
}
