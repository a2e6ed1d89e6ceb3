//! A driver that plans from the whole track: privileged, it knows the
//! geometry a policy only glimpses through its sensors, so it can teach
//! one (distillation: a student learns from a teacher that cheats, Chen et
//! al. 2019, "Learning by Cheating").
//!
//! The plan is the line of least summed squared curvature within the road
//! (less a margin each side), the speed that line's curvature allows at a
//! lateral grip of `grip * (g + aero * v^2)`, and braking points from a
//! backward pass at `brake` plus the downforce's share, within what the
//! corner's lateral load leaves of the grip (the friction circle). One
//! grip for every corner is not the car, so [`Plan::learn`] then drives
//! the lap in the simulator and, each time the car leaves the road or
//! takes damage, slows the 150 m before that place by 4 % and drives
//! again, until a drive is clean: each corner's speed ends fitted to what
//! the simulator's car can do there. The driving is throttle and brake in
//! proportion to the speed error and Stanley's steering law along the
//! line, with the runtime's gearbox and clutch.
//!
//! Deterministic: the same track and configuration give the same plan.

use std::sync::Arc;

use runtime::{driver::STEER_LOCK_RAD, Driver, DriverConfig, Sensors};

use crate::{
    car::G,
    session::{drive_alone, SCR_FAN},
    SessionConfig, Track,
};

/// Metres between the plan's points.
const STEP: f64 = 2.0;
/// The car's wheelbase, m (car1-trb1), for the steering's feed-forward.
const WHEELBASE: f64 = 2.6;
/// The most brake pedal: more locks the wheels, and a locked car does not steer.
const BRAKE_MAX: f64 = 0.6;
/// Throttle and brake per m/s under and over the plan's speed.
const ACCEL_GAIN: f64 = 1.0;
const BRAKE_GAIN: f64 = 0.4;
/// Stanley's gain on the lateral error, 1/s.
const STANLEY_GAIN: f64 = 2.0;
/// What one learning round takes off the speeds before a failure.
const SLOW_DOWN: f64 = 0.96;
/// How far before a failure a learning round slows the plan, m.
const SLOW_BEFORE_M: f64 = 150.0;
/// Top speed of a plan, m/s (no car1-trb1 reaches it).
const TOP_SPEED: f64 = 90.0;

/// A plan's settings. The defaults are the fastest measured clean on 13
/// of the generalist's 14 training tracks (docs/RESULTS.md section 24).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerConfig {
    /// The tyres' friction coefficient: lateral grip `grip * g` at low speed.
    pub grip: f64,
    /// The downforce's grip per (m/s)^2, over g: `grip * (g + aero * v^2)`.
    pub aero: f64,
    /// The planned deceleration without downforce, m/s^2.
    pub brake: f64,
    /// The metres the line keeps from each edge of the road.
    pub margin: f64,
    /// Learning rounds at most (0: the plan as computed).
    pub rounds: u32,
    /// Laps of each learning drive.
    pub laps: u32,
    /// The |trackPos| from which a learning drive counts the car as
    /// leaving the road: 1 is the road's edge; less keeps room for a
    /// student's errors when the plan teaches one.
    #[serde(default = "road_edge")]
    pub edge: f64,
}

fn road_edge() -> f64 {
    1.0
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig { grip: 1.7, aero: 0.0015, brake: 15.0, margin: 2.0, rounds: 60, laps: 3, edge: road_edge() }
    }
}

impl PlannerConfig {
    /// Whether every setting is one a plan can be made with.
    pub fn check(&self) -> Result<(), String> {
        let positive = [("grip", self.grip), ("brake", self.brake)];
        if let Some((name, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Err(format!("planner {name} must be a positive number, not {v}"));
        }
        let at_least_zero = [("aero", self.aero), ("margin", self.margin)];
        if let Some((name, v)) = at_least_zero.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Err(format!("planner {name} must be a number of 0 or more, not {v}"));
        }
        if self.laps == 0 {
            return Err("planner laps must be 1 or more".into());
        }
        if !(self.edge > 0.0 && self.edge <= 1.0) {
            return Err(format!("planner edge must be over 0 and at most 1, not {}", self.edge));
        }
        Ok(())
    }
}

/// A line and the speeds along it, one point every [`STEP`] metres.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Lateral offset of the line from the centre, m (+ left).
    offset: Vec<f64>,
    /// Target speed, m/s.
    speed: Vec<f64>,
    /// The line's curvature, 1/m (+ left).
    curvature: Vec<f64>,
    /// The cornering speed the grip allows, m/s, before braking.
    limit: Vec<f64>,
    /// Half the road's width, m.
    half_width: Vec<f64>,
    config: PlannerConfig,
    length: f64,
}

/// Signed curvature of the circle through three points (+ a left turn).
fn circle_curvature(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let (abx, aby, bcx, bcy) = (b[0] - a[0], b[1] - a[1], c[0] - b[0], c[1] - b[1]);
    let cross = abx * bcy - aby * bcx;
    let sides = (abx.hypot(aby)) * (bcx.hypot(bcy)) * (c[0] - a[0]).hypot(c[1] - a[1]);
    2.0 * cross / sides.max(1e-9)
}

impl Plan {
    /// The line and the speeds its curvature allows (no learning).
    pub fn new(track: &Track, config: &PlannerConfig) -> Plan {
        let n = ((track.length / STEP).floor() as usize).max(8);
        let step = track.length / n as f64;
        let (mut centre, mut normal, mut half_width) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            let pos = track.pos_at(i as f64 * step, 0.0);
            let seg = &track.segments[pos.segment];
            centre.push(seg.world(pos.along, 0.0));
            let h = seg.heading_at(pos.along);
            normal.push([-h.sin(), h.cos()]);
            half_width.push(seg.width / 2.0);
        }
        let room: Vec<f64> = half_width.iter().map(|h| (h - config.margin).max(0.0)).collect();
        let point = |offset: &[f64], i: usize| [centre[i][0] + offset[i] * normal[i][0], centre[i][1] + offset[i] * normal[i][1]];
        // Projected gradient descent on the offsets of every `span`-th
        // point, coarse spans first (each one's line the next one's start):
        // a point's second difference is the line's curvature times span^2,
        // and the gradient of their summed squares is their own second
        // difference.
        let mut offset = vec![0.0; n];
        for span in [32usize, 16, 8, 4, 2, 1] {
            for _ in 0..400 {
                let bend: Vec<[f64; 2]> = (0..n)
                    .map(|i| {
                        let (a, b, c) = (point(&offset, (i + n - span) % n), point(&offset, i), point(&offset, (i + span) % n));
                        [a[0] - 2.0 * b[0] + c[0], a[1] - 2.0 * b[1] + c[1]]
                    })
                    .collect();
                for i in 0..n {
                    let (p, q) = ((i + n - span) % n, (i + span) % n);
                    let g = [bend[p][0] - 2.0 * bend[i][0] + bend[q][0], bend[p][1] - 2.0 * bend[i][1] + bend[q][1]];
                    let along_normal = g[0] * normal[i][0] + g[1] * normal[i][1];
                    // 1/20: under the inverse of the step's largest gain (16).
                    offset[i] = (offset[i] - along_normal / 20.0).clamp(-room[i], room[i]);
                }
            }
        }
        let curvature: Vec<f64> =
            (0..n).map(|i| circle_curvature(point(&offset, (i + n - 1) % n), point(&offset, i), point(&offset, (i + 1) % n))).collect();
        // Where grip * (g + aero v^2) = v^2 |k|.
        let limit = curvature
            .iter()
            .map(|k| {
                let left = k.abs() - config.grip * config.aero;
                if left <= 0.0 { TOP_SPEED } else { (config.grip * G / left).sqrt().min(TOP_SPEED) }
            })
            .collect();
        let mut plan = Plan { offset, speed: Vec::new(), curvature, limit, half_width, config: *config, length: track.length };
        plan.set_speeds(&vec![1.0; n]);
        plan
    }

    /// [`Plan::new`], then up to `config.rounds` learning drives of
    /// `config.laps` laps (see the module's notes), until one neither
    /// passes `config.edge` nor takes damage. Returns the plan and its last
    /// drive.
    pub fn learn(track: &Arc<Track>, config: &PlannerConfig) -> (Plan, PlanDrive) {
        let mut plan = Plan::new(track, config);
        let n = plan.limit.len();
        let per_point = plan.length / n as f64;
        let mut scale = vec![1.0; n];
        let mut drive = plan.drive(track, config.laps);
        while drive.first_trouble.is_some() && drive.rounds < config.rounds {
            let Some(trouble) = drive.first_trouble else { break };
            let at = (trouble.dist_from_start as f64 / per_point) as i64;
            // From 150 m before the place to 10 m after it.
            for back in -5..=(SLOW_BEFORE_M / per_point) as i64 {
                scale[(at - back).rem_euclid(n as i64) as usize] *= SLOW_DOWN;
            }
            plan.set_speeds(&scale);
            let rounds = drive.rounds + 1;
            drive = PlanDrive { rounds, ..plan.drive(track, config.laps) };
        }
        (plan, drive)
    }

    /// The target speeds for the cornering limits times `scale` (per point).
    fn set_speeds(&mut self, scale: &[f64]) {
        let n = self.limit.len();
        let step = self.length / n as f64;
        let PlannerConfig { grip, aero, brake, .. } = self.config;
        self.speed = self.limit.iter().zip(scale).map(|(v, s)| v * s).collect();
        // Twice round the ring, backwards: a braking zone may cross the line.
        for k in (0..2 * n).rev() {
            let (i, next) = (k % n, (k + 1) % n);
            let v2 = self.speed[next] * self.speed[next];
            let total = grip * (G + aero * v2);
            let lateral = v2 * self.curvature[next].abs();
            let decel = (brake + grip * aero * v2).min((total * total - lateral * lateral).max(1.0).sqrt());
            self.speed[i] = self.speed[i].min((v2 + 2.0 * decel * step).sqrt());
        }
    }

    /// The point at or before `dist` and how far past it, 0..1.
    fn index(&self, dist: f64) -> (usize, usize, f64) {
        let n = self.offset.len();
        let x = dist.rem_euclid(self.length) / (self.length / n as f64);
        let i = (x.floor() as usize).min(n - 1);
        (i, (i + 1) % n, x - i as f64)
    }

    /// Steer, accel and brake at the car's state: steer in the runtime's
    /// units (1 = full lock left), pedals 0..1.
    pub fn pedals(&self, s: &Sensors) -> [f32; 3] {
        let v = s.speed_x as f64 / 3.6;
        let dist = s.dist_from_start as f64;
        // The line where the car will be in 0.2 s, its speed in 0.1 s.
        let (i, j, f) = self.index(dist + 0.2 * v.max(5.0));
        let lerp = |x: &[f64]| x[i] * (1.0 - f) + x[j] * f;
        let (offset, curvature) = (lerp(&self.offset), lerp(&self.curvature));
        let slope = (self.offset[j] - self.offset[i]) / (self.length / self.offset.len() as f64);
        let (i, j, f) = self.index(dist + 0.1 * v);
        let target = self.speed[i] * (1.0 - f) + self.speed[j] * f;
        let half = self.half_width[self.index(dist).0];
        let to_middle = s.track_pos as f64 * half;
        // SCR's angle is the track's heading less the car's; the line's is
        // the track's plus atan(slope).
        let heading_error = s.angle as f64 + slope.atan();
        let steer = (WHEELBASE * curvature).atan() + heading_error + (STANLEY_GAIN * (offset - to_middle) / v.max(5.0)).atan();
        let over = v - target;
        let (accel, brake) = if over < 0.0 { ((-over * ACCEL_GAIN).min(1.0), 0.0) } else { (0.0, (over * BRAKE_GAIN).min(BRAKE_MAX)) };
        [(steer / STEER_LOCK_RAD as f64).clamp(-1.0, 1.0) as f32, accel as f32, brake as f32]
    }

    /// Drives `laps` laps of `track` alone from the grid, the runtime's
    /// gearbox and clutch completing the plan's pedals.
    pub fn drive(&self, track: &Arc<Track>, laps: u32) -> PlanDrive {
        let mut driver = Driver::new(None, DriverConfig { angles: SCR_FAN, ..DriverConfig::default() });
        let mut first_trouble = None;
        // 40,000 ticks: 200 s a lap for 4 laps, past any lap that drives.
        let d = drive_alone(
            SessionConfig::new(track.clone()),
            laps,
            40_000,
            |s| driver.complete(s, self.pedals(s)),
            |s| {
                if s.track_pos.abs() as f64 > self.config.edge || s.damage > 0.0 {
                    first_trouble = first_trouble.or(Some(Trouble { dist_from_start: s.dist_from_start, speed_kmh: s.speed_x, track_pos: s.track_pos, damage: s.damage }));
                }
            },
        );
        let r = d.result;
        PlanDrive {
            clean: r.laps == laps && d.off_ticks == 0 && r.damage == 0.0,
            laps: r.laps,
            lap_times: r.lap_times,
            best_lap: r.best_lap,
            max_abs_track_pos: d.max_abs_track_pos,
            damage: r.damage,
            first_trouble,
            rounds: 0,
        }
    }
}

/// Where a drive first passed its plan's edge or took damage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trouble {
    pub dist_from_start: f32,
    pub speed_kmh: f32,
    pub track_pos: f32,
    pub damage: f32,
}

/// One drive of a plan, alone.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanDrive {
    pub laps: u32,
    pub lap_times: Vec<f64>,
    pub best_lap: Option<f64>,
    pub max_abs_track_pos: f32,
    pub damage: f64,
    /// Every lap, no tick off the road, no damage.
    pub clean: bool,
    pub first_trouble: Option<Trouble>,
    /// The learning rounds before it (0 for a plain drive).
    pub rounds: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g_track_1() -> Arc<Track> {
        Arc::new(Track::load("g-track-1").unwrap())
    }

    /// Learning fits the speeds to the car: a plan too fast for it leaves
    /// the road, its learned plan is clean and still faster than the plan
    /// that was clean from the start, and learning repeats itself exactly.
    #[test]
    fn learning_slows_a_plan_where_it_fails_and_repeats_itself() {
        let track = g_track_1();
        let fast = PlannerConfig { grip: 2.2, laps: 2, rounds: 60, ..PlannerConfig::default() };
        let unlearned = Plan::new(&track, &fast).drive(&track, 2);
        assert!(!unlearned.clean, "{unlearned:?}");
        let (plan, learned) = Plan::learn(&track, &fast);
        assert!(learned.clean && learned.rounds > 0, "{learned:?}");
        let cautious = Plan::new(&track, &PlannerConfig { grip: 0.9, ..fast }).drive(&track, 2);
        assert!(cautious.clean, "{cautious:?}");
        assert!(learned.best_lap.unwrap() < cautious.best_lap.unwrap() - 1.0, "{learned:?} {cautious:?}");
        let (again, drive) = Plan::learn(&track, &fast);
        assert_eq!(drive, learned);
        assert_eq!(again.speed, plan.speed);
    }

    #[test]
    fn the_line_stays_on_the_road_less_its_margin_and_uses_the_width() {
        let track = g_track_1();
        let plan = Plan::new(&track, &PlannerConfig::default());
        let widest = plan.offset.iter().zip(&plan.half_width).map(|(o, h)| o.abs() / (h - 2.0)).fold(0.0, f64::max);
        assert!(widest <= 1.0 + 1e-9, "{widest}");
        assert!(widest > 0.9, "the line reaches the edges in corners: {widest}");
    }

    #[test]
    fn a_config_out_of_range_is_refused() {
        assert!(PlannerConfig::default().check().is_ok());
        for bad in [
            PlannerConfig { grip: 0.0, ..Default::default() },
            PlannerConfig { brake: f64::NAN, ..Default::default() },
            PlannerConfig { aero: -1.0, ..Default::default() },
            PlannerConfig { laps: 0, ..Default::default() },
            PlannerConfig { edge: 0.0, ..Default::default() },
            PlannerConfig { edge: 1.5, ..Default::default() },
        ] {
            assert!(bad.check().is_err(), "{bad:?}");
        }
    }
}
