//! Environments with Gymnasium semantics over the SCR sensor stream: the
//! embedded simulator in process (default) or any SCR server over UDP.
//!
//! Observation and action mapping come from `runtime` (ObsSpec v1,
//! `Driver::complete` for gear, clutch and focus), so a policy trains on
//! exactly what it will drive with. Reward and termination follow the design
//! (after DDPG-Keras-Torcs):
//!
//! * reward = speedX cos(angle) - |speedX sin(angle)| - speedX |trackPos|
//!   (speedX in km/h as sent), or with `Rules::reward` the progress along
//!   the track (`Reward::Progress`, for pace);
//! * terminated: off the track (|trackPos| > 1, `Rules::edge`), facing backwards
//!   (cos(angle) < 0), or no progress (< 5 km/h after 100 ticks);
//!   (`Rules::stall_ticks` makes that N consecutive slow ticks instead);
//! * truncated: the step limit.
//!
//! Two [`Rules`] change that for every algorithm alike, because measurements
//! showed the DDPG-Keras-Torcs form holding learning back (README,
//! "Learning from scratch"); `Rules::DDPG_KERAS_TORCS` keeps the original:
//!
//! * `crash_penalty`: a terminal tick also earns `-crash_penalty`. Without
//!   it, ending the episode costs only the rewards the car would have
//!   earned, so when those are negative (a weaving, off-centre car) a crash
//!   or a stop is the best the critic knows;
//! * `action_repeat`: one decision holds its action for this many ticks
//!   (rewards summed), so gamma 0.99 looks `action_repeat` times further
//!   ahead than the 2 s it reaches at one decision per 20 ms tick.

use std::{sync::Arc, time::Duration};

use anyhow::{bail, Context, Result};
use bot::{Client, ClientConfig};
use runtime::{
    driver::Gearbox,
    obs::{BeamHistory, ObsSpec, TrackProfile, ACTION_DIM, BEAMS, OBS_DIM_MAX},
    scr::{Init, ServerMessage, TICK_S},
    Action, Driver, DriverConfig, Sensors,
};
use sim::{session::SCR_FAN, Session, SessionConfig, Track};

/// An observation: the first `Rules::obs_spec.dim()` floats are its values.
pub type Obs = [f32; OBS_DIM_MAX];

/// What one step returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The next observation.
    pub obs: Obs,
    /// The reward of the step.
    pub reward: f32,
    /// The episode ended in a terminal state (no bootstrapping).
    pub terminated: bool,
    /// The episode was cut at the step limit (bootstrap from `obs`).
    pub truncated: bool,
    /// The raw sensors after the step.
    pub sensors: Sensors,
}

/// What the episode rules add to the design's reward and termination.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rules {
    /// Episodes are cut (truncated) after this many ticks.
    pub max_ticks: u32,
    /// Ticks one decision holds its action (1: decide every tick).
    pub action_repeat: u32,
    /// Subtracted from the reward of a terminal tick (in the reward's units,
    /// km/h; before `reward_scale`).
    pub crash_penalty: f32,
    /// A car slower than 5 km/h for this many consecutive ticks has stalled
    /// (terminal). 0: DDPG-Keras-Torcs's rule, slower than 5 km/h at any tick
    /// after the first 100, which ends every half-throttle standing start
    /// that a touch of brake slows (measured: accel 0.5 with brake 0.05
    /// reaches 4.8 km/h at tick 100).
    #[serde(default)]
    pub stall_ticks: u32,
    /// |trackPos| beyond which the car is off the track (terminal). 1: the
    /// design's, the car's centre on the track's edge. Less ends training
    /// episodes inside the edge, a margin between the noisy driving that
    /// trains and the noise-free driving that is judged at |trackPos| <= 1.
    #[serde(default = "track_edge")]
    pub edge: f32,
    /// Exploring starts (embedded simulator only): this fraction of the
    /// episodes starts at a random point of the track, at a random speed
    /// (see `start_speed`), instead of on the grid; the rest, and every
    /// evaluation, start on the grid. A policy that only ever starts on the
    /// grid meets a corner at speed only after it has learnt the corners
    /// before it.
    #[serde(default)]
    pub random_starts: f64,
    /// An exploring start's speed is drawn uniformly from this range, km/h
    /// (runs before it existed: [`START_SPEED_KMH`]).
    #[serde(default = "default_start_speed")]
    pub start_speed: [f64; 2],
    /// What a tick earns (before the crash penalty).
    #[serde(default)]
    pub reward: Reward,
    /// The gym_torcs reward's pull to the centre line, speed times
    /// |trackPos|, is weighted by this (1: the design's). Less lets a racing
    /// line use the track's width while the rest of the reward still pays
    /// for speed along the track and against sliding.
    #[serde(default = "design_centre_weight")]
    pub centre_weight: f32,
    /// When the runtime shifts down (runs before it existed: the current
    /// gear's rpm).
    #[serde(default)]
    pub gearbox: Gearbox,
    /// What the policy observes (runs before it existed: ObsSpec v1).
    #[serde(default, with = "obs_spec_version")]
    pub obs_spec: ObsSpec,
    /// A tick on which the car takes damage ends the episode as a crash
    /// (the crash penalty): a barrier touched, or its floor landing on the
    /// road, which the rule and TORCS count against a policy (runs before
    /// it existed: off).
    #[serde(default)]
    pub damage_ends: bool,
}

/// An [`ObsSpec`] in configs and checkpoints: its model-file version.
pub(crate) mod obs_spec_version {
    use runtime::obs::ObsSpec;
    use serde::{de::Error, Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(spec: &ObsSpec, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u16(spec.version())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<ObsSpec, D::Error> {
        let v = u16::deserialize(d)?;
        ObsSpec::from_version(v).ok_or_else(|| D::Error::custom(format!("unknown ObsSpec v{v}")))
    }
}

/// What a tick earns, in km/h (the units of `speedX`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
pub enum Reward {
    /// DDPG-Keras-Torcs's [`reward`]: speed along the track, less the
    /// sideways part and speed times |trackPos|, so it pays to stay on the
    /// centre line.
    #[default]
    GymTorcs,
    /// Progress: the distance raced along the centre line this tick, as a
    /// speed. Nothing pays for the centre, and the inside of a corner earns
    /// more per metre driven, so a racing line that uses the track's width
    /// and cuts the apexes is what pays most (the pace of TORCS's robots).
    Progress,
}

/// Exploring starts: speed drawn uniformly from this range by default, km/h.
pub const START_SPEED_KMH: [f64; 2] = [0.0, 200.0];

pub(crate) fn default_start_speed() -> [f64; 2] {
    START_SPEED_KMH
}

fn track_edge() -> f32 {
    1.0
}

pub(crate) fn design_centre_weight() -> f32 {
    1.0
}

impl Rules {
    /// The design's starting point (DDPG-Keras-Torcs): a decision every
    /// tick, no penalty.
    pub const DDPG_KERAS_TORCS: Rules =
        Rules {
            max_ticks: 4000,
            action_repeat: 1,
            crash_penalty: 0.0,
            stall_ticks: 0,
            edge: 1.0,
            random_starts: 0.0,
            start_speed: START_SPEED_KMH,
            reward: Reward::GymTorcs,
            centre_weight: 1.0,
            gearbox: Gearbox::CurrentGearRpm,
            obs_spec: ObsSpec::V1,
            damage_ends: false,
        };
}

/// An environment: the trainer sees only this.
pub trait Env {
    /// Starts an episode; returns its first observation.
    fn reset(&mut self, seed: u64) -> Result<Obs>;
    /// Applies steer, accel, brake for one 20 ms tick.
    fn step(&mut self, action: [f32; ACTION_DIM]) -> Result<Step>;
    /// Laps completed in this episode.
    fn laps(&self) -> u32;
    /// Ticks driven in this episode.
    fn ticks(&self) -> u32;
    /// The sensors behind the current observation.
    fn sensors(&self) -> Sensors;
    /// The exploring-start fraction of the episodes reset from now on
    /// ([`Rules::random_starts`], scheduled by the trainer). An SCR server
    /// always starts on the grid; its fraction is 0 and stays 0.
    fn set_random_starts(&mut self, fraction: f64);
    /// Which of the environment's tracks the current episode drives (their
    /// order as given; an SCR server has one).
    fn track_index(&self) -> usize {
        0
    }

    /// One decision: `action` held for up to `ticks` ticks (fewer when the
    /// episode ends), the rewards summed.
    fn step_for(&mut self, action: [f32; ACTION_DIM], ticks: u32) -> Result<Step> {
        let mut reward = 0.0;
        for k in 1..=ticks.max(1) {
            let step = self.step(action)?;
            reward += step.reward;
            if step.terminated || step.truncated || k >= ticks {
                return Ok(Step { reward, ..step });
            }
        }
        unreachable!("the loop returns on its last tick")
    }
}

/// The design's reward for one tick.
pub fn reward(s: &Sensors) -> f32 {
    centre_weighted_reward(s, 1.0)
}

/// The design's reward with its centre-line term, speed times |trackPos|,
/// weighted by `centre_weight` ([`Rules::centre_weight`]; 1 gives
/// [`reward`] exactly).
pub fn centre_weighted_reward(s: &Sensors, centre_weight: f32) -> f32 {
    let (cos, sin) = (s.angle.cos(), s.angle.sin());
    s.speed_x * cos - (s.speed_x * sin).abs() - s.speed_x * s.track_pos.abs() * centre_weight
}

/// Episode bookkeeping shared by both environments.
#[derive(Clone, Debug)]
struct Episode {
    ticks: u32,
    /// Consecutive ticks slower than 5 km/h.
    slow_ticks: u32,
    rules: Rules,
    laps: u32,
    last_lap_clock: f32,
    /// `distRaced` of the previous tick (the progress reward).
    last_dist_raced: f32,
    /// `damage` of the previous tick.
    last_damage: f32,
    /// The episode's rangefinder readings (ObsSpec v3's rates).
    beams: BeamHistory,
}

impl Episode {
    /// An episode that starts from the sensors `start`.
    fn new(rules: Rules, start: &Sensors) -> Episode {
        Episode {
            ticks: 0,
            slow_ticks: 0,
            rules,
            laps: 0,
            last_lap_clock: 0.0,
            last_dist_raced: start.dist_raced,
            last_damage: start.damage,
            beams: BeamHistory::default(),
        }
    }

    /// This tick's observation of `s` under the rules' spec, reading
    /// `curvature` ahead and the rangefinders' history (each only for a
    /// spec that reads it: v1's ticks skip both). Called once per tick,
    /// as the bot's driver does, so v3's rates span the same time in
    /// training and racing.
    fn observe(&mut self, s: &Sensors, curvature: &[f32]) -> Obs {
        let spec = self.rules.obs_spec;
        let track = if spec.needs_track() { TrackProfile::new(curvature) } else { None };
        let beam_rates = if spec.reads_beam_rates() { self.beams.next_rates(&s.track) } else { [0.0; BEAMS] };
        spec.encode(s, track.as_ref(), &beam_rates)
    }

    /// Judges the sensors after a step and builds its [`Step`], observing
    /// the track's `curvature`.
    fn step(&mut self, s: Sensors, curvature: &[f32]) -> Step {
        let (terminated, truncated) = self.judge(&s);
        let penalty = if terminated { self.rules.crash_penalty } else { 0.0 };
        let earned = match self.rules.reward {
            Reward::GymTorcs => centre_weighted_reward(&s, self.rules.centre_weight),
            Reward::Progress => (s.dist_raced - self.last_dist_raced) / TICK_S * 3.6,
        };
        self.last_dist_raced = s.dist_raced;
        Step { obs: self.observe(&s, curvature), reward: earned - penalty, terminated, truncated, sensors: s }
    }

    /// Counts the tick; returns (terminated, truncated).
    fn judge(&mut self, s: &Sensors) -> (bool, bool) {
        self.ticks += 1;
        if s.cur_lap_time < self.last_lap_clock - 1.0 {
            self.laps += 1;
        }
        self.last_lap_clock = s.cur_lap_time;
        self.slow_ticks = if s.speed_x < 5.0 { self.slow_ticks + 1 } else { 0 };
        let stalled = match self.rules.stall_ticks {
            0 => self.ticks > 100 && s.speed_x < 5.0,
            n => self.slow_ticks >= n,
        };
        let damaged = self.rules.damage_ends && s.damage > self.last_damage;
        self.last_damage = s.damage;
        let terminated = s.track_pos.abs() > self.rules.edge || s.angle.cos() < 0.0 || stalled || damaged;
        (terminated, !terminated && self.ticks >= self.rules.max_ticks)
    }
}

/// The embedded simulator, in process, on one track or several (a
/// generalist trains on a set of tracks; each episode drives one of them,
/// drawn from its seed).
pub struct SimEnv {
    /// One session per track; `session` is the current episode's.
    sessions: Vec<Session>,
    /// Each session's track curvature (ObsSpec v2).
    profiles: Vec<Vec<f32>>,
    session: usize,
    driver: Driver<'static>,
    sensors: Sensors,
    episode: Episode,
}

impl SimEnv {
    /// An environment on a track with these episode rules.
    pub fn new(track: Arc<Track>, rules: Rules) -> SimEnv {
        SimEnv::on_tracks(vec![track], rules)
    }

    /// An environment whose episodes each drive one of `tracks` (at least
    /// one), chosen uniformly by the episode's seed.
    pub fn on_tracks(tracks: Vec<Arc<Track>>, rules: Rules) -> SimEnv {
        assert!(!tracks.is_empty(), "SimEnv needs a track");
        SimEnv {
            profiles: tracks.iter().map(|t| t.curvature_profile()).collect(),
            sessions: tracks.into_iter().map(|t| Session::new(SessionConfig::new(t))).collect(),
            session: 0,
            driver: driver(rules.gearbox),
            sensors: Sensors::IDLE,
            episode: Episode::new(rules, &Sensors::IDLE),
        }
    }

    /// The track of the current episode.
    pub fn track(&self) -> &Track {
        self.sessions[self.session].track()
    }
}

/// The runtime's driver for the policy's pedals: gear, clutch and focus as
/// the bot will drive them.
fn driver(gearbox: Gearbox) -> Driver<'static> {
    Driver::new(None, DriverConfig { angles: SCR_FAN, gearbox, ..DriverConfig::default() })
}

impl Env for SimEnv {
    fn reset(&mut self, seed: u64) -> Result<Obs> {
        // The start follows from the episode's seed alone, so a resumed run
        // starts its episode where the interrupted one did.
        // The track from a generator of its own, so that one track's starts
        // are the draws they always were.
        if self.sessions.len() > 1 {
            let pick = sim::rng::Rng::new(seed ^ 0x7EAC_5E7D_0000_0002).next_f64() * self.sessions.len() as f64;
            self.session = (pick as usize).min(self.sessions.len() - 1);
        }
        let session = &mut self.sessions[self.session];
        let mut draw = sim::rng::Rng::new(seed ^ 0x57A2_75EE_D000_0001);
        let mut s = if draw.next_f64() < self.episode.rules.random_starts {
            let track = session.track();
            let dist = draw.next_f64() * track.length;
            let half_width = track.segments[track.segment_at(dist)].width / 2.0;
            // Within the middle half of the track, heading along it.
            let to_middle = (2.0 * draw.next_f64() - 1.0) * half_width / 2.0;
            // In m/s as low + draw * span: with the default range, the very
            // speeds (to the bit) that runs before the range existed drew.
            let [low, high] = self.episode.rules.start_speed;
            session.reset_rolling(seed, dist, to_middle, low / 3.6 + draw.next_f64() * ((high - low) / 3.6))
        } else {
            session.reset(seed)
        };
        self.driver.reset();
        // Wait out the prestart on the brakes: nothing to learn there.
        while s.cur_lap_time < 0.0 {
            let a = self.driver.complete(&s, [0.0, 0.0, 1.0]);
            s = session.step(&a);
        }
        self.sensors = s;
        self.episode = Episode::new(self.episode.rules, &s);
        Ok(self.episode.observe(&s, &self.profiles[self.session]))
    }

    fn step(&mut self, action: [f32; ACTION_DIM]) -> Result<Step> {
        let a = self.driver.complete(&self.sensors, action);
        self.sensors = self.sessions[self.session].step(&a);
        Ok(self.episode.step(self.sensors, &self.profiles[self.session]))
    }

    fn laps(&self) -> u32 {
        self.episode.laps
    }

    fn ticks(&self) -> u32 {
        self.episode.ticks
    }

    fn sensors(&self) -> Sensors {
        self.sensors
    }

    fn set_random_starts(&mut self, fraction: f64) {
        self.episode.rules.random_starts = fraction;
    }

    fn track_index(&self) -> usize {
        self.session
    }
}

/// Any SCR server over UDP (TORCS's SCR robot or `sim serve`), through the
/// bot's client (it drains stale datagrams, so slow updates never leave the
/// trainer answering old ticks). Episodes restart the race with `(meta 1)`.
pub struct ScrEnv {
    client: Client,
    /// The server's track's curvature (ObsSpec v2; empty: none given).
    profile: Vec<f32>,
    driver: Driver<'static>,
    sensors: Sensors,
    episode: Episode,
    identified: bool,
}

impl ScrEnv {
    /// Opens a socket to `host:port` (nothing is sent until `reset`);
    /// `track` is the server's, for an observation that reads the road
    /// ahead.
    pub fn connect(server: &str, track: Option<&Track>, rules: Rules) -> Result<ScrEnv> {
        if rules.random_starts > 0.0 {
            bail!("random starts need the embedded simulator (--env sim): an SCR server always starts on the grid");
        }
        if rules.obs_spec.needs_track() && track.is_none() {
            bail!("ObsSpec v{} reads the track's curvature: name the server's track with --track", rules.obs_spec.version());
        }
        let addr = std::net::ToSocketAddrs::to_socket_addrs(server)
            .with_context(|| format!("cannot resolve SCR server `{server}`"))?
            .next()
            .with_context(|| format!("`{server}` resolves to no address"))?;
        let config = ClientConfig {
            server: addr,
            init: Init::scr(SCR_FAN),
            max_ticks: None,
            budget_us: u64::MAX,
            strict: false,
            connect_timeout: Some(Duration::from_secs(30)),
            idle_timeout: Duration::from_secs(30),
        };
        Ok(ScrEnv {
            client: Client::connect(config)?,
            profile: track.map(Track::curvature_profile).unwrap_or_default(),
            driver: driver(rules.gearbox),
            sensors: Sensors::IDLE,
            episode: Episode::new(rules, &Sensors::IDLE),
            identified: false,
        })
    }

    /// The newest server message.
    fn receive(&mut self) -> Result<ServerMessage> {
        self.client.receive_newest()?;
        Ok(ServerMessage::parse(self.client.newest()).unwrap_or(ServerMessage::Identified))
    }

    fn next_sensors(&mut self) -> Result<Sensors> {
        loop {
            match self.receive()? {
                ServerMessage::Sensors(s) => return Ok(s),
                ServerMessage::Restart => self.client.identify()?,
                ServerMessage::Shutdown => bail!("the SCR server ended the race (***shutdown***)"),
                ServerMessage::Identified => {}
            }
        }
    }
}

impl Env for ScrEnv {
    fn reset(&mut self, _seed: u64) -> Result<Obs> {
        if self.identified {
            // Ask for a restart; the server answers ***restart*** and waits
            // for a new init.
            let restart = Action { meta: 1, ..Action::default() };
            self.client.send_action(&restart)?;
            loop {
                match self.receive()? {
                    ServerMessage::Restart => break,
                    ServerMessage::Shutdown => bail!("the SCR server ended the race (***shutdown***)"),
                    _ => self.client.send_action(&restart)?,
                }
            }
        }
        self.client.identify()?;
        self.identified = true;
        self.driver.reset();
        let mut s = self.next_sensors()?;
        while s.cur_lap_time < 0.0 {
            let a = self.driver.complete(&s, [0.0, 0.0, 1.0]);
            self.client.send_action(&a)?;
            s = self.next_sensors()?;
        }
        self.sensors = s;
        self.episode = Episode::new(self.episode.rules, &s);
        Ok(self.episode.observe(&s, &self.profile))
    }

    fn step(&mut self, action: [f32; ACTION_DIM]) -> Result<Step> {
        let a = self.driver.complete(&self.sensors, action);
        self.client.send_action(&a)?;
        self.sensors = self.next_sensors()?;
        Ok(self.episode.step(self.sensors, &self.profile))
    }

    fn laps(&self) -> u32 {
        self.episode.laps
    }

    fn ticks(&self) -> u32 {
        self.episode.ticks
    }

    fn sensors(&self) -> Sensors {
        self.sensors
    }

    fn set_random_starts(&mut self, fraction: f64) {
        // `connect` refused a positive fraction, and the schedule only scales it.
        debug_assert_eq!(fraction, 0.0, "an SCR server always starts on the grid");
    }
}

/// Parses `--env`: `sim` (default) or `scr:HOST:PORT`.
pub fn open(spec: &str, tracks: Vec<Arc<Track>>, rules: Rules) -> Result<Box<dyn Env>> {
    if let Some(addr) = spec.strip_prefix("scr:") {
        return Ok(Box::new(ScrEnv::connect(addr, tracks.first().map(|t| &**t), rules)?));
    }
    if spec != "sim" {
        bail!("unknown --env `{spec}`: use `sim` or `scr:HOST:PORT`");
    }
    if tracks.is_empty() {
        bail!("the simulator needs a track");
    }
    Ok(Box::new(SimEnv::on_tracks(tracks, rules)))
}
