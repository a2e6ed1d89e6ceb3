//! The training loop, shared by every algorithm: act with exploration noise,
//! store the transition, update on a minibatch, log each episode to
//! `metrics.csv`, checkpoint atomically, export the model file at the end.
//!
//! Resuming is exact on the simulator: a checkpoint holds every network,
//! optimizer moment, the replay buffer and the generator's state, plus the
//! current episode's seed and actions; resuming resets that episode and
//! replays its actions (the simulator is deterministic), so the run goes on
//! bit for bit as if it had never stopped.

use std::{
    fs,
    io::Write,
    path::{Path, PathBuf},
    sync::Arc,
    time::Instant,
};

use anyhow::{bail, Context, Result};
use export::{Header, ModelFile, Provenance, Refinement};
use runtime::obs::{ObsSpec, ACTION_DIM};
use serde::{Deserialize, Serialize};
use sim::{
    planner::{Plan, PlannerConfig},
    rng::Rng,
    Track,
};
use tch::{Device, Kind, Tensor};

use crate::{
    agent::{Agent, AgentConfig, Losses},
    average::PolicyAverage,
    nets::Mlp,
    ddpg::Ddpg,
    env::{self, Env},
    noise::{BrakePulse, Noise},
    opgd::Opgd,
    metrics::Episode,
    progress::Reporter,
    tensorboard::Events,
    replay::Replay,
    td3::Td3,
};

/// The columns of `metrics.csv`, one row per episode (stable names: runs
/// compare across algorithms and versions).
///
/// `ticks` counts 20 ms environment ticks (a step is one decision, which
/// holds its action for `action_repeat` ticks); `q_estimate` and `mc_return`
/// are the critic's mean Q(s, a) over the episode's first half and the
/// discounted return actually obtained from the same decisions.
pub const METRICS_HEADER: &str = "step,episode,return,critic_loss,actor_loss,orth_residual,grad_loss,length,distance,laps,lap_time,ticks,wall_s,q_estimate,mc_return,grad_rel_error";

/// Which algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum Algo {
    /// Orthogonal Policy Gradient Descent.
    Opgd,
    /// DDPG (the paper's baseline).
    Ddpg,
    /// TD3.
    Td3,
}

/// A training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Algorithm.
    pub algo: Algo,
    /// Track name or path (the simulator's).
    pub track: String,
    /// `sim` or `scr:HOST:PORT`.
    pub env: String,
    /// Environment steps.
    pub steps: u64,
    /// Seed of everything.
    pub seed: u64,
    /// Episode tick limit (truncation).
    pub max_episode_ticks: u32,
    /// Ticks each decision holds its action (1 = decide every 20 ms tick).
    /// A step of the run (`steps`, `learning_starts`, the noise schedule)
    /// is one decision.
    #[serde(default = "one")]
    pub action_repeat: u32,
    /// Reward of a terminal tick lowered by this (km/h units, as the reward).
    #[serde(default)]
    pub crash_penalty: f32,
    /// Consecutive ticks under 5 km/h that end an episode (0: any tick
    /// after the first 100, DDPG-Keras-Torcs).
    #[serde(default)]
    pub stall_ticks: u32,
    /// |trackPos| at which a training episode ends off the track (1: the
    /// track's edge; `env::Rules::edge`).
    #[serde(default = "full_width")]
    pub edge: f32,
    /// The actor's learning rate falls linearly from `agent.lr_actor` at
    /// `learning_starts` to this fraction of it at the last step (1:
    /// constant), so the run's final policy is a settled one rather than
    /// wherever the last few thousand updates left it.
    #[serde(default = "constant")]
    pub actor_lr_end: f64,
    /// Steps before updates start (the buffer fills first).
    pub learning_starts: u64,
    /// Checkpoint every this many steps.
    pub checkpoint_every: u64,
    /// Agent hyperparameters.
    pub agent: AgentConfig,
    /// Exploration noise.
    pub noise: Noise,
    /// f^grad to start from (OPGD).
    pub grad_net: Option<PathBuf>,
    /// Warm start: drive this many steps with the runtime's built-in
    /// controller first, fill the replay buffer with them and fit the actor
    /// to its actions (behaviour cloning); 0 = learn from scratch.
    #[serde(default)]
    pub imitation_steps: u64,
    /// Distillation: the warm start's teachers are these specialists, one
    /// per training track, in place of the built-in controller: a model
    /// file (`DIR/TRACK.model`), or a planner's settings (`DIR/TRACK.plan`,
    /// JSON of `sim::planner::PlannerConfig`: a driver that knows the
    /// track); each labels the states of its own track.
    #[serde(default)]
    pub teachers: Option<PathBuf>,
    /// Rounds of the warm start: the first drives the teacher, each later
    /// one drives the fitted actor for `imitation_steps` more steps, the
    /// teacher labelling the states it reaches (DAgger, Ross et al. 2011:
    /// a clone meets its own mistakes, which its teacher's driving never
    /// shows it), and refits on everything gathered.
    #[serde(default = "one")]
    pub imitation_rounds: u32,
    /// Each refit's learning rate falls from 1e-3 to 1e-5 along a cosine
    /// instead of staying at 1e-3: the last batches settle on the data
    /// instead of jittering about it.
    #[serde(default)]
    pub imitation_anneal: bool,
    /// Each state the warm start gathers is also kept mirrored, left and
    /// right exchanged, with its label mirrored (`ObsSpec::mirror`): the
    /// student learns each training track and its mirror image.
    #[serde(default)]
    pub imitation_mirror: bool,
    /// Passes of each refit over everything gathered (20 before the
    /// option; a refit is at least 200 batches).
    #[serde(default = "twenty")]
    pub imitation_passes: u32,
    /// Evaluate the policy (with the runtime, `eval_laps` laps of every
    /// training track) every this many steps and keep the best as
    /// `best.model`; 0 = never.
    #[serde(default)]
    pub eval_every: u64,
    /// Laps of each evaluation, on every track (2: the flying lap and the
    /// one before it; 3 sees what a policy does once its tyres and line
    /// have drifted, where the fast ones leave the track).
    #[serde(default = "two")]
    pub eval_laps: u32,
    /// Also keep every clean evaluation's model as `snapshots/STEP.model`,
    /// to choose among them by racing them elsewhere (real TORCS:
    /// `scripts/race_table.py --models-from OUT/snapshots`).
    #[serde(default)]
    pub snapshots: bool,
    /// The exported policy is a running average of the actor's weights at
    /// this rate per update (`average::PolicyAverage`); 0: the actor itself.
    #[serde(default)]
    pub policy_average: f64,
    /// Fraction of the training episodes with an exploring start
    /// (`env::Rules::random_starts`).
    #[serde(default)]
    pub random_starts: f64,
    /// The exploring-start fraction falls linearly from `random_starts` at
    /// step 0 to this fraction of it at the last step (1: constant), so the
    /// end of a run practises the grid start that every evaluation drives.
    #[serde(default = "constant")]
    pub random_starts_end: f64,
    /// The speeds of the exploring starts, km/h (`env::Rules::start_speed`).
    #[serde(default = "env::default_start_speed")]
    pub start_speed: [f64; 2],
    /// OPGD: action refinement steps K through f_grad that the exported
    /// model file asks the runtime for (the paper's Figure 3; evaluations
    /// during training drive with it too). Ignored without f_grad.
    #[serde(default)]
    pub refine_steps: u32,
    /// What a tick earns (`env::Reward`; runs before it existed used the
    /// gym_torcs reward).
    #[serde(default)]
    pub reward: env::Reward,
    /// The gym_torcs reward's centre-line term weighted by this
    /// (`env::Rules::centre_weight`; 1: the design's).
    #[serde(default = "env::design_centre_weight")]
    pub centre_weight: f32,
    /// When the runtime shifts down, in training and in the model file
    /// (runs before it existed: the current gear's rpm).
    #[serde(default)]
    pub gearbox: export::Gearbox,
    /// What the policy observes, in training and in the model file (runs
    /// before it existed: ObsSpec v1).
    #[serde(default, with = "env::obs_spec_version")]
    pub obs_spec: ObsSpec,
    /// The critic (and OPGD's f^grad) also read the road's curvature ahead,
    /// ObsSpec v2's extra inputs, while the policy and the model file keep
    /// `obs_spec` (an asymmetric actor-critic: what the critic knows only
    /// shapes the policy's training; runs before it existed: off).
    #[serde(default)]
    pub critic_sees_road: bool,
    /// Damage ends a training episode as a crash (`env::Rules::damage_ends`;
    /// runs before it existed: off).
    #[serde(default)]
    pub damage_ends: bool,
    /// The command line that started the run (the model file's
    /// provenance; empty when a program built the config).
    #[serde(default)]
    pub command: String,
}

fn one() -> u32 {
    1
}

fn twenty() -> u32 {
    20
}

fn two() -> u32 {
    2
}

fn full_width() -> f32 {
    1.0
}

fn constant() -> f64 {
    1.0
}

impl TrainConfig {
    /// The environment's episode rules.
    pub fn rules(&self) -> env::Rules {
        env::Rules {
            max_ticks: self.max_episode_ticks,
            action_repeat: self.action_repeat.max(1),
            crash_penalty: self.crash_penalty,
            stall_ticks: self.stall_ticks,
            edge: self.edge,
            random_starts: self.random_starts,
            start_speed: self.start_speed,
            reward: self.reward,
            centre_weight: self.centre_weight,
            gearbox: self.gearbox,
            obs_spec: self.env_obs_spec(),
            damage_ends: self.damage_ends,
        }
    }

    /// What the environment encodes: the critic's view, whose first
    /// `obs_spec.dim()` floats are the policy's (v2 extends v1; `train`
    /// refuses the critic's road with another policy spec).
    pub fn env_obs_spec(&self) -> ObsSpec {
        if self.critic_sees_road {
            ObsSpec::V2
        } else {
            self.obs_spec
        }
    }

    /// The tracks trained on: `track` is one name, or several separated by
    /// commas (a generalist).
    pub fn tracks(&self) -> Vec<&str> {
        self.track.split(',').map(str::trim).filter(|t| !t.is_empty()).collect()
    }

    /// The exploring-start fraction of an episode that begins at `step`
    /// (see `random_starts_end`).
    pub fn random_starts_at(&self, step: u64) -> f64 {
        self.random_starts * linear_fall(step, 0, self.steps, self.random_starts_end)
    }

    /// The actor's learning rate at `step` (see `actor_lr_end`).
    pub fn actor_lr(&self, step: u64) -> f64 {
        self.agent.lr_actor * linear_fall(step, self.learning_starts, self.steps, self.actor_lr_end)
    }
}

/// A schedule's factor at `step`: 1 until `from`, falling linearly to `end`
/// at `to`, and `end` after it.
fn linear_fall(step: u64, from: u64, to: u64, end: f64) -> f64 {
    let span = to.saturating_sub(from).max(1) as f64;
    let done = (step.saturating_sub(from) as f64 / span).min(1.0);
    1.0 - done * (1.0 - end)
}

/// What a run ends with.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainOutcome {
    /// Episodes finished.
    pub episodes: u64,
    /// The exported model file.
    pub model: PathBuf,
    /// Wall time, s.
    pub wall_s: f64,
    /// Mean return of the last 10 episodes.
    pub final_return: f64,
}

/// Scalar state of a run, stored in checkpoints next to the tensors.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Progress {
    step: u64,
    episode: u64,
    episode_seed: u64,
    episode_actions: Vec<[f32; ACTION_DIM]>,
    episode_return: f64,
    episode_losses: [f64; 4],
    /// The sum of the episode's updates' f^grad relative errors (OPGD).
    #[serde(default)]
    episode_grad_rel_error: f64,
    episode_updates: u64,
    rng: u64,
    metrics_rows: u64,
    wall_s: f64,
    recent_returns: Vec<f64>,
    imitated: bool,
    best_score: Option<f64>,
    /// Environment ticks of the finished episodes.
    #[serde(default)]
    ticks: u64,
    /// Every evaluation so far (written out as `evals.csv`).
    #[serde(default)]
    evals: Vec<EvalRow>,
    /// The exploration's brake pulse in progress.
    #[serde(default)]
    brake_pulse: BrakePulse,
}

/// One evaluation of the policy during training: `eval_laps` laps driven by the
/// runtime, no noise.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// Steps (decisions) of training so far.
    pub step: u64,
    /// Environment ticks of training so far.
    pub ticks: u64,
    /// Laps completed.
    pub laps: u32,
    /// Never off the track (|trackPos| <= 1 on every tick).
    pub clean: bool,
    /// The second (flying) lap, s.
    pub flying_lap: Option<f64>,
    /// Largest |trackPos|.
    pub max_abs_track_pos: f64,
    /// Distance raced (m) where the car first left the track.
    #[serde(default)]
    pub first_off_m: Option<f64>,
    /// When the policy is an average: the same drive by the actor itself
    /// (clean, flying lap), to show what the averaging changed.
    #[serde(default)]
    pub actor: Option<(bool, Option<f64>)>,
}

/// The columns of `evals.csv` (`actor_*` empty unless the policy is an
/// average of the actor; `off_at_m` empty for a clean drive).
pub const EVALS_HEADER: &str = "step,ticks,laps,clean,flying_lap,max_abs_track_pos,actor_clean,actor_flying_lap,off_at_m";

/// Reads a run's `evals.csv` (empty when the run made no evaluation).
pub fn read_evals(run: &Path) -> Result<Vec<EvalRow>> {
    let path = run.join("evals.csv");
    let Ok(text) = fs::read_to_string(&path) else { return Ok(Vec::new()) };
    text.lines()
        .skip(1)
        .enumerate()
        .map(|(n, line)| {
            let f: Vec<&str> = line.split(',').collect();
            let bad = || format!("{} line {}: {line:?}", path.display(), n + 2);
            // Runs from before the actor columns have 6 fields, before off_at_m 8.
            anyhow::ensure!(matches!(f.len(), 6 | 8 | 9), "{}: 9 fields expected", bad());
            let lap = |s: &str| if s.is_empty() { Ok(None) } else { s.parse().map(Some).with_context(bad) };
            let actor = match f.get(6) {
                Some(c) if !c.is_empty() => Some((*c == "1", lap(f[7])?)),
                _ => None,
            };
            Ok(EvalRow {
                step: f[0].parse().with_context(bad)?,
                ticks: f[1].parse().with_context(bad)?,
                laps: f[2].parse().with_context(bad)?,
                clean: f[3] == "1",
                flying_lap: lap(f[4])?,
                max_abs_track_pos: f[5].parse().with_context(bad)?,
                first_off_m: f.get(8).map_or(Ok(None), |m| lap(m))?,
                actor,
            })
        })
        .collect()
}

/// Builds the agent a config asks for.
pub fn make_agent(config: &TrainConfig, device: Device) -> Result<Box<dyn Agent>> {
    let agent = crate::agent::AgentConfig {
        obs_dim: config.obs_spec.dim(),
        critic_obs_dim: config.env_obs_spec().dim(),
        ..config.agent.clone()
    };
    Ok(match config.algo {
        Algo::Opgd => {
            let mut a = Opgd::new(agent, device);
            if let Some(path) = &config.grad_net {
                let bytes = fs::read(path).with_context(|| format!("cannot read --grad-net {}", path.display()))?;
                let mut buf = vec![0.0; export::weights_needed(&bytes).with_context(|| format!("bad model file {}", path.display()))?];
                let m = export::load(&bytes, &mut buf)?;
                let net = m.network(export::Role::Grad).with_context(|| format!("{} has no `grad` network", path.display()))?;
                a.grad_mut().load_export(net, &buf).context("--grad-net does not fit this f_grad")?;
            }
            Box::new(a)
        }
        Algo::Ddpg => Box::new(Ddpg::new(agent, device)),
        Algo::Td3 => Box::new(Td3::new(agent, device)),
    })
}

/// Opens the environment of a config.
pub fn make_env(config: &TrainConfig) -> Result<Box<dyn Env>> {
    env::open(&config.env, load_tracks(config)?, config.rules())
}

/// The embedded simulator's training tracks (none for an SCR server).
fn load_tracks(config: &TrainConfig) -> Result<Vec<Arc<Track>>> {
    if config.env != "sim" {
        return Ok(Vec::new());
    }
    config.tracks().iter().map(|t| Track::load(t).map(Arc::new).with_context(|| format!("cannot load track `{t}`"))).collect()
}

/// The model file of an agent, with `policy` (the actor or its average) as
/// its policy network.
pub fn model_file(agent: &dyn Agent, policy: &Mlp, config: &TrainConfig, steps: u64, git: &str) -> Result<Vec<u8>> {
    let header = Header {
        obs_spec_version: config.obs_spec.version(),
        algorithm: agent.algorithm(),
        provenance: Provenance { track: &config.track, seed: config.seed, steps, git_revision: git, command: &config.command },
        refinement: Refinement { steps: if config.algo == Algo::Opgd { config.refine_steps } else { 0 }, alpha: 0.05 },
        gearbox: config.gearbox,
    };
    let mut networks = agent.export();
    networks[0] = crate::agent::policy_network(policy);
    // A critic that read more than the policy cannot run beside it in the
    // runtime (which feeds every network the policy's observation), nor
    // one with layer norms, which the runtime does not have.
    if config.env_obs_spec() != config.obs_spec || config.agent.critic_layer_norm {
        networks.truncate(1);
    }
    Ok(export::encode(&ModelFile { header, networks })?)
}

/// `git describe` of the code this trainer was built from (`build.rs`), or
/// `unknown` outside a git checkout.
pub fn git_revision() -> String {
    env!("TRAINER_GIT_REVISION").to_string()
}

/// Writes bytes to `path` atomically (temporary file, fsync, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = fs::File::create(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, path).with_context(|| format!("cannot move {} into place", path.display()))?;
    Ok(())
}

const CHECKPOINT: &str = "checkpoint.ot";

fn save_checkpoint(out: &Path, agent: &dyn Agent, average: &PolicyAverage, replay: &Replay, progress: &Progress, config: &TrainConfig) -> Result<()> {
    let mut named = agent.named();
    named.extend(average.named());
    named.extend(replay.named());
    let meta = serde_json::to_vec(&(progress, config))?;
    named.push(("meta.json".into(), Tensor::from_slice(&meta)));
    let tmp = out.join("checkpoint.ot.tmp");
    let refs: Vec<(&str, &Tensor)> = named.iter().map(|(n, t)| (n.as_str(), t)).collect();
    Tensor::save_multi(&refs, &tmp).context("cannot write the checkpoint")?;
    fs::File::open(&tmp)?.sync_all()?;
    fs::rename(&tmp, out.join(CHECKPOINT))?;
    Ok(())
}

/// A checkpoint's tensors, run state and config.
type Checkpoint = (Vec<(String, Tensor)>, Progress, TrainConfig);

/// A run's checkpoint, for inspection.
pub struct SavedRun {
    /// Every tensor: the agent's networks and optimizers, the replay buffer.
    pub named: Vec<(String, Tensor)>,
    /// Steps trained.
    pub steps: u64,
    /// The run's config.
    pub config: TrainConfig,
}

/// A run folder's `config.json`: what the run was (or goes on being) trained with.
pub fn read_run_config(run: &Path) -> Result<TrainConfig> {
    let path = run.join("config.json");
    let text = fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: bad config.json", run.display()))
}

/// Reads a run's checkpoint for inspection.
pub fn read_checkpoint(run: &Path, device: Device) -> Result<SavedRun> {
    let (named, progress, config) = load_checkpoint(run, device)?;
    Ok(SavedRun { named, steps: progress.step, config })
}

fn load_checkpoint(out: &Path, device: Device) -> Result<Checkpoint> {
    let path = out.join(CHECKPOINT);
    let named = Tensor::load_multi_with_device(&path, device)
        .with_context(|| format!("cannot read checkpoint {} (corrupted or from another version?)", path.display()))?;
    let meta = crate::nets::find(&named, "meta.json").with_context(|| format!("{} is not a trainer checkpoint", path.display()))?;
    let bytes = Vec::<u8>::try_from(meta.to_device(Device::Cpu).to_kind(Kind::Uint8))?;
    let (progress, config): (Progress, TrainConfig) =
        serde_json::from_slice(&bytes).with_context(|| format!("{}: corrupted checkpoint metadata", path.display()))?;
    Ok((named, progress, config))
}

/// Keeps the first `rows` data rows of `metrics.csv` (what the checkpoint had).
fn truncate_metrics(path: &Path, rows: u64) -> Result<()> {
    let text = fs::read_to_string(path).unwrap_or_default();
    let mut kept: Vec<&str> = text.lines().take(rows as usize + 1).collect();
    if kept.is_empty() {
        kept.push(METRICS_HEADER);
    }
    write_atomic(path, (kept.join("\n") + "\n").as_bytes())
}

/// Runs (or resumes) a training run into `out`.
pub fn train(config: &TrainConfig, out: &Path, resume: bool, device: Device, quiet: bool) -> Result<TrainOutcome> {
    if config.agent.buffer < config.agent.batch {
        bail!("--buffer {} is smaller than --batch {}: no minibatch could be drawn", config.agent.buffer, config.agent.batch);
    }
    if config.critic_sees_road && config.obs_spec != ObsSpec::V1 {
        // The critic's view is v2, which extends v1 only.
        bail!("--critic-sees-road gives the critic v2's inputs on top of the policy's v1: train it with --obs-spec 1");
    }
    fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let metrics_path = out.join("metrics.csv");
    tch::manual_seed(config.seed as i64);
    let mut agent = make_agent(config, device)?;
    let mut average = PolicyAverage::new(agent.actor(), config.policy_average);
    let mut replay = Replay::new(config.agent.buffer, config.env_obs_spec().dim());
    let mut progress = Progress { rng: config.seed ^ 0xA11CE, episode_seed: config.seed, ..Progress::default() };
    let mut resumed = config.clone();
    if resume && out.join(CHECKPOINT).exists() {
        let (named, saved, saved_config) = load_checkpoint(out, device)?;
        if saved_config.algo != config.algo || saved_config.track != config.track || saved_config.seed != config.seed {
            bail!("{} was written by another run (algo, track or seed differ); use a new --out", out.display());
        }
        if saved_config.critic_sees_road != config.critic_sees_road {
            let with = if saved_config.critic_sees_road { "with" } else { "without" };
            bail!("{} was trained {with} --critic-sees-road; resume it {with} it (or train into a new --out)", out.display());
        }
        if saved_config.agent.critic_layer_norm != config.agent.critic_layer_norm {
            let with = if saved_config.agent.critic_layer_norm { "with" } else { "without" };
            bail!("{} was trained {with} --critic-layer-norm; resume it {with} it (or train into a new --out)", out.display());
        }
        if saved_config.obs_spec != config.obs_spec {
            bail!(
                "{} was trained on ObsSpec v{}; resume it with --obs-spec {} (or train into a new --out)",
                out.display(),
                saved_config.obs_spec.version(),
                saved_config.obs_spec.version()
            );
        }
        agent.load(&named)?;
        average.load(&named)?;
        replay = Replay::load(&named)?;
        if replay.capacity() != config.agent.buffer {
            bail!("{} holds a replay buffer of {} transitions; resume it with --buffer {} (or train into a new --out)", out.display(), replay.capacity(), replay.capacity());
        }
        progress = saved;
        truncate_metrics(&metrics_path, progress.metrics_rows)?;
        // The command that started the run stays its provenance; one that
        // resumed it with other settings (more steps, say) is added, and
        // config.json says what the run goes on with.
        let same_settings = TrainConfig { command: saved_config.command.clone(), ..config.clone() } == saved_config;
        let command = if same_settings || config.command.is_empty() {
            saved_config.command.clone()
        } else if saved_config.command.is_empty() {
            config.command.clone()
        } else {
            format!("{}; resumed as {}", saved_config.command, config.command)
        };
        resumed = TrainConfig { command, ..config.clone() };
        if resumed != saved_config {
            write_atomic(&out.join("config.json"), &serde_json::to_vec_pretty(&resumed)?)?;
        }
    } else {
        write_atomic(&metrics_path, format!("{METRICS_HEADER}\n").as_bytes())?;
        write_atomic(&out.join("config.json"), &serde_json::to_vec_pretty(config)?)?;
    }
    let config = &resumed;
    let mut events = Events::rewrite(out, &crate::metrics::read(&metrics_path)?)?;

    let tracks = load_tracks(config)?;
    let mut env = env::open(&config.env, tracks.clone(), config.rules())?;
    let mut rng = Rng::from_state(progress.rng);
    if config.imitation_steps > 0 && !progress.imitated {
        let loss = imitate(agent.as_mut(), env.as_mut(), &tracks, config, &mut replay, &mut rng, device, quiet)?;
        if !quiet {
            eprintln!("trainer: imitation warm start, {} steps, actor MSE {loss:.5}", config.imitation_steps);
        }
        progress.imitated = true;
        average.restart(agent.actor());
        if config.eval_every > 0 {
            keep_if_best(agent.as_ref(), &average, config, &mut progress, 0, out)?;
        }
    }
    let repeat = config.rules().action_repeat;
    // The interrupted episode restarts as it began, at the step it began.
    env.set_random_starts(config.random_starts_at(progress.step - progress.episode_actions.len() as u64));
    let mut obs = env.reset(progress.episode_seed)?;
    // The episode so far, for the critic's diagnostic at its end (rebuilt,
    // not checkpointed: replaying the interrupted episode's actions restores
    // the simulator and these alike).
    let mut trace = EpisodeTrace::default();
    // The trace feeds the critic: its view of the state.
    let obs_dim = config.env_obs_spec().dim();
    for a in progress.episode_actions.clone() {
        let step = env.step_for(a, repeat)?;
        trace.push(&obs[..obs_dim], &a, step.reward);
        obs = step.obs;
    }

    let mut bar = Reporter::new("steps", config.steps, progress.step, quiet);
    let started = Instant::now();
    let wall_before = progress.wall_s;
    let mut metrics = fs::OpenOptions::new().append(true).open(&metrics_path)?;
    while progress.step < config.steps {
        let a = config.noise.apply(agent.act(&obs, device), progress.step, &mut rng, &mut progress.brake_pulse);
        let step = env.step_for(a, repeat)?;
        replay.push(&obs, &a, step.reward, &step.obs, step.terminated);
        trace.push(&obs[..obs_dim], &a, step.reward);
        progress.episode_actions.push(a);
        progress.episode_return += step.reward as f64;
        obs = step.obs;
        if replay.len() >= config.agent.batch && progress.step >= config.learning_starts {
            let batch = replay.sample(config.agent.batch, &mut rng, config.agent.reward_scale, device);
            agent.actor_optimizer().lr = config.actor_lr(progress.step);
            let Losses { critic, actor, grad, orth_residual, grad_rel_error } = agent.update(&batch);
            average.update(agent.actor());
            for (acc, v) in progress.episode_losses.iter_mut().zip([critic, actor, orth_residual, grad]) {
                *acc += v;
            }
            progress.episode_grad_rel_error += grad_rel_error;
            progress.episode_updates += 1;
        }
        progress.step += 1;
        if step.terminated || step.truncated {
            progress.ticks += env.ticks() as u64;
            let s = step.sensors;
            let n = progress.episode_updates.max(1) as f64;
            let [critic, actor, orth, grad] = progress.episode_losses.map(|v| v / n);
            let grad_rel_error = progress.episode_grad_rel_error / n;
            let (q, mc) = trace.critic_bias(agent.critic(), config.agent.gamma, config.agent.reward_scale, device);
            let lap_time = if env.laps() > 0 { format!("{:.3}", s.last_lap_time) } else { String::new() };
            writeln!(
                metrics,
                "{},{},{:.4},{:.6},{:.6},{:.6},{:.6},{},{:.1},{},{},{},{:.2},{:.4},{:.4},{:.6}",
                progress.step,
                progress.episode,
                progress.episode_return,
                critic,
                actor,
                orth,
                grad,
                progress.episode_actions.len(),
                s.dist_raced,
                env.laps(),
                lap_time,
                progress.ticks,
                wall_before + started.elapsed().as_secs_f64(),
                q,
                mc,
                grad_rel_error,
            )?;
            events.episode(&Episode {
                step: progress.step,
                ret: progress.episode_return,
                critic_loss: critic,
                actor_loss: actor,
                orth_residual: orth,
                grad_loss: grad,
                laps: env.laps(),
                lap_time: (env.laps() > 0).then_some(s.last_lap_time as f64),
                ticks: progress.ticks,
                wall_s: wall_before + started.elapsed().as_secs_f64(),
                q_estimate: q,
                mc_return: mc,
                grad_rel_error,
            })?;
            progress.metrics_rows += 1;
            progress.recent_returns.push(progress.episode_return);
            if progress.recent_returns.len() > 10 {
                progress.recent_returns.remove(0);
            }
            bar.message(format!(
                "ep {} return {:.0} laps {} dist {:.0} m",
                progress.episode,
                progress.episode_return,
                env.laps(),
                s.dist_raced
            ));
            progress.episode += 1;
            progress.episode_seed = config.seed.wrapping_add(progress.episode);
            progress.episode_actions.clear();
            progress.episode_return = 0.0;
            progress.episode_losses = [0.0; 4];
            progress.episode_grad_rel_error = 0.0;
            progress.episode_updates = 0;
            progress.brake_pulse = BrakePulse::default();
            trace = EpisodeTrace::default();
            env.set_random_starts(config.random_starts_at(progress.step));
            obs = env.reset(progress.episode_seed)?;
        }
        bar.position(progress.step);
        if config.eval_every > 0 && progress.step % config.eval_every == 0 {
            let ticks = progress.ticks + env.ticks() as u64;
            keep_if_best(agent.as_ref(), &average, config, &mut progress, ticks, out)?;
        }
        if progress.step % config.checkpoint_every == 0 || progress.step == config.steps {
            metrics.flush()?;
            progress.rng = rng.state();
            progress.wall_s = wall_before + started.elapsed().as_secs_f64();
            save_checkpoint(out, agent.as_ref(), &average, &replay, &progress, config)?;
        }
    }
    bar.finish();
    let model = out.join("policy.model");
    write_atomic(&model, &model_file(agent.as_ref(), average.policy(agent.actor()), config, progress.step, &git_revision())?)?;
    if average.is_averaging() {
        // The actor as it ended, for comparison with the average.
        write_atomic(&out.join("actor.model"), &model_file(agent.as_ref(), agent.actor(), config, progress.step, &git_revision())?)?;
    }
    // The run is complete without its picture: a missing font only warns.
    let title = format!("{} on {}", format!("{:?}", config.algo).to_uppercase(), config.track);
    if let Err(e) = crate::plot::train_png(&crate::metrics::read(&metrics_path)?, &title, &out.join("train.png")) {
        eprintln!("warning: no train.png: {e:#}");
    }
    let recent = &progress.recent_returns;
    let final_return = if recent.is_empty() { 0.0 } else { recent.iter().sum::<f64>() / recent.len() as f64 };
    Ok(TrainOutcome {
        episodes: progress.episode,
        model,
        wall_s: wall_before + started.elapsed().as_secs_f64(),
        final_return,
    })
}

/// One episode's decisions, kept to compare the critic with what happened.
#[derive(Debug, Default)]
struct EpisodeTrace {
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
}

impl EpisodeTrace {
    fn push(&mut self, obs: &[f32], action: &[f32], reward: f32) {
        self.obs.extend_from_slice(obs);
        self.actions.extend_from_slice(action);
        self.rewards.push(reward);
    }

    /// The overestimation diagnostic: the critic's mean `Q(s_t, a_t)` and the
    /// mean discounted return actually obtained from the same decisions
    /// (scaled as in the TD target), over the first half of the episode
    /// (a truncated episode's tail has no future to count). `(0, 0)` for an
    /// empty episode.
    fn critic_bias(&self, critic: &Mlp, gamma: f64, reward_scale: f32, device: Device) -> (f64, f64) {
        let n = self.rewards.len();
        let half = n.div_ceil(2);
        if half == 0 {
            return (0.0, 0.0);
        }
        let mut returns = vec![0.0f64; n];
        let mut g = 0.0;
        for t in (0..n).rev() {
            g = self.rewards[t] as f64 * reward_scale as f64 + gamma * g;
            returns[t] = g;
        }
        let mc = returns[..half].iter().sum::<f64>() / half as f64;
        let q = tch::no_grad(|| {
            let s = Tensor::from_slice(&self.obs[..half * (critic.inputs() - ACTION_DIM)]).view([half as i64, -1]).to_device(device);
            let a = Tensor::from_slice(&self.actions[..half * ACTION_DIM]).view([half as i64, -1]).to_device(device);
            critic.forward(&crate::agent::state_action(&s, &a)).mean(Kind::Float).double_value(&[])
        });
        (q, mc)
    }
}

/// One evaluation: `eval_laps` laps with the runtime on every training
/// track.
struct Tour {
    /// Never off the track on any of them.
    clean: bool,
    /// Laps completed, all tracks together.
    laps: u32,
    /// Their times, s.
    lap_time_sum: f64,
    /// The flying lap (the second); with several tracks the sum of theirs,
    /// when every track has one.
    flying_lap: Option<f64>,
    max_abs_track_pos: f64,
    /// Distance raced where the car first left a track (the first track
    /// left, in the config's order).
    first_off_m: Option<f64>,
}

impl Tour {
    /// Every track for `laps` laps in at most 120 s (6,000 ticks) a lap.
    fn drive(model: &[u8], tracks: &[&str], laps: u32) -> Result<Tour> {
        let mut tour = Tour { clean: true, laps: 0, lap_time_sum: 0.0, flying_lap: Some(0.0), max_abs_track_pos: 0.0, first_off_m: None };
        for track in tracks {
            let r = crate::eval::evaluate(model, track, laps, 6_000 * u64::from(laps), None)?;
            tour.clean &= r.off_track_ticks == 0;
            tour.laps += r.laps;
            tour.lap_time_sum += r.lap_times.iter().sum::<f64>();
            tour.flying_lap = tour.flying_lap.zip(r.lap_times.get(1)).map(|(sum, lap)| sum + lap);
            tour.max_abs_track_pos = tour.max_abs_track_pos.max(r.max_abs_track_pos);
            tour.first_off_m = tour.first_off_m.or(r.first_off_m);
        }
        Ok(tour)
    }

    /// Clean laps first, then laps at all (a drive that hits a wall and
    /// goes on beats one that stops), then less time for them. The 120 s
    /// a lap hold a lap of most tracks; on the longest (e-track-2, wheel-2,
    /// ole-road-1: laps of 125-135 s) a drive gets its last lap in only by
    /// being fast, and scores it then.
    fn score(&self) -> f64 {
        let clean_laps = if self.clean { self.laps as f64 } else { 0.0 };
        clean_laps * 1e7 + self.laps as f64 * 1e5 - self.lap_time_sum
    }
}

/// Drives `eval_laps` laps of every training track with the runtime and keeps the
/// model as `best.model` when it beats the best so far ([`Tour::score`]).
fn keep_if_best(agent: &dyn Agent, average: &PolicyAverage, config: &TrainConfig, progress: &mut Progress, ticks: u64, out: &Path) -> Result<()> {
    let drive = |policy: &Mlp| -> Result<(Vec<u8>, Tour)> {
        let bytes = model_file(agent, policy, config, progress.step, &git_revision())?;
        let tour = Tour::drive(&bytes, &config.tracks(), config.eval_laps)?;
        Ok((bytes, tour))
    };
    let (bytes, r) = drive(average.policy(agent.actor()))?;
    let actor = if average.is_averaging() {
        let (_, a) = drive(agent.actor())?;
        Some((a.clean, a.flying_lap))
    } else {
        None
    };
    if config.snapshots && r.clean {
        let dir = out.join("snapshots");
        std::fs::create_dir_all(&dir)?;
        write_atomic(&dir.join(format!("{:07}.model", progress.step)), &bytes)?;
    }
    let score = r.score();
    if progress.best_score.is_none_or(|b| score > b) {
        progress.best_score = Some(score);
        write_atomic(&out.join("best.model"), &bytes)?;
    }
    progress.evals.push(EvalRow {
        step: progress.step,
        ticks,
        laps: r.laps,
        clean: r.clean,
        flying_lap: r.flying_lap,
        max_abs_track_pos: r.max_abs_track_pos,
        first_off_m: r.first_off_m,
        actor,
    });
    let mut csv = format!("{EVALS_HEADER}\n");
    for e in &progress.evals {
        let lap = e.flying_lap.map_or(String::new(), |t| format!("{t:.3}"));
        let actor = e.actor.map_or(",".to_string(), |(clean, lap)| format!("{},{}", u8::from(clean), lap.map_or(String::new(), |t| format!("{t:.3}"))));
        let off = e.first_off_m.map_or(String::new(), |m| format!("{m:.0}"));
        csv += &format!("{},{},{},{},{lap},{:.4},{actor},{off}\n", e.step, e.ticks, e.laps, u8::from(e.clean), e.max_abs_track_pos);
    }
    write_atomic(&out.join("evals.csv"), csv.as_bytes())
}

/// A training track's teacher, as its folder holds it.
enum TeacherFile {
    /// `DIR/TRACK.model`: a policy.
    Model(PathBuf, Vec<u8>),
    /// `DIR/TRACK.plan`: the settings (JSON) of a `sim::planner` plan that
    /// learns the track's speeds when the run starts.
    Plan(PathBuf, PlannerConfig),
}

/// A training track's teacher, loaded.
enum Teacher<'a> {
    Model(Box<runtime::Model<'a>>),
    Plan(Plan),
}

/// The warm start's teachers: `config.teachers/TRACK.model`, else
/// `TRACK.plan`, else `default.plan` (one planner's settings for every
/// track without its own teacher: generated tracks, say), for each training
/// track, in `config.tracks()` order (none without teachers).
fn teacher_files(config: &TrainConfig) -> Result<Vec<TeacherFile>> {
    let Some(dir) = &config.teachers else { return Ok(Vec::new()) };
    anyhow::ensure!(config.env == "sim", "teachers label the embedded simulator's tracks (--env sim)");
    config
        .tracks()
        .iter()
        .map(|track| {
            let (model, own_plan) = (dir.join(format!("{track}.model")), dir.join(format!("{track}.plan")));
            let plan = if own_plan.exists() { own_plan } else { dir.join("default.plan") };
            if plan.exists() && !model.exists() {
                let text = fs::read_to_string(&plan).with_context(|| format!("cannot read {}", plan.display()))?;
                let settings: PlannerConfig =
                    serde_json::from_str(&text).with_context(|| format!("{}: not a planner's settings (JSON of grip, aero, brake, margin, rounds, laps and optionally edge)", plan.display()))?;
                settings.check().map_err(|e| anyhow::anyhow!("{}: {e}", plan.display()))?;
                return Ok(TeacherFile::Plan(plan, settings));
            }
            let bytes = fs::read(&model).with_context(|| format!("no teacher for `{track}`: cannot read {} (nor a {track}.plan or default.plan there)", model.display()))?;
            Ok(TeacherFile::Model(model, bytes))
        })
        .collect()
}

/// Loads a teacher: a model into `weights` (sized here), checked against
/// the run (its observation and gearbox must be the student's), or a plan
/// learned on `track`.
fn load_teacher<'a>(config: &TrainConfig, track: &Arc<Track>, file: &'a TeacherFile, weights: &'a mut Vec<f32>, quiet: bool) -> Result<Teacher<'a>> {
    match file {
        TeacherFile::Model(path, bytes) => {
            *weights = vec![0.0; export::weights_needed(bytes).with_context(|| format!("{}", path.display()))?];
            let model = runtime::Model::load(bytes, weights).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            anyhow::ensure!(model.obs_spec() == config.obs_spec, "{} reads ObsSpec v{}, the run v{}", path.display(), model.obs_spec().version(), config.obs_spec.version());
            anyhow::ensure!(model.header.gearbox == config.gearbox, "{} shifts with {:?}, the run with {:?}", path.display(), model.header.gearbox, config.gearbox);
            Ok(Teacher::Model(Box::new(model)))
        }
        TeacherFile::Plan(path, settings) => {
            let (plan, drive) = Plan::learn(track, settings);
            if !quiet {
                let best = drive.best_lap.map_or("no lap".into(), |l| format!("best lap {l:.3} s"));
                eprintln!("teacher for {} ({}): a plan, {} after {} learning rounds, {best}", track.name, path.display(), if drive.clean { "clean" } else { "not clean" }, drive.rounds);
            }
            Ok(Teacher::Plan(plan))
        }
    }
}

/// The warm start: a teacher drives (the runtime's built-in controller, or
/// each track's specialist with `config.teachers`), with the exploration
/// noise on what it sends half the time so the data covers recoveries;
/// every transition goes into the replay buffer, and the actor is regressed
/// (MSE) onto the teacher's clean actions. Later rounds drive the actor
/// instead, labelled by the teacher (see `imitation_rounds`). Returns the
/// final MSE.
#[allow(clippy::too_many_arguments)]
fn imitate(
    agent: &mut dyn Agent,
    env: &mut dyn Env,
    tracks: &[Arc<Track>],
    config: &TrainConfig,
    replay: &mut Replay,
    rng: &mut Rng,
    device: Device,
    quiet: bool,
) -> Result<f64> {
    let built_in = runtime::Driver::new(None, runtime::DriverConfig { angles: sim::session::SCR_FAN, ..Default::default() });
    let files = teacher_files(config)?;
    let mut weights = vec![Vec::new(); files.len()];
    let teachers: Vec<Teacher> = files
        .iter()
        .zip(tracks)
        .zip(weights.iter_mut())
        .map(|((file, track), w)| load_teacher(config, track, file, w, quiet))
        .collect::<Result<_>>()?;
    let mut scratch = runtime::policy::Scratch::default();
    let dim = config.obs_spec.dim();
    let mut teach = |env: &dyn Env, obs: &env::Obs| -> [f32; ACTION_DIM] {
        match teachers.get(env.track_index()) {
            Some(Teacher::Model(model)) => model.policy_action(&obs[..dim], &mut scratch),
            Some(Teacher::Plan(plan)) => runtime::obs::clip_action(plan.pedals(&env.sensors())),
            None => runtime::obs::clip_action(built_in.built_in(&env.sensors())),
        }
    };
    let mut states: Vec<f32> = Vec::new();
    let mut labels: Vec<f32> = Vec::new();
    let repeat = config.rules().action_repeat;
    let noise = Noise { start: 1.0, ..config.noise };
    let mut pulse = BrakePulse::default();
    let mut loss_value = 0.0;
    for round in 0..config.imitation_rounds.max(1) as u64 {
        // Round 0's seeds are the warm start's before rounds existed.
        let seed = |k: u64| config.seed ^ (0xB0B + k) ^ (round << 40);
        let mut obs = env.reset(seed(0))?;
        let mut bar = Reporter::new(if round == 0 { "imitation steps" } else { "imitation steps, the actor driving" }, config.imitation_steps, 0, quiet);
        for k in 0..config.imitation_steps {
            bar.position(k);
            let label = teach(env, &obs);
            let driven = if round == 0 { label } else { agent.act(&obs, device) };
            // Half the time drive clean, half with noise: both kinds of state.
            // (Full-strength noise, whatever the run's epsilon: narrow data makes
            // a policy that cannot recover from its own small errors.)
            let noisy = if (k / 500) % 2 == 0 { driven } else { noise.apply(driven, 0, rng, &mut pulse) };
            let step = env.step_for(noisy, repeat)?;
            replay.push(&obs, &noisy, step.reward, &step.obs, step.terminated);
            states.extend_from_slice(&obs[..dim]);
            labels.extend_from_slice(&label);
            if config.imitation_mirror {
                states.extend_from_slice(&config.obs_spec.mirror(&obs)[..dim]);
                labels.extend_from_slice(&runtime::obs::mirror_action(label));
            }
            obs = step.obs;
            if step.terminated || step.truncated {
                obs = env.reset(seed(k))?;
            }
        }
        bar.finish();
        loss_value = fit_actor(agent, &states, &labels, config, rng, device, quiet)?;
    }
    agent.sync_actor_target();
    Ok(loss_value)
}

/// Behaviour cloning: the actor regressed (MSE, Adam 1e-3, or falling to
/// 1e-5 with `imitation_anneal`, batches of 256) onto `labels` at
/// `states`, `imitation_passes` passes over them. Returns the last batch's
/// MSE.
fn fit_actor(agent: &mut dyn Agent, states: &[f32], labels: &[f32], config: &TrainConfig, rng: &mut Rng, device: Device, quiet: bool) -> Result<f64> {
    let n = labels.len() / ACTION_DIM;
    anyhow::ensure!(n > 0, "imitation gathered no steps");
    let x = Tensor::from_slice(states).view([n as i64, -1]).to_device(device);
    let y = Tensor::from_slice(labels).view([n as i64, ACTION_DIM as i64]).to_device(device);
    let params = agent.actor().parameters();
    let mut opt = crate::nets::Adam::new(&params, 1e-3);
    let mut loss_value = 0.0;
    let batch = 256.min(n);
    let fits = (config.imitation_passes as usize * n / batch).max(200);
    let mut bar = Reporter::new("imitation fits", fits as u64, 0, quiet);
    for fit in 0..fits {
        bar.position(fit as u64);
        if config.imitation_anneal {
            let (high, low) = (1e-3, 1e-5);
            opt.lr = low + (high - low) * 0.5 * (1.0 + (std::f64::consts::PI * fit as f64 / fits as f64).cos());
        }
        let idx: Vec<i64> = (0..batch).map(|_| rng.below(n) as i64).collect();
        let idx = Tensor::from_slice(&idx).to_device(device);
        let loss = agent.actor().forward(&x.index_select(0, &idx)).mse_loss(&y.index_select(0, &idx), tch::Reduction::Mean);
        opt.minimize(&params, &loss);
        loss_value = loss.double_value(&[]);
    }
    bar.finish();
    Ok(loss_value)
}

/// The model file of a run folder's checkpoint (`trainer export`).
pub fn export_checkpoint(out: &Path, device: Device) -> Result<Vec<u8>> {
    let (named, progress, config) = load_checkpoint(out, device)?;
    let mut agent = make_agent(&TrainConfig { grad_net: None, ..config.clone() }, device)?;
    agent.load(&named)?;
    let mut average = PolicyAverage::new(agent.actor(), config.policy_average);
    average.load(&named)?;
    model_file(agent.as_ref(), average.policy(agent.actor()), &config, progress.step, &git_revision())
}

#[cfg(test)]
mod tests {
    use super::Tour;

    /// An evaluation drives as many laps as asked on every track: the
    /// shipped specialist, clean on g-track-1 lap after lap, scores each.
    #[test]
    fn an_evaluation_drives_the_laps_it_is_asked_for_on_every_track() {
        let model = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/g-track-1.model")).unwrap();
        let (one, three) = (Tour::drive(&model, &["g-track-1"], 1).unwrap(), Tour::drive(&model, &["g-track-1", "g-track-1"], 3).unwrap());
        assert!(one.clean && three.clean);
        assert_eq!((one.laps, three.laps), (1, 6));
        assert_eq!(one.flying_lap, None, "one lap has no flying lap");
        let flying = three.flying_lap.expect("the second lap of each");
        assert!(three.lap_time_sum > 2.0 * flying && one.lap_time_sum > flying / 2.0, "{} {flying}", three.lap_time_sum);
        assert!(three.score() > one.score(), "more clean laps score higher");
    }
}
