//! One control tick: sensors in, a safe action out.
//!
//! The policy (or, with no model, the built-in controller) chooses steer,
//! accel and brake; the driver adds what the network never learns: gear
//! shifting by rpm, a slipping clutch at a standing start, recovery when the
//! car is stuck or faces backwards, room for other cars ([`crate::traffic`]),
//! guards against NaN and out-of-range values, and focus requests.

pub use export::Gearbox;

use crate::{
    model::Model,
    obs::{self, BeamHistory, TrackProfile, ACTION_DIM},
    policy::Scratch,
    scr::{Action, Sensors, DEFAULT_ANGLES},
    traffic::{Traffic, TrafficConfig},
};

/// Steering lock of car1-trb1: `steer = 1` turns the wheels 21 degrees.
pub const STEER_LOCK_RAD: f32 = 0.366_519;

/// Tunables of the driver's hand-written parts. Engine numbers are SCR rpm
/// (engine rad/s x 10) for car1-trb1: limiter 9152 rpm = 9584, peak torque
/// near 8000 rpm = 8378 (torque curve in TORCS-PHYSICS.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriverConfig {
    /// Shift up above this SCR rpm (under the 9584 limiter, past peak torque).
    pub upshift_rpm: f32,
    /// When to shift down; a model's file sets it ([`Driver::new`]), so a
    /// policy races with the rule it trained with.
    pub gearbox: Gearbox,
    /// [`Gearbox::CurrentGearRpm`]: shift down below this SCR rpm, low
    /// enough that the rpm after an upshift (ratio 1.9/3.0 .. 0.77/0.9 of
    /// `upshift_rpm`) stays above it.
    pub downshift_rpm: f32,
    /// [`Gearbox::PowerBand`]: shift down while the gear below would turn
    /// the engine under this SCR rpm (under `upshift_rpm`, so the two
    /// never chase each other).
    pub power_band_rpm: f32,
    /// Gear ratios, 1st up (car1-trb1's), for [`Gearbox::PowerBand`].
    pub gear_ratios: [f32; 6],
    /// Highest forward gear.
    pub top_gear: i32,
    /// Ticks to hold a gear after a shift: longer than car1-trb1's 0.15 s
    /// shift, during which the unloaded engine's rpm means nothing.
    pub shift_hold_ticks: u32,
    /// Ticks (20 ms) at under [`DriverConfig::stuck_speed_kmh`] while badly
    /// misaligned before recovery starts.
    pub stuck_ticks: u32,
    /// Speed under which the car counts as not moving, km/h.
    pub stuck_speed_kmh: f32,
    /// Misalignment (|angle|, rad) that counts as stuck when not moving.
    pub stuck_angle_rad: f32,
    /// Longest recovery, ticks; then the driver tries forward again.
    pub max_recovery_ticks: u32,
    /// The rangefinder angles the client sent in its init, degrees.
    pub angles: [f32; 19],
    /// What the driver does near other cars.
    pub traffic: TrafficConfig,
    /// A policy's brake under this is no brake ([`Driver::tick`] only; the
    /// trainer's episodes drive the policy's own). The policies trained
    /// here hold 0.01-0.05 of brake with the throttle down, which on a
    /// straight keeps the car from the rpm of the next upshift; 0: off.
    pub brake_floor: f32,
}

impl Default for DriverConfig {
    fn default() -> Self {
        DriverConfig {
            upshift_rpm: 9000.0,
            gearbox: Gearbox::CurrentGearRpm,
            downshift_rpm: 5000.0,
            power_band_rpm: 8000.0,
            gear_ratios: [3.0, 1.9, 1.4, 1.1, 0.9, 0.77],
            top_gear: 6,
            shift_hold_ticks: 12,
            stuck_ticks: 25,
            stuck_speed_kmh: 5.0,
            stuck_angle_rad: 0.5,
            max_recovery_ticks: 150,
            angles: DEFAULT_ANGLES,
            traffic: TrafficConfig::default(),
            brake_floor: 0.15,
        }
    }
}

/// Who chose the pedals and steering this tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The model's policy (refined when the file says so).
    Policy,
    /// The built-in controller (no model loaded, or the policy gave NaN).
    BuiltIn,
    /// Reverse-out-of-trouble recovery.
    Recovery,
    /// The sensors were unusable (NaN/inf): a gentle stop.
    Guard,
    /// The policy's or built-in controller's action, changed to leave room
    /// for another car ([`crate::traffic`]).
    Traffic,
}

/// The per-car controller. Holds no allocation; owns its scratch buffers.
#[derive(Clone, Debug)]
pub struct Driver<'m> {
    model: Option<Model<'m>>,
    config: DriverConfig,
    scratch: Scratch,
    gear: i32,
    /// The next gear choice starts from the car's gear (a driver taking
    /// over a moving car) rather than first.
    adopt_gear: bool,
    since_shift: u32,
    slow_ticks: u32,
    recovery_ticks: u32,
    traffic: Traffic,
    last_source: Source,
    /// The lap's curvature, for a model whose ObsSpec reads it.
    track: Option<TrackProfile<'m>>,
    /// The rangefinders' recent readings (ObsSpec v3's rates).
    beams: BeamHistory,
}

impl<'m> Driver<'m> {
    /// A driver with a model, or the built-in controller with `None`. A
    /// model brings its file's gearbox.
    pub fn new(model: Option<Model<'m>>, mut config: DriverConfig) -> Self {
        if let Some(m) = &model {
            config.gearbox = m.header.gearbox;
        }
        Driver {
            model,
            config,
            scratch: Scratch::default(),
            gear: 1,
            adopt_gear: true,
            // No shift yet: the first one may come at once.
            since_shift: u32::MAX,
            slow_ticks: 0,
            recovery_ticks: 0,
            traffic: Traffic::default(),
            last_source: Source::BuiltIn,
            track: None,
            beams: BeamHistory::default(),
        }
    }

    /// Gives the driver the track's curvature, which ObsSpec v2 models
    /// read ahead of the car (without it they see a straight road).
    pub fn with_track(mut self, track: TrackProfile<'m>) -> Self {
        self.track = Some(track);
        self
    }

    /// Forgets per-race state (after `***restart***`).
    pub fn reset(&mut self) {
        self.gear = 1;
        self.adopt_gear = true;
        self.since_shift = u32::MAX;
        self.slow_ticks = 0;
        self.recovery_ticks = 0;
        self.traffic.reset();
        self.beams.reset();
    }

    /// Who chose the last action.
    pub fn last_source(&self) -> Source {
        self.last_source
    }

    /// The model, if one is loaded.
    pub fn model(&self) -> Option<&Model<'m>> {
        self.model.as_ref()
    }

    /// The configuration.
    pub fn config(&self) -> &DriverConfig {
        &self.config
    }

    /// One tick.
    pub fn tick(&mut self, s: &Sensors) -> Action {
        // Every tick, whoever drives it, so that a rate spans its ticks.
        let beam_rates = self.keep_beams(s);
        let vital = [s.angle, s.track_pos, s.speed_x, s.rpm];
        if vital.iter().any(|v| !v.is_finite()) {
            self.last_source = Source::Guard;
            self.slow_ticks = 0;
            return Action { accel: 0.0, brake: 0.3, gear: self.gear.max(1), ..Action::default() };
        }
        if self.update_stuck(s) {
            self.last_source = Source::Recovery;
            return self.recovery_action(s);
        }
        let (pedals, source) = match &self.model {
            Some(model) => {
                let spec = model.obs_spec();
                let observation = spec.encode(s, self.track.as_ref(), &beam_rates);
                let [steer, accel, brake] = model.act(&observation[..spec.dim()], &mut self.scratch);
                if [steer, accel, brake].iter().all(|v| v.is_finite()) {
                    let brake = if brake < self.config.brake_floor { 0.0 } else { brake };
                    ([steer, accel, brake], Source::Policy)
                } else {
                    (self.built_in(s), Source::BuiltIn)
                }
            }
            None => (self.built_in(s), Source::BuiltIn),
        };
        let (pedals, made_room) = self.traffic.apply(&self.config.traffic, s, obs::clip_action(pedals));
        self.last_source = if made_room { Source::Traffic } else { source };
        self.complete(s, pedals)
    }

    /// A tick on which the car keeps an earlier decision's `pedals` (a
    /// decision held for several ticks): [`Driver::complete`], with the
    /// tick's rangefinders kept as [`Driver::tick`] keeps them, so that
    /// ObsSpec v3's rates span the same time at the next decision.
    pub fn hold(&mut self, s: &Sensors, pedals: [f32; ACTION_DIM]) -> Action {
        self.keep_beams(s);
        self.complete(s, pedals)
    }

    /// Keeps the tick's rangefinders and gives their rates, for a model
    /// that reads them (v3); other drivers skip the history (rates 0).
    fn keep_beams(&mut self, s: &Sensors) -> [f32; obs::BEAMS] {
        match &self.model {
            Some(m) if m.obs_spec().reads_beam_rates() => self.beams.next_rates(&s.track),
            _ => [0.0; obs::BEAMS],
        }
    }

    /// Turns steer, accel and brake (from a policy, clipped here) into the
    /// full action: gear by rpm, launch clutch, focus. The trainer's
    /// environments call this, so a policy trains on exactly the gear and
    /// clutch logic it will drive with.
    pub fn complete(&mut self, s: &Sensors, pedals: [f32; ACTION_DIM]) -> Action {
        let [steer, accel, brake] = obs::clip_action(pedals);
        let gear = self.shift(s);
        Action {
            accel,
            brake,
            gear,
            steer,
            clutch: launch_clutch(s, gear),
            focus: focus_toward_track(s),
            meta: 0,
        }
    }

    /// The hand-written controller: steer along the track axis, a target speed
    /// from the free distance ahead, brake when well over it.
    pub fn built_in(&self, s: &Sensors) -> [f32; ACTION_DIM] {
        let off_track = s.track_pos.abs() > 1.0;
        let steer = (s.angle - s.track_pos * 0.5) / STEER_LOCK_RAD;
        let ahead = self.free_distance_ahead(s);
        // 60 km/h plus 0.8 km/h per free metre, capped; 50 km/h off the track.
        let target = if off_track { 50.0 } else { 60.0 + ahead.min(180.0) * 0.8 };
        let accel = if s.speed_x < target { 1.0 } else { 0.0 };
        let over = s.speed_x - target;
        let brake = if over > 10.0 { (over / 40.0).min(1.0) } else { 0.0 };
        // Ease off when the car is sliding sideways.
        let accel = if (s.angle.abs() > 0.35) && s.speed_x > 40.0 { accel * 0.3 } else { accel };
        [steer, accel, brake]
    }

    /// The longest rangefinder within 10 degrees of straight ahead, m; 200
    /// when the client asked for no beam there (or the car is off track).
    fn free_distance_ahead(&self, s: &Sensors) -> f32 {
        let mut best = -1.0f32;
        for (angle, d) in self.config.angles.iter().zip(s.track) {
            if angle.abs() <= 10.0 && d.is_finite() {
                best = best.max(d);
            }
        }
        if best < 0.0 {
            200.0
        } else {
            best
        }
    }

    /// Counts ticks spent slow and misaligned (or backwards); returns whether
    /// recovery is on.
    fn update_stuck(&mut self, s: &Sensors) -> bool {
        if self.recovery_ticks > 0 {
            self.recovery_ticks += 1;
            let aligned = s.angle.abs() < self.config.stuck_angle_rad * 0.5 && s.track_pos.abs() < 1.0;
            if aligned || self.recovery_ticks > self.config.max_recovery_ticks {
                self.recovery_ticks = 0;
                self.slow_ticks = 0;
                self.gear = 1;
                return false;
            }
            return true;
        }
        let stuck_now = s.speed_x.abs() < self.config.stuck_speed_kmh
            && (s.angle.abs() > self.config.stuck_angle_rad || s.track_pos.abs() > 1.0)
            && s.cur_lap_time > 0.0;
        self.slow_ticks = if stuck_now { self.slow_ticks + 1 } else { 0 };
        if self.slow_ticks > self.config.stuck_ticks {
            self.recovery_ticks = 1;
            return true;
        }
        false
    }

    /// Reverse with the wheels turned so the nose swings toward the track
    /// direction (in reverse, steering the other way turns the nose the same).
    fn recovery_action(&mut self, s: &Sensors) -> Action {
        self.gear = -1;
        let steer = (-s.angle / STEER_LOCK_RAD).clamp(-1.0, 1.0);
        Action { accel: 0.5, brake: 0.0, gear: -1, steer, clutch: 0.0, focus: 0, meta: 0 }
    }

    /// Sequential rpm-based gear choice: one gear at a time, then a hold.
    /// Before the start (the clock is negative) the car waits in first: the
    /// engine revs freely there and its rpm says nothing about the gear.
    fn shift(&mut self, s: &Sensors) -> i32 {
        let c = &self.config;
        if core::mem::take(&mut self.adopt_gear) && s.gear >= 1 {
            self.gear = s.gear;
        }
        let mut gear = self.gear.clamp(1, c.top_gear);
        self.since_shift = self.since_shift.saturating_add(1);
        if s.cur_lap_time < 0.0 && s.dist_raced <= 0.0 {
            gear = 1;
        } else if self.since_shift > c.shift_hold_ticks {
            if s.rpm > c.upshift_rpm && gear < c.top_gear {
                gear += 1;
            } else if gear > 1 && self.shift_down(s.rpm, gear) {
                gear -= 1;
            }
        }
        if gear != self.gear {
            self.since_shift = 0;
        }
        self.gear = gear;
        gear
    }

    /// Whether to leave `gear` (2 or higher) for the one below at `rpm`.
    fn shift_down(&self, rpm: f32, gear: i32) -> bool {
        let c = &self.config;
        match c.gearbox {
            Gearbox::CurrentGearRpm => rpm < c.downshift_rpm,
            Gearbox::PowerBand => {
                let r = &c.gear_ratios;
                let g = (gear as usize).min(r.len());
                rpm * r[g - 2] / r[g - 1] < c.power_band_rpm
            }
        }
    }
}

/// A slipping clutch while pulling away in first: fully pressed (0.5 of
/// travel is the bite point) at standstill, released by 10 km/h.
fn launch_clutch(s: &Sensors, gear: i32) -> f32 {
    if gear == 1 && s.speed_x < 10.0 && s.speed_x >= 0.0 {
        0.5 * (1.0 - s.speed_x / 10.0)
    } else {
        0.0
    }
}

/// Points the focus beams where the track goes (degrees, -90..90).
fn focus_toward_track(s: &Sensors) -> i32 {
    let deg = s.angle.to_degrees();
    // `as` saturates; `round` keeps it deterministic.
    libm::roundf(deg.clamp(-90.0, 90.0)) as i32
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    fn moving(speed: f32, rpm: f32) -> Sensors {
        Sensors { speed_x: speed, rpm, cur_lap_time: 10.0, ..Sensors::IDLE }
    }

    /// Ticks the driver `n` times with the same sensors; returns the gears.
    fn gears(d: &mut Driver<'_>, s: &Sensors, n: usize) -> std::vec::Vec<i32> {
        (0..n).map(|_| d.tick(s).gear).collect()
    }

    #[test]
    fn shifts_one_gear_then_holds_through_the_shift() {
        let mut d = Driver::new(None, DriverConfig::default());
        let hold = DriverConfig::default().shift_hold_ticks as usize;
        let up = gears(&mut d, &moving(50.0, 9500.0), 2 * hold + 2);
        assert_eq!(up[0], 2, "first tick shifts at once");
        assert!(up[1..=hold].iter().all(|&g| g == 2), "held during the shift: {up:?}");
        assert_eq!(up[hold + 1], 3);
        let steady = gears(&mut d, &moving(60.0, 7000.0), 3);
        assert!(steady.iter().all(|&g| g == 3));
        let down = gears(&mut d, &moving(30.0, 3000.0), 3 * hold);
        assert_eq!(*down.last().unwrap(), 1);
        assert!(down.windows(2).all(|w| w[0] - w[1] <= 1), "one gear at a time: {down:?}");
    }

    #[test]
    fn the_power_band_gearbox_shifts_down_while_the_gear_below_stays_under_its_rpm() {
        // In 4th at 5,700 rpm: 3rd would turn 5,700 x 1.4 / 1.1 = 7,255.
        let adopt_4th = |gearbox| {
            let mut d = Driver::new(None, DriverConfig { gearbox, ..DriverConfig::default() });
            d.tick(&Sensors { gear: 4, ..moving(130.0, 5700.0) });
            d
        };
        let mut current = adopt_4th(Gearbox::CurrentGearRpm);
        assert_eq!(current.tick(&moving(130.0, 5700.0)).gear, 4, "over 5,000 rpm: stays");
        let mut power = adopt_4th(Gearbox::PowerBand);
        let hold = DriverConfig::default().shift_hold_ticks as usize;
        let down = gears(&mut power, &moving(130.0, 5700.0), hold);
        assert!(down.iter().all(|&g| g == 3), "3rd would stay under 8,000 rpm: {down:?}");
        // In 3rd at 7,255 rpm, 2nd would turn 9,846: stays.
        assert!(gears(&mut power, &moving(130.0, 7255.0), hold + 2).iter().all(|&g| g == 3));
    }

    #[test]
    fn waits_in_first_before_the_start() {
        let mut d = Driver::new(None, DriverConfig::default());
        let grid = Sensors { cur_lap_time: -0.5, rpm: 9600.0, ..Sensors::IDLE };
        assert!(gears(&mut d, &grid, 40).iter().all(|&g| g == 1));
    }

    #[test]
    fn standing_start_slips_the_clutch() {
        let mut d = Driver::new(None, DriverConfig::default());
        let a = d.tick(&Sensors { rpm: 1000.0, cur_lap_time: -0.5, ..Sensors::IDLE });
        assert_eq!((a.gear, a.accel, a.clutch), (1, 1.0, 0.5));
        assert_eq!(d.tick(&moving(20.0, 6000.0)).clutch, 0.0);
    }

    #[test]
    fn steers_back_to_the_axis_and_brakes_for_walls() {
        let d = Driver::new(None, DriverConfig::default());
        let left = Sensors { track_pos: 0.8, ..moving(100.0, 6000.0) };
        assert!(d.built_in(&left)[0] < 0.0, "right of the axis... steer right");
        let wall = Sensors { track: [20.0; 19], ..moving(250.0, 9000.0) };
        let [_, accel, brake] = d.built_in(&wall);
        assert_eq!(accel, 0.0);
        assert!(brake > 0.5);
    }

    #[test]
    fn room_for_another_car_is_made_and_said_so() {
        let mut alone = Driver::new(None, DriverConfig::default());
        let mut crowded = Driver::new(None, DriverConfig::default());
        // Closing on a car 1 m nearer each tick, straight ahead.
        for k in 0..10 {
            let s = moving(150.0, 8000.0);
            let mut near = s;
            near.opponents[18] = 20.0 - k as f32;
            let (a, b) = (alone.tick(&s), crowded.tick(&near));
            assert_eq!(alone.last_source(), Source::BuiltIn, "alone the guard never acts");
            if k > 3 {
                assert_eq!(crowded.last_source(), Source::Traffic);
                assert!(b.accel < a.accel && b.brake > a.brake, "lifts and brakes: {b:?} against {a:?}");
            }
        }
    }

    #[test]
    fn nan_sensors_get_a_gentle_stop() {
        let mut d = Driver::new(None, DriverConfig::default());
        let a = d.tick(&Sensors { angle: f32::NAN, ..moving(100.0, 6000.0) });
        assert_eq!(d.last_source(), Source::Guard);
        assert_eq!((a.accel, a.steer), (0.0, 0.0));
        assert!(a.brake > 0.0 && a.gear >= 1);
    }

    #[test]
    fn stuck_facing_the_wall_reverses_then_recovers() {
        let mut d = Driver::new(None, DriverConfig::default());
        let stuck = Sensors { angle: 1.2, ..moving(0.5, 2000.0) };
        let mut reversed = false;
        for _ in 0..30 {
            let a = d.tick(&stuck);
            reversed |= a.gear == -1;
        }
        assert!(reversed && d.last_source() == Source::Recovery);
        let a = d.tick(&stuck);
        assert!(a.steer < 0.0, "nose swings toward the track while reversing");
        let aligned = Sensors { angle: 0.05, ..moving(-5.0, 2000.0) };
        let a = d.tick(&aligned);
        assert_eq!(d.last_source(), Source::BuiltIn);
        assert_eq!(a.gear, 1);
    }

    #[test]
    fn backwards_and_off_track_count_as_stuck() {
        let mut d = Driver::new(None, DriverConfig::default());
        let off = Sensors { track_pos: 1.5, track: [-1.0; 19], ..moving(0.0, 1000.0) };
        for _ in 0..30 {
            d.tick(&off);
        }
        assert_eq!(d.last_source(), Source::Recovery);
    }

    #[test]
    fn focus_follows_the_track() {
        let mut d = Driver::new(None, DriverConfig::default());
        let a = d.tick(&Sensors { angle: -0.5, ..moving(100.0, 6000.0) });
        assert_eq!(a.focus, -29);
    }
}
