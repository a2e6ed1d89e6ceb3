//! A race in process: cars on a track, stepped one SCR tick (10 or 11
//! physics steps, as TORCS's race clock gives them) at a time, with every
//! SCR sensor computed as TORCS's SCR server does. No sockets, no strings:
//! the trainer and the tests call this.

use std::sync::Arc;

use runtime::{Action, Sensors};

use crate::{
    car::{Car, CarParams, Controls, DT},
    rng::Rng,
    track::{wrap_angle, Track},
};

/// Control period, s: TORCS calls its robots once this much simulated time
/// has passed (raceengine.cpp's RCM_MAX_DT_ROBOTS); [`RaceClock`] says how
/// many physics steps that takes.
pub const TICK: f64 = 0.02;
/// The most physics steps one tick takes: the tick that spans the green light.
const MAX_STEPS_PER_TICK: usize = 24;
/// Focus beams are served at most once per this much race time (the capture
/// shows a reading every 46-50 ticks).
const FOCUS_COOLDOWN: f64 = 0.92;

/// TORCS's race clock (raceengine.cpp ReOneStep), emulated step by step in
/// the same double arithmetic: the simulated time starts at -2 s, grows by
/// one physics step ([`DT`]) at a time and restarts at 0 at the green light,
/// and the robots are called whenever it has moved on by at least [`TICK`]
/// since their last call. As 0.002 is not exact in binary, ten steps sum to
/// just under 0.02 s at some clock values, and the tick then takes eleven:
/// 40-70 % of the ticks in a race's first 150 s, none after (TORCS's own
/// capture: every tick's time reproduced, two tracks, 18,700 ticks). A
/// fixed ten steps would give a client 10 % more decisions there than it
/// gets in TORCS.
#[derive(Clone, Copy, Debug, PartialEq)]
struct RaceClock {
    /// TORCS's `currentTime`, s.
    now: f64,
    /// Its value at the robots' last call (`_reLastTime`).
    last_call: f64,
    /// Past the green light.
    running: bool,
}

/// The physics steps of one tick: whether each runs the race (else the car
/// waits on the grid), and the clock after it.
struct TickSteps {
    steps: [(bool, f64); MAX_STEPS_PER_TICK],
    len: usize,
}

impl RaceClock {
    /// As TORCS sets it before a race (racemain.cpp), up to the robots'
    /// first call, at -0.98 s.
    fn at_first_call() -> RaceClock {
        let mut clock = RaceClock { now: -2.0, last_call: -1.0, running: false };
        while !clock.robots_due() {
            clock.now += DT;
        }
        clock.last_call = clock.now;
        clock
    }

    /// The steps up to the robots' next call.
    fn advance(&mut self) -> TickSteps {
        let mut tick = TickSteps { steps: [(false, 0.0); MAX_STEPS_PER_TICK], len: 0 };
        loop {
            self.now += DT;
            if !self.running && self.now >= 0.0 {
                // The green light resynchronises the clock.
                self.running = true;
                self.now = 0.0;
                self.last_call = 0.0;
            }
            tick.steps[tick.len] = (self.running, self.now);
            tick.len += 1;
            if self.robots_due() || tick.len == MAX_STEPS_PER_TICK {
                self.last_call = self.now;
                return tick;
            }
        }
    }

    /// ReOneStep's test: a tick's worth of simulated time since the last call.
    fn robots_due(&self) -> bool {
        self.now - self.last_call >= TICK
    }

    /// The race time the robots read at this call: TORCS's lap clock was
    /// last set after the step before it.
    fn reported(&self) -> f64 {
        self.last_call - DT
    }
}

/// How a session is set up.
#[derive(Clone, Debug)]
pub struct SessionConfig {
    /// The track.
    pub track: Arc<Track>,
    /// The car model (car1-trb1 by default).
    pub car: CarParams,
    /// Number of cars (grid slots 0..n).
    pub cars: usize,
    /// SCR `-noisy`: multiplicative Gaussian noise on track, opponents, focus.
    pub noisy: bool,
    /// Rangefinder angles per car, degrees.
    pub angles: Vec<[f32; 19]>,
}

impl SessionConfig {
    /// One car1-trb1 with the SCR client's default fan.
    pub fn new(track: Arc<Track>) -> SessionConfig {
        SessionConfig { track, car: CarParams::car1_trb1(), cars: 1, noisy: false, angles: vec![SCR_FAN] }
    }
}

/// The SCR client's standard fan, degrees.
pub const SCR_FAN: [f32; 19] =
    [-90., -75., -60., -45., -30., -20., -15., -10., -5., 0., 5., 10., 15., 20., 30., 45., 60., 75., 90.];

/// Per-car race bookkeeping.
#[derive(Clone, Debug, Default)]
struct RaceState {
    crossings: u32,
    started_behind: bool,
    laps: u32,
    lap_start: f64,
    last_lap: f64,
    best_lap: Option<f64>,
    lap_times: Vec<f64>,
    dist_raced: f64,
    last_dist: f64,
    focus_request: i32,
    last_focus: f64,
    action: Action,
}

impl RaceState {
    /// Counts the distance raced and the laps after a physics step that left
    /// the car `d` metres from the start line at race time `now`: TORCS
    /// (ReManage) checks the line after every step, so a lap's time has the
    /// step's resolution, not the tick's.
    fn follow(&mut self, track: &Track, d: f64, now: f64) {
        let mut delta = d - self.last_dist;
        if delta < -track.length / 2.0 {
            delta += track.length;
            self.crossings += 1;
            if !(self.crossings == 1 && self.started_behind) {
                let lap = now - self.lap_start;
                self.last_lap = lap;
                self.lap_times.push(lap);
                self.best_lap = Some(self.best_lap.map_or(lap, |b: f64| b.min(lap)));
                self.laps += 1;
                self.lap_start = now;
            }
        } else if delta > track.length / 2.0 {
            delta -= track.length;
            self.crossings = self.crossings.saturating_sub(1);
        }
        self.dist_raced += delta;
        self.last_dist = d;
    }
}

/// A car's result at the end.
#[derive(Clone, Debug, PartialEq)]
pub struct CarResult {
    /// Laps completed.
    pub laps: u32,
    /// Each lap's time, s.
    pub lap_times: Vec<f64>,
    /// Fastest lap.
    pub best_lap: Option<f64>,
    /// Damage.
    pub damage: f64,
    /// Distance raced, m.
    pub dist_raced: f64,
}

/// A race in process.
#[derive(Clone, Debug)]
pub struct Session {
    config: SessionConfig,
    cars: Vec<Car>,
    race: Vec<RaceState>,
    clock: RaceClock,
    rng: Rng,
}

impl Session {
    /// A session at its start grid (call [`Session::reset`] to start).
    pub fn new(config: SessionConfig) -> Session {
        let mut s = Session { cars: Vec::new(), race: Vec::new(), clock: RaceClock::at_first_call(), rng: Rng::new(0), config };
        s.reset(0);
        s
    }

    /// Sets car `i`'s rangefinder angles (from its client's init).
    pub fn set_angles(&mut self, i: usize, angles: [f32; 19]) {
        if self.config.angles.len() <= i {
            self.config.angles.resize(i + 1, SCR_FAN);
        }
        self.config.angles[i] = angles;
    }

    /// The track.
    pub fn track(&self) -> &Track {
        &self.config.track
    }

    /// The cars, for inspection.
    pub fn cars(&self) -> &[Car] {
        &self.cars
    }

    /// Puts every car back on the grid; `seed` drives the sensor noise.
    /// Returns car 0's first sensor message.
    pub fn reset(&mut self, seed: u64) -> Sensors {
        let track = self.config.track.clone();
        self.cars = (0..self.config.cars)
            .map(|i| {
                let (pos, yaw) = track.grid_slot(i);
                Car::new(self.config.car.clone(), &track, pos, yaw)
            })
            .collect();
        self.race = self
            .cars
            .iter()
            .map(|c| {
                let d = track.dist(&c.track_pos);
                RaceState {
                    started_behind: d > track.length / 2.0,
                    last_dist: d,
                    last_focus: f64::NEG_INFINITY,
                    focus_request: 360,
                    ..RaceState::default()
                }
            })
            .collect();
        self.clock = RaceClock::at_first_call();
        self.rng = Rng::new(seed ^ 0x5DEE_CE66_D1CE_5EED);
        self.sensors(0)
    }

    /// Like [`Session::reset`], but car 0 starts `dist` metres along the
    /// track, `to_middle` metres left of its middle, heading along it at
    /// `speed` m/s (the training's exploring starts), with the race already
    /// under way (no prestart: the car would wait in first). Its first
    /// crossing of the line completes no lap: laps count from there on.
    pub fn reset_rolling(&mut self, seed: u64, dist: f64, to_middle: f64, speed: f64) -> Sensors {
        self.reset(seed);
        let track = self.config.track.clone();
        self.cars[0] = Car::rolling(self.config.car.clone(), &track, track.pos_at(dist, to_middle), speed);
        let race = &mut self.race[0];
        race.started_behind = true;
        race.last_dist = track.dist(&self.cars[0].track_pos);
        // The clock at the robots' first call after the green light.
        while !self.clock.running {
            self.clock.advance();
        }
        self.sensors(0)
    }

    /// Race clock of the current tick, s, as the robots read it (negative
    /// before the start).
    pub fn clock(&self) -> f64 {
        self.clock.reported()
    }

    /// One tick for car 0 alone; returns its next sensors.
    pub fn step(&mut self, action: &Action) -> Sensors {
        self.step_all(std::slice::from_ref(action));
        self.sensors(0)
    }

    /// One tick for every car (actions by car index; missing ones reuse the
    /// last action, as the SCR server does on a timeout).
    pub fn step_all(&mut self, actions: &[Action]) {
        for (i, a) in actions.iter().enumerate().take(self.race.len()) {
            self.race[i].action = *a;
        }
        let track = self.config.track.clone();
        let tick = self.clock.advance();
        for (car, race) in self.cars.iter_mut().zip(&mut self.race) {
            let a = race.action;
            race.focus_request = a.focus;
            let ctl = Controls {
                steer: a.steer as f64,
                accel: a.accel as f64,
                brake: a.brake as f64,
                clutch: a.clutch as f64,
                gear: a.gear,
            };
            let contacts = car.contacts(&track);
            let mut held = false;
            for &(running, now) in &tick.steps[..tick.len] {
                if !running {
                    // Held on the grid in neutral; the engine revs freely.
                    // TORCS (simu.cpp) writes neutral over the robot's gear
                    // then, so the tick that spans the green light ends in
                    // neutral too: first waits for the next call.
                    car.rev_in_neutral(&Controls { gear: 0, ..ctl });
                    held = true;
                    continue;
                }
                let ctl = if held { Controls { gear: 0, ..ctl } } else { ctl };
                car.step(&ctl, &track, &contacts);
                race.follow(&track, track.dist(&car.track_pos), now);
            }
        }
        self.resolve_contacts();
    }

    /// Cars closer than a body width push apart and share damage: the
    /// simple contact model that stands in for TORCS's SOLID collisions.
    fn resolve_contacts(&mut self) {
        let n = self.cars.len();
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (&self.cars[i], &self.cars[j]);
                let d = [b.pos[0] - a.pos[0], b.pos[1] - a.pos[1]];
                let dist = d[0].hypot(d[1]);
                let min = a.params.body[1];
                if dist >= min || dist < 1e-9 {
                    continue;
                }
                let n_ = [d[0] / dist, d[1] / dist];
                let closing = (a.vel[0] - b.vel[0]) * n_[0] + (a.vel[1] - b.vel[1]) * n_[1];
                let push = (min - dist) / 2.0;
                let (left, right) = self.cars.split_at_mut(j);
                let (a, b) = (&mut left[i], &mut right[0]);
                for (k, nk) in n_.iter().enumerate() {
                    a.pos[k] -= nk * push;
                    b.pos[k] += nk * push;
                    if closing > 0.0 {
                        a.vel[k] -= nk * closing;
                        b.vel[k] += nk * closing;
                    }
                }
                if closing > 0.0 {
                    let hit = 10.0 * 0.5 * closing * closing;
                    a.damage += hit;
                    b.damage += hit;
                }
            }
        }
    }

    /// Car `i`'s sensors for the current tick.
    pub fn sensors(&mut self, i: usize) -> Sensors {
        let track = self.config.track.clone();
        let car = &self.cars[i];
        let seg = &track.segments[car.track_pos.segment];
        let half = seg.width / 2.0;
        let track_pos = car.track_pos.to_middle / half;
        let tangent = seg.heading_at(car.track_pos.along);
        let angle = wrap_angle(tangent - car.yaw);
        let v = car.local_velocity();
        let on_track = track_pos.abs() <= 1.0;
        let angles = self.config.angles.get(i).copied().unwrap_or(SCR_FAN);
        let mut s = Sensors::IDLE;
        s.angle = angle as f32;
        s.cur_lap_time = (self.clock() - self.race[i].lap_start) as f32;
        s.damage = car.damage.floor() as f32;
        s.dist_from_start = track.dist(&car.track_pos) as f32;
        s.dist_raced = self.race[i].dist_raced.max(0.0) as f32;
        s.fuel = car.fuel as f32;
        s.gear = car.gear;
        s.last_lap_time = self.race[i].last_lap as f32;
        s.rpm = (car.engine * 10.0) as f32;
        s.speed_x = (v[0] * 3.6) as f32;
        s.speed_y = (v[1] * 3.6) as f32;
        // The car riding the road: its velocity up the road's slope, and its
        // body's on its springs.
        let [gx, gy] = seg.height_gradient_at(car.track_pos.along);
        s.speed_z = ((car.vel[0] * gx + car.vel[1] * gy + car.heave_speed()) * 3.6) as f32;
        s.track_pos = track_pos as f32;
        let spin = car.wheel_spin_scr();
        s.wheel_spin_vel = spin.map(|w| w as f32);
        s.z = car.z() as f32;
        if on_track {
            for (o, a) in s.track.iter_mut().zip(angles) {
                *o = track.ray(&car.track_pos, car.yaw - (a as f64).to_radians()) as f32;
            }
        } else {
            s.track = [-1.0; 19];
        }
        // Focus: the previous tick's request, at most once per cooldown.
        let request = self.race[i].focus_request;
        let now = self.clock();
        if on_track && (-90..=90).contains(&request) && now - self.race[i].last_focus >= FOCUS_COOLDOWN {
            for (k, o) in s.focus.iter_mut().enumerate() {
                let a = (request + k as i32 - 2) as f64;
                *o = track.ray(&car.track_pos, car.yaw - a.to_radians()) as f32;
            }
            self.race[i].last_focus = now;
        }
        // Opponents: nearest car per 10-degree sector around this one.
        let (cy, sy) = (car.yaw.cos(), car.yaw.sin());
        for (j, other) in self.cars.iter().enumerate() {
            if j == i {
                continue;
            }
            let d = [other.pos[0] - car.pos[0], other.pos[1] - car.pos[1]];
            let dist = d[0].hypot(d[1]);
            if dist >= 200.0 {
                continue;
            }
            let local = [d[0] * cy + d[1] * sy, -d[0] * sy + d[1] * cy];
            // Sector 0 starts straight behind and runs clockwise seen from
            // above (-180 deg .. -170 deg measured from the heading).
            let rel = (-local[1]).atan2(local[0]).to_degrees();
            let sector = (((rel + 180.0) / 10.0) as usize).min(35);
            s.opponents[sector] = s.opponents[sector].min(dist as f32);
        }
        let mine = self.race[i].dist_raced;
        s.race_pos = 1 + self.race.iter().enumerate().filter(|(j, r)| *j != i && r.dist_raced > mine).count() as i32;
        if self.config.noisy {
            for t in s.track.iter_mut().filter(|t| **t > 0.0) {
                *t *= self.rng.gauss(1.0, 0.1) as f32;
            }
            for o in s.opponents.iter_mut().filter(|o| **o < 200.0) {
                *o *= self.rng.gauss(1.0, 0.02) as f32;
            }
            for f in s.focus.iter_mut().filter(|f| **f > 0.0) {
                *f *= self.rng.gauss(1.0, 0.01) as f32;
            }
        }
        s
    }

    /// Each car's result so far.
    pub fn results(&self) -> Vec<CarResult> {
        self.cars
            .iter()
            .zip(&self.race)
            .map(|(c, r)| CarResult {
                laps: r.laps,
                lap_times: r.lap_times.clone(),
                best_lap: r.best_lap,
                damage: c.damage,
                dist_raced: r.dist_raced,
            })
            .collect()
    }

    /// Laps completed by car `i`.
    pub fn laps(&self, i: usize) -> u32 {
        self.race[i].laps
    }

    /// Car `i`'s time on its current lap, s (negative before the start).
    pub fn cur_lap_time(&self, i: usize) -> f64 {
        self.clock() - self.race[i].lap_start
    }
}

/// One car's drive alone from the grid ([`drive_alone`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SoloDrive {
    pub result: CarResult,
    /// Ticks driven.
    pub ticks: u64,
    /// Ticks with |trackPos| over 1.
    pub off_ticks: u64,
    /// The largest |trackPos| of any tick.
    pub max_abs_track_pos: f32,
}

/// Drives car 0 of `config` alone from its grid (seed 0) until it has
/// completed `laps` or `max_ticks` have passed: `control` answers each
/// tick's sensors, and `watch` sees the sensors each step returns.
pub fn drive_alone(
    config: SessionConfig,
    laps: u32,
    max_ticks: u64,
    mut control: impl FnMut(&Sensors) -> Action,
    mut watch: impl FnMut(&Sensors),
) -> SoloDrive {
    let mut session = Session::new(config);
    let mut s = session.reset(0);
    let (mut ticks, mut off_ticks, mut max_abs_track_pos) = (0, 0, 0.0f32);
    while session.laps(0) < laps && ticks < max_ticks {
        s = session.step(&control(&s));
        ticks += 1;
        watch(&s);
        off_ticks += u64::from(s.track_pos.abs() > 1.0);
        max_abs_track_pos = max_abs_track_pos.max(s.track_pos.abs());
    }
    let result = session.results().swap_remove(0);
    SoloDrive { result, ticks, off_ticks, max_abs_track_pos }
}
