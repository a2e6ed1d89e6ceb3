//! What the tyres do, TORCS against the simulator: the steady-speed client
//! (`tests::cornering`) at one speed, the captures' reference controller or
//! the traction-control client (`tests::traction`) laps a track once in each, and each stretch prints the wheels' mean loads and slip speeds (TORCS's
//! `_reaction`, `_wheelSlipSide`, `_wheelSlipAccel`, through the robot's
//! `SCR_TELEMETRY`; the simulator's `Car::wheels`), the yaw rate and the
//! side speed: where the two cars' tyres part, and how.
//!
//!     cargo run --release -p tests --example tyre_telemetry -- [TRACK] [KMH|reference|traction] [FROM_M-TO_M] [STRETCH_M]
//!
//! Distances are from the grid. TRACK defaults to g-track-1, the driver to 120 km/h, the stretches to the
//! whole lap, 50 m long; TORCS must be built (`make torcs`).

use runtime::{Action, Sensors};
use sim::reference::ReferenceDriver;
use tests::{cornering::SteadySpeedDriver, drive, torcs, traction::TractionControlDriver};

/// Per tick: distance from the grid, then the columns of [`COLUMNS`].
type Row = (f64, Vec<f64>);

const COLUMNS: [&str; 15] = [
    "km/h", "speed_y", "yaw_rate", "FR load", "FL load", "RR load", "RL load", "FR side", "FL side", "RR side", "RL side", "FR long",
    "FL long", "RR long", "RL long",
];

/// The simulator's wheels (FL, FR, RL, RR) in TORCS's order (FR, FL, RR, RL).
const TORCS_ORDER: [usize; 4] = [1, 0, 3, 2];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let track = args.first().map_or("g-track-1", |s| s.as_str()).to_string();
    let driver = args.get(1).map_or("120", |s| s.as_str()).to_string();
    let (from, to) = args.get(2).map_or((0.0, f64::INFINITY), |r| {
        let (a, b) = r.split_once('-').expect("FROM_M-TO_M");
        (a.parse().expect("metres"), b.parse().expect("metres"))
    });
    let length: f64 = args.get(3).map_or(Ok(50.0), |s| s.parse()).expect("a stretch length in metres");
    assert!(torcs::available("tyre_telemetry"), "build TORCS first: make torcs");

    let log = std::env::temp_dir().join(format!("tyre_telemetry_{}.txt", std::process::id()));
    std::env::set_var("SCR_TELEMETRY", &log);
    let mut act = new_driver(&driver);
    drive::in_torcs(&track, 1, 3751, |s| act(s));
    let real = torcs_rows(&std::fs::read_to_string(&log).expect("the robot wrote its telemetry"));
    eprintln!("TORCS's telemetry, tick by tick: {}", log.display());
    let ours = sim_rows(&track, new_driver(&driver));

    println!("{track}, {driver}, {length} m stretches of the first lap from the grid: TORCS / simulator");
    println!("{:>7} {}", "m", COLUMNS.map(|c| format!("{c:>17}")).join(""));
    let (real, ours) = (stretch_means(&real, length), stretch_means(&ours, length));
    for (k, (t, s)) in real.iter().zip(&ours).enumerate() {
        let at = k as f64 * length;
        if at < from || at >= to {
            continue;
        }
        let cells: Vec<String> = t.iter().zip(s).map(|(a, b)| format!("{:>8.2}/{:<8.2}", a, b)).collect();
        println!("{at:>7.0} {}", cells.join(""));
    }
}

/// The robot's lines: time, distFromStart, speed x, y, acceleration x, y,
/// yaw rate, then per wheel load, side slip, longitudinal slip, spin.
fn torcs_rows(text: &str) -> Vec<Row> {
    let mut rows = Vec::new();
    let (mut grid, mut last, mut wrapped) = (None, 0.0, 0.0);
    for line in text.lines() {
        let f: Vec<f64> = line.split(' ').map(|v| v.parse().expect("a number")).collect();
        if f[0] < 0.0 {
            continue; // the countdown on the grid
        }
        // distFromStart wraps to 0 at the line, just ahead of the grid.
        if f[1] < last - 1000.0 {
            wrapped += last;
        }
        last = f[1];
        let from_grid = f[1] + wrapped - *grid.get_or_insert(f[1]);
        let wheel = |w: usize, k: usize| f[7 + 4 * w + k];
        let mut cols = vec![f[2] * 3.6, f[3], f[6]];
        cols.extend((0..4).map(|w| wheel(w, 0)));
        cols.extend((0..4).map(|w| wheel(w, 1)));
        cols.extend((0..4).map(|w| wheel(w, 2)));
        rows.push((from_grid, cols));
    }
    rows
}

/// `reference` (the captures' controller), `traction` (the
/// traction-control client) or a steady speed in km/h.
fn new_driver(name: &str) -> Box<dyn FnMut(&Sensors) -> Action> {
    if name == "reference" {
        let mut driver = ReferenceDriver::default();
        Box::new(move |s| driver.act(s))
    } else if name == "traction" {
        let mut driver = TractionControlDriver::default();
        Box::new(move |s| driver.act(s))
    } else {
        let driver = SteadySpeedDriver { target_kmh: name.parse().expect("a speed in km/h, or reference") };
        Box::new(move |s| driver.act(s))
    }
}

fn sim_rows(track: &str, act: Box<dyn FnMut(&Sensors) -> Action>) -> Vec<Row> {
    let mut rows = Vec::new();
    drive::in_sim_watching(track, 1, act, |session, s| {
        let car = &session.cars()[0];
        let w = TORCS_ORDER.map(|i| car.wheels[i]);
        let mut cols = vec![f64::from(s.speed_x), car.local_velocity()[1], car.yaw_rate];
        cols.extend(w.iter().map(|w| w.load));
        cols.extend(w.iter().map(|w| w.slip_side));
        cols.extend(w.iter().map(|w| w.slip_accel));
        rows.push((f64::from(s.dist_raced), cols));
    });
    rows
}

/// Mean of each column per stretch of `length` m.
fn stretch_means(rows: &[Row], length: f64) -> Vec<Vec<f64>> {
    let mut sums: Vec<(Vec<f64>, usize)> = Vec::new();
    for (dist, cols) in rows {
        let k = (dist / length) as usize;
        while sums.len() <= k {
            sums.push((vec![0.0; cols.len()], 0));
        }
        let (sum, n) = &mut sums[k];
        sum.iter_mut().zip(cols).for_each(|(a, b)| *a += b);
        *n += 1;
    }
    sums.into_iter().map(|(sum, n)| sum.into_iter().map(|v| v / n.max(1) as f64).collect()).collect()
}
