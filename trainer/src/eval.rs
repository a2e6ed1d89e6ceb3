//! Driving an exported model with the runtime, the same code as the bot
//! (`runtime::Driver`), in the simulator.

use std::sync::Arc;

use anyhow::{Context, Result};
use export::Refinement;
use runtime::{
    obs::{TrackProfile, ACTION_DIM},
    Action, Driver, DriverConfig, Model, Sensors,
};
use sim::{
    session::{drive_alone, SCR_FAN},
    SessionConfig, Track,
};

/// One track's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EvalResult {
    /// Track name.
    pub track: String,
    /// Laps completed.
    pub laps: u32,
    /// Lap times, s.
    pub lap_times: Vec<f64>,
    /// Fastest lap.
    pub best_lap: Option<f64>,
    /// Damage at the end.
    pub damage: f64,
    /// Ticks with |trackPos| > 1.
    pub off_track_ticks: u64,
    /// Largest |trackPos|.
    pub max_abs_track_pos: f64,
    /// Distance raced (m) when the car first left the track, if it did:
    /// where a policy fails.
    pub first_off_m: Option<f64>,
    /// Ticks driven.
    pub ticks: u64,
}

/// Drives `laps` laps (or until `max_ticks`) of `track` with the model, a
/// decision every tick as the bot drives (its brake floor too); `refine`
/// overrides the file's refinement steps K.
pub fn evaluate(model_bytes: &[u8], track: &str, laps: u32, max_ticks: u64, refine: Option<u32>) -> Result<EvalResult> {
    evaluate_held(model_bytes, track, laps, max_ticks, refine, 1, DriverConfig::default().brake_floor)
}

/// [`evaluate`] with each decision's steer and pedals held for
/// `decision_ticks` ticks (gear and clutch still every tick), as the trainer
/// drives with `--action-repeat`: what the training episodes' returns
/// measure, where the bot's per-tick decisions may drive better; a policy's
/// brake under `brake_floor` counts as none ([`DriverConfig::brake_floor`]).
pub fn evaluate_held(
    model_bytes: &[u8],
    track: &str,
    laps: u32,
    max_ticks: u64,
    refine: Option<u32>,
    decision_ticks: u32,
    brake_floor: f32,
) -> Result<EvalResult> {
    let t = Arc::new(Track::load(track).with_context(|| format!("cannot load track `{track}`"))?);
    let mut weights = vec![0.0; export::weights_needed(model_bytes)?];
    let mut model = Model::load(model_bytes, &mut weights).map_err(|e| anyhow::anyhow!("{e}"))?;
    if let Some(k) = refine {
        let r = model.refinement();
        model = model.with_refinement(Refinement { steps: k, alpha: r.alpha });
    }
    let curvature = t.curvature_profile();
    let profile = TrackProfile::new(&curvature).with_context(|| format!("`{track}` has no curvature profile"))?;
    let mut driver = Driver::new(Some(model), DriverConfig { angles: SCR_FAN, brake_floor, ..DriverConfig::default() }).with_track(profile);
    let mut held = Held::new(decision_ticks);
    let mut first_off_m = None;
    let d = drive_alone(
        SessionConfig::new(t),
        laps,
        max_ticks,
        |s| held.action(&mut driver, s),
        |s| {
            if s.track_pos.abs() > 1.0 {
                first_off_m = first_off_m.or(Some(s.dist_raced as f64));
            }
        },
    );
    Ok(EvalResult {
        track: track.into(),
        laps: d.result.laps,
        lap_times: d.result.lap_times,
        best_lap: d.result.best_lap,
        damage: d.result.damage,
        off_track_ticks: d.off_ticks,
        max_abs_track_pos: d.max_abs_track_pos as f64,
        first_off_m,
        ticks: d.ticks,
    })
}

/// A driver's decisions (steer and pedals) held for a number of ticks, gear
/// and clutch still chosen every tick: how the trainer's environments apply
/// one action for `--action-repeat` ticks.
struct Held {
    every: u64,
    tick: u64,
    pedals: [f32; ACTION_DIM],
}

impl Held {
    fn new(decision_ticks: u32) -> Held {
        Held { every: decision_ticks.max(1) as u64, tick: 0, pedals: [0.0; ACTION_DIM] }
    }

    fn action(&mut self, driver: &mut Driver, s: &Sensors) -> Action {
        let decides = self.tick % self.every == 0;
        self.tick += 1;
        if decides {
            let a = driver.tick(s);
            self.pedals = [a.steer, a.accel, a.brake];
            a
        } else {
            driver.hold(s, self.pedals)
        }
    }
}

/// What [`training_episodes`] measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EpisodesReport {
    /// Exploration epsilon the episodes drove with.
    pub epsilon: f64,
    /// Ticks each decision held its action.
    pub decision_ticks: u32,
    /// Each episode's return, in the run's reward units.
    pub returns: Vec<f64>,
    /// Distance raced (m) where each episode that ended in a terminal state
    /// (off the track, backwards, stalled) ended; truncated ones are not here.
    pub ended_at_m: Vec<f64>,
}

impl EpisodesReport {
    /// Mean return over the episodes.
    pub fn mean_return(&self) -> f64 {
        self.returns.iter().sum::<f64>() / self.returns.len().max(1) as f64
    }
}

/// The training episodes a run's final policy would drive now: its
/// `policy.model` acting as the trainer's actor does (no refinement), with
/// the run's episode rules and exploration noise at a fixed `epsilon`, every
/// episode from the grid (what the stability bar's last training episodes
/// and every evaluation start from). `decision_ticks` overrides the run's
/// --action-repeat. Separates what the noise costs from what the decision
/// period costs, both of which the runtime's noise-free, every-tick
/// evaluation leaves out.
pub fn training_episodes(run: &std::path::Path, epsilon: f64, episodes: u64, decision_ticks: Option<u32>) -> Result<EpisodesReport> {
    use crate::{noise::{BrakePulse, Noise}, train::TrainConfig};
    let config = crate::train::read_run_config(run)?;
    anyhow::ensure!(config.env == "sim", "{} trained on {}; episodes drive the embedded simulator only", run.display(), config.env);
    let model_path = run.join("policy.model");
    let bytes = std::fs::read(&model_path).with_context(|| format!("cannot read {}", model_path.display()))?;
    let mut weights = vec![0.0; export::weights_needed(&bytes)?];
    let model = Model::load(&bytes, &mut weights).map_err(|e| anyhow::anyhow!("{}: {e}", model_path.display()))?;
    anyhow::ensure!(model.obs_spec() == config.obs_spec, "{} does not hold the run's ObsSpec", model_path.display());
    let config = TrainConfig {
        random_starts: 0.0,
        action_repeat: decision_ticks.unwrap_or(config.action_repeat).max(1),
        ..config
    };
    let mut env = crate::train::make_env(&config)?;
    let noise = Noise { start: epsilon, decay: 0.0, floor: 0.0, ..config.noise };
    let mut rng = sim::rng::Rng::new(config.seed ^ 0xE1A5);
    let mut scratch = runtime::policy::Scratch::default();
    let mut report = EpisodesReport { epsilon, decision_ticks: config.action_repeat, returns: Vec::new(), ended_at_m: Vec::new() };
    for episode in 0..episodes {
        let mut obs = env.reset(config.seed.wrapping_add(1_000_000 + episode))?;
        let (mut pulse, mut ret) = (BrakePulse::default(), 0.0);
        loop {
            let a = noise.apply(model.policy_action(&obs[..model.obs_spec().dim()], &mut scratch), 0, &mut rng, &mut pulse);
            let step = env.step_for(a, config.action_repeat)?;
            ret += step.reward as f64;
            obs = step.obs;
            if step.terminated {
                report.ended_at_m.push(step.sensors.dist_raced as f64);
            }
            if step.terminated || step.truncated {
                break;
            }
        }
        report.returns.push(ret);
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use sim::Session;

    use super::*;

    /// A session on opgd-oval and the built-in controller.
    fn oval() -> (Session, Driver<'static>) {
        let track = Arc::new(Track::load("opgd-oval").unwrap());
        (Session::new(SessionConfig::new(track)), Driver::new(None, DriverConfig { angles: SCR_FAN, ..DriverConfig::default() }))
    }

    /// The built-in controller through `Held` on opgd-oval: the actions sent
    /// and whether steer and pedals changed from the tick before.
    fn drive(decision_ticks: u32) -> Vec<(Action, bool)> {
        let (mut session, mut driver) = oval();
        let mut held = Held::new(decision_ticks);
        let mut s = session.reset(0);
        let mut last: Option<Action> = None;
        (0..600)
            .map(|_| {
                let a = held.action(&mut driver, &s);
                s = session.step(&a);
                let changed = last.is_some_and(|l| (l.steer, l.accel, l.brake) != (a.steer, a.accel, a.brake));
                last = Some(a);
                (a, changed)
            })
            .collect()
    }

    #[test]
    fn held_decisions_change_steer_and_pedals_only_every_n_ticks() {
        let held = drive(4);
        let changes: Vec<usize> = held.iter().enumerate().filter(|(_, (_, c))| *c).map(|(t, _)| t).collect();
        assert!(changes.len() > 20, "the controller steers: {changes:?}");
        assert!(changes.iter().all(|t| t % 4 == 0), "{changes:?}");
        // The gear is the driver's, every tick: it shifts between decisions too.
        let gears: Vec<usize> = held.windows(2).enumerate().filter(|(_, w)| w[0].0.gear != w[1].0.gear).map(|(t, _)| t + 1).collect();
        assert!(gears.iter().any(|t| t % 4 != 0), "shifts at {gears:?}");
        // One tick: every action is the driver's own.
        let every = drive(1);
        let (mut session, mut driver) = oval();
        let mut s = session.reset(0);
        for (a, _) in every {
            let own = driver.tick(&s);
            assert_eq!(a, own);
            s = session.step(&own);
        }
    }
}
