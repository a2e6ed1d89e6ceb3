//! A driver that plans from the whole track (privileged: it knows the
//! geometry a policy only glimpses): the line of least curvature within the
//! road, the speed the line's curvature allows at a given grip, braking
//! points from a backward pass at a given deceleration, and Stanley's
//! steering law along the line. How fast a teacher that knows the track
//! could be, against the policies' laps (docs/RESULTS.md section 24).
//!
//!     cargo run --release -p tests --example planner_laps -- TRACKS LAPS [GRIP AERO BRAKE MARGIN]
//!
//! GRIP is the tyres' friction coefficient (lateral acceleration GRIP * g at
//! low speed), AERO the downforce's share per (m/s)^2 (grip GRIP * (g +
//! AERO * v^2)), BRAKE the planned deceleration, m/s^2, MARGIN the metres
//! the line keeps from each edge. Prints each track's laps, the largest
//! |trackPos|, damage, whether the drive was clean and where it first left
//! the road or took damage. PLANNER_TRACE=FROM,TO prints every fifth tick
//! between two distances from the start line (to stderr).

use std::sync::Arc;

use runtime::{driver::STEER_LOCK_RAD, Driver, DriverConfig, Sensors};
use sim::{session::SCR_FAN, Session, SessionConfig, Track};

/// Metres between the plan's points.
const STEP: f64 = 2.0;
/// The car's wheelbase, m (car1-trb1), for the steering's feed-forward.
const WHEELBASE: f64 = 2.6;
/// The most brake pedal: more locks the wheels, and a locked car does not steer.
const BRAKE_MAX: f64 = 0.6;
/// Stanley's gain on the lateral error, 1/s.
const GAIN: f64 = 2.0;

struct Plan {
    /// Lateral offset of the line from the centre, m (+ left), per point.
    offset: Vec<f64>,
    /// Target speed, m/s, per point.
    speed: Vec<f64>,
    /// The line's curvature, 1/m, per point.
    curvature: Vec<f64>,
    length: f64,
}

fn circle_curvature(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    // Signed curvature of the circle through three points (+ left turn).
    let (abx, aby, bcx, bcy) = (b[0] - a[0], b[1] - a[1], c[0] - b[0], c[1] - b[1]);
    let cross = abx * bcy - aby * bcx;
    let (ab, bc, ca) = ((abx * abx + aby * aby).sqrt(), (bcx * bcx + bcy * bcy).sqrt(), ((c[0] - a[0]).powi(2) + (c[1] - a[1]).powi(2)).sqrt());
    2.0 * cross / (ab * bc * ca).max(1e-9)
}

impl Plan {
    fn new(track: &Track, grip: f64, aero: f64, brake: f64, margin: f64) -> Plan {
        let n = (track.length / STEP).floor() as usize;
        let step = track.length / n as f64;
        let mut centre = Vec::with_capacity(n);
        let mut normal = Vec::with_capacity(n);
        let mut half = Vec::with_capacity(n);
        for i in 0..n {
            let pos = track.pos_at(i as f64 * step, 0.0);
            let seg = &track.segments[pos.segment];
            centre.push(seg.world(pos.along, 0.0));
            let h = seg.heading_at(pos.along);
            normal.push([-h.sin(), h.cos()]);
            half.push((seg.width / 2.0 - margin).max(0.0));
        }
        let point = |offset: &[f64], i: usize| [centre[i][0] + offset[i] * normal[i][0], centre[i][1] + offset[i] * normal[i][1]];
        // The line: the least summed squared curvature within the road
        // (less margin), by projected gradient descent on the offsets of
        // every `span`-th point, coarse spans first (each one's line the
        // next one's start): the second difference of the points is the
        // line's curvature times span^2.
        let mut offset = vec![0.0; n];
        for span in [32usize, 16, 8, 4, 2, 1] {
            for _ in 0..400 {
                let bend: Vec<[f64; 2]> = (0..n)
                    .map(|i| {
                        let (a, b, c) = (point(&offset, (i + n - span) % n), point(&offset, i), point(&offset, (i + span) % n));
                        [a[0] - 2.0 * b[0] + c[0], a[1] - 2.0 * b[1] + c[1]]
                    })
                    .collect();
                for i in (0..n).step_by(1) {
                    let (p, q) = ((i + n - span) % n, (i + span) % n);
                    let g = [bend[p][0] - 2.0 * bend[i][0] + bend[q][0], bend[p][1] - 2.0 * bend[i][1] + bend[q][1]];
                    let along_normal = g[0] * normal[i][0] + g[1] * normal[i][1];
                    offset[i] = (offset[i] - along_normal / 20.0).clamp(-half[i], half[i]);
                }
            }
        }
        let curvature: Vec<f64> = (0..n).map(|i| circle_curvature(point(&offset, (i + n - 1) % n), point(&offset, i), point(&offset, (i + 1) % n))).collect();
        // Cornering speed where grip * (g + aero v^2) = v^2 |k|.
        let mut speed: Vec<f64> = curvature
            .iter()
            .map(|k| {
                let room = k.abs() - grip * aero;
                if room <= 0.0 { 90.0 } else { (grip * 9.81 / room).sqrt().min(90.0) }
            })
            .collect();
        // Braking: twice round the ring backwards.
        for k in (0..2 * n).rev() {
            let (i, next) = (k % n, (k + 1) % n);
            let v_next = speed[next];
            speed[i] = speed[i].min((v_next * v_next + 2.0 * (brake + grip * aero * v_next * v_next) * step).sqrt());
        }
        Plan { offset, speed, curvature, length: track.length }
    }

    /// Interpolated (offset, its slope along the track, curvature, speed) at `dist`.
    fn at(&self, dist: f64) -> (f64, f64, f64, f64) {
        let n = self.offset.len();
        let x = dist.rem_euclid(self.length) / (self.length / n as f64);
        let (i, f) = (x.floor() as usize % n, x.fract());
        let j = (i + 1) % n;
        let lerp = |v: &[f64]| v[i] * (1.0 - f) + v[j] * f;
        let slope = (self.offset[j] - self.offset[i]) / (self.length / n as f64);
        (lerp(&self.offset), slope, lerp(&self.curvature), lerp(&self.speed))
    }
}

fn pedals(plan: &Plan, half_width: f64, s: &Sensors) -> [f32; 3] {
    let v = s.speed_x as f64 / 3.6;
    let dist = s.dist_from_start as f64;
    let (offset, slope, curvature, _) = plan.at(dist + 0.2 * v.max(5.0));
    let (_, _, _, target) = plan.at(dist + 0.1 * v);
    let to_middle = s.track_pos as f64 * half_width;
    let heading_error = s.angle as f64 + slope.atan();
    // Stanley's law: the heading error, plus the lateral error's angle at this speed.
    let steer = (WHEELBASE * curvature).atan() + heading_error + (GAIN * (offset - to_middle) / v.max(5.0)).atan();
    let over = v - target;
    let (accel, brake) = if over < 0.0 { (((-over) * 0.5).min(1.0), 0.0) } else { (0.0, (over * 0.4).min(BRAKE_MAX)) };
    [(steer / STEER_LOCK_RAD as f64).clamp(-1.0, 1.0) as f32, accel as f32, brake as f32]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    assert!(args.len() >= 2, "usage: planner_laps TRACKS LAPS [GRIP AERO BRAKE MARGIN]");
    let laps: u32 = args[1].parse().expect("LAPS is a number");
    let number = |i: usize, default: f64| args.get(i).map_or(default, |a| a.parse().expect("a number"));
    let (grip, aero, brake, margin) = (number(2, 1.1), number(3, 0.0015), number(4, 15.0), number(5, 1.5));
    // PLANNER_TRACE=FROM,TO prints the drive between two distances, m.
    let trace: Option<(f64, f64)> = std::env::var("PLANNER_TRACE").ok().and_then(|v| {
        let (a, b) = v.split_once(',')?;
        Some((a.parse().ok()?, b.parse().ok()?))
    });
    let mut clean_tracks = 0;
    let mut sum = 0.0;
    for track in args[0].split(',') {
        let t = Arc::new(Track::load(track).unwrap_or_else(|e| panic!("{track}: {e}")));
        let plan = Plan::new(&t, grip, aero, brake, margin);
        let mut driver = Driver::new(None, DriverConfig { angles: SCR_FAN, ..DriverConfig::default() });
        let mut session = Session::new(SessionConfig::new(t.clone()));
        let mut s = session.reset(0);
        let (mut off, mut worst, mut ticks, mut first_off) = (0u64, 0.0f32, 0u64, None);
        while session.laps(0) < laps && ticks < 40_000 {
            let half = t.segments[t.segment_at(s.dist_from_start as f64)].width / 2.0;
            let a = driver.complete(&s, pedals(&plan, half, &s));
            if let Some((from, to)) = trace {
                let d = s.dist_from_start as f64;
                if d >= from && d <= to && ticks % 5 == 0 {
                    let (o, slope, k, v) = plan.at(d);
                    eprintln!("{d:7.1} v {:5.1} target {:5.1} pos {:+.3} line {:+.3} slope {slope:+.3} k {k:+.4} angle {:+.3} steer {:+.2} accel {:.2} brake {:.2}", s.speed_x, v * 3.6, s.track_pos, o / half, s.angle, a.steer, a.accel, a.brake);
                }
            }
            s = session.step(&a);
            ticks += 1;
            if s.track_pos.abs() > 1.0 || (s.damage > 0.0 && first_off.is_none()) {
                first_off = first_off.or(Some((s.dist_from_start, s.speed_x, s.track_pos, s.damage)));
            }
            off += u64::from(s.track_pos.abs() > 1.0);
            worst = worst.max(s.track_pos.abs());
        }
        let r = &session.results()[0];
        let clean = r.laps == laps && off == 0 && r.damage == 0.0;
        clean_tracks += usize::from(clean);
        if clean {
            sum += r.best_lap.unwrap_or(0.0);
        }
        let times: Vec<String> = r.lap_times.iter().map(|t| format!("{t:.2}")).collect();
        println!("{track:12} laps {} [{}] max|pos| {worst:.2} damage {:.0} clean {clean} first off/damage (m, km/h, pos, damage) {first_off:?}", r.laps, times.join(", "), r.damage);
    }
    println!("clean on {clean_tracks} of {}, summed best laps of the clean {sum:.2}", args[0].split(',').count());
}
