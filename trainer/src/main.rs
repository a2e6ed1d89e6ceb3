//! `trainer`: learn to drive with OPGD, DDPG or TD3; evaluate and export.

use std::{path::PathBuf, process::ExitCode};

use anyhow::{bail, Context, Result};
use clap::{parser::ValueSource, ArgMatches, CommandFactory, FromArgMatches, Parser, Subcommand};
use tch::Device;
use trainer::{
    agent::{ActorGradient, AgentConfig},
    eval::{evaluate_held, EvalResult},
    noise::Noise,
    train::{train, Algo, TrainConfig},
};

/// Learns to drive a TORCS car with Orthogonal Policy Gradient Descent
/// (OPGD), or the DDPG and TD3 baselines, on the embedded simulator (default)
/// or any SCR server, and exports the model file the bot drives with.
#[derive(Parser, Debug)]
#[command(version, about, long_about)]
struct Cli {
    /// CPU threads for libtorch (1 makes CPU runs bit-reproducible).
    #[arg(long, global = true, default_value_t = 1)]
    threads: i32,
    /// Use the CPU even when CUDA is available.
    #[arg(long, global = true)]
    cpu: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Train one agent; writes metrics.csv, evals.csv, checkpoint.ot and policy.model into --out.
    ///
    /// The defaults are the from-scratch recipe measured in docs/RESULTS.md:
    /// 60,000 steps with the exploration falling to a quarter, a decision
    /// every 2 ticks with gamma 0.995, a crash penalty of 1000, stalls after 250
    /// slow ticks, episodes ending at |trackPos| 0.9, two critics (clipped
    /// double Q), tau 0.005, Gaussian noise with brake pulses, the brake
    /// released at the start, the actor's learning rate falling to a tenth,
    /// half the episodes starting anywhere on the track at speed (exploring
    /// starts). DDPG-Keras-Torcs's original form: --action-repeat 1 --gamma 0.99
    /// --crash-penalty 0 --stall-ticks 0 --edge 1 --actor-lr-end 1
    /// --critics 1 --tau 0.001 --noise ornstein-uhlenbeck --brake-bias 0
    /// --brake-chance 0 --random-starts 0 (what the warm-started recipe of
    /// `make demo` uses, with --imitate 10000).
    #[command(args_override_self = true)]
    Train(TrainArgs),
    /// Drive an exported model with the runtime on one or more tracks.
    Eval(EvalArgs),
    /// Drive a run's final policy in training episodes: as the trainer's
    /// actor acts (no refinement), with the run's episode rules and its
    /// exploration noise at a fixed epsilon, every episode from the grid.
    /// Prints the mean return and where episodes ended: what the noise and
    /// the decision period (--decision-ticks) cost, which the runtime's
    /// noise-free, every-tick evaluation leaves out.
    Episodes {
        /// A run folder trained on the simulator (config.json, policy.model).
        run: PathBuf,
        /// Exploration epsilon (the run's schedule ends at 1 - steps x
        /// --noise-decay: 0.25 with the defaults).
        #[arg(long, default_value_t = 0.25)]
        epsilon: f64,
        /// Episodes to drive.
        #[arg(long, default_value_t = 20)]
        episodes: u64,
        /// Ticks each decision holds its action [default: the run's --action-repeat].
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        decision_ticks: Option<u32>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Train every algorithm on the same budget and seeds; writes OUT/summary.md.
    Compare {
        /// Algorithms, comma-separated.
        #[arg(long, value_delimiter = ',', value_enum, default_value = "opgd,ddpg")]
        algos: Vec<Algo>,
        /// Seeds per algorithm (0..K).
        #[arg(long, default_value_t = 3)]
        seeds: u64,
        /// Runs trained at once, each its own `trainer` process with one
        /// thread [default: the CPUs this machine has].
        #[arg(long)]
        jobs: Option<usize>,
        /// The training settings shared by every run (its --algo, --seed are ignored).
        #[command(flatten)]
        train: TrainArgs,
    },
    /// Train a grid of runs on Ray Tune (a local Ray by default, or a
    /// cluster with --address); writes OUT/summary.md and Figure 2 as
    /// `compare` does.
    ///
    /// One Tune trial is one `trainer train` process with the trial's
    /// options, its run folder at OUT/sweep/TRIAL/run; every episode row of
    /// its metrics.csv is reported to Tune as it is written. The grid is
    /// --algos x --seeds x --tracks, or a sweep file (--file, TOML or JSON)
    /// with [grid] (option = [values]) and [space] (option = {uniform |
    /// loguniform | randint = [lo, hi]} or {choice = [...]}, drawn
    /// --samples times); the other `train` options given here apply to every
    /// trial. Ray comes from the project's .venv (`make setup`).
    Sweep(SweepArgs),
    /// Draw PNGs from metrics.csv: DIR/train.png for a run folder; for a
    /// `compare` folder, reward.png and loss.png (the paper's Figure 2) and
    /// every run's train.png.
    Plot {
        /// A run folder (with metrics.csv) or a compare folder.
        dir: PathBuf,
    },
    /// Measure whether an OPGD run's f_grad can follow its critic: from the
    /// run's checkpoint, with the critic and actor fixed, f_grad's relative
    /// error against the QTable's differences on held-out replay states,
    /// before and after fitting it further (the run's f_grad and a fresh
    /// one) on the rest of the buffer. Prints a Markdown table.
    GradFit {
        /// An OPGD run folder (with checkpoint.ot).
        run: PathBuf,
        /// Fit steps on the fixed critic.
        #[arg(long, default_value_t = 4000)]
        steps: usize,
        /// States per fit step.
        #[arg(long, default_value_t = 256)]
        batch: usize,
        /// Held-out states measured.
        #[arg(long, default_value_t = 4096)]
        states: usize,
    },
    /// Train one run from a TrainConfig JSON file (what `compare --jobs`
    /// starts in each child process).
    #[command(hide = true)]
    TrainConfig {
        /// The TrainConfig, as a run folder's config.json holds it.
        #[arg(long)]
        config: PathBuf,
        /// Run folder.
        #[arg(long)]
        out: PathBuf,
        /// Continue from the run folder's checkpoint.
        #[arg(long)]
        resume: bool,
    },
    /// Write the model file of a run's last checkpoint.
    Export {
        /// The run folder (with checkpoint.ot).
        #[arg(long)]
        run: PathBuf,
        /// Where to write the model file [default: RUN/policy.model].
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(clap::Args, Debug)]
struct TrainArgs {
    /// Algorithm.
    #[arg(long, value_enum, default_value = "opgd")]
    algo: Algo,
    /// Track (bundled, torcs-data name, gen2-SEED, gen3-SEED or gen-SEED for a generated road
    /// course, or XML path) for the simulator; a comma-separated list trains one policy on all of them (each episode
    /// on one, drawn by its seed; evaluations and best.model drive every
    /// one of them)
    #[arg(long, default_value = "opgd-speedway")]
    track: String,
    /// Steps (decisions; each holds its action for --action-repeat ticks;
    /// 60,000 = 120,000 ticks, about 5-20 minutes on 2 cores).
    #[arg(long, default_value_t = 60_000)]
    steps: u64,
    /// Seed of networks, exploration and sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run folder.
    #[arg(long)]
    out: PathBuf,
    /// `sim` (embedded simulator) or `scr:HOST:PORT` (TORCS's SCR robot, `sim serve`).
    #[arg(long, default_value = "sim")]
    env: String,
    /// Continue from the run folder's checkpoint (exactly, on the simulator).
    #[arg(long)]
    resume: bool,
    /// Episode limit in 20 ms ticks (truncation).
    #[arg(long, default_value_t = 4000)]
    max_episode_ticks: u32,
    /// Ticks each decision holds its action (1: DDPG-Keras-Torcs, a decision
    /// every tick); a step of --steps is one decision. The runtime and the
    /// bot decide every tick: the training episodes drive the policy held
    /// for this many ticks (`trainer episodes` and `eval --decision-ticks`
    /// measure the difference, docs/RESULTS.md section 4; 2 against 4
    /// measured there: more stable runs, as clean final policies).
    #[arg(long, default_value_t = 2)]
    action_repeat: u32,
    /// Reward of a terminal tick (off the track, backwards, stalled) lowered
    /// by this, in the reward's km/h units (0: DDPG-Keras-Torcs).
    #[arg(long, default_value_t = 1000.0)]
    crash_penalty: f32,
    /// Consecutive ticks under 5 km/h that end an episode as stalled (0:
    /// DDPG-Keras-Torcs, any tick after the first 100).
    #[arg(long, default_value_t = 250)]
    stall_ticks: u32,
    /// |trackPos| that ends a training episode as off the track (1: the
    /// edge; less keeps a margin from it that noise-free driving, judged at
    /// 1, then has).
    #[arg(long, default_value_t = 0.9)]
    edge: f32,
    /// What a tick earns: gym-torcs (DDPG-Keras-Torcs's, speed along the
    /// track less speed times |trackPos|: it pays to stay on the centre line)
    /// or progress (the distance raced along the track: racing lines that
    /// use the width pay; for pace)
    #[arg(long, value_enum, default_value = "gym-torcs")]
    reward: trainer::env::Reward,
    /// gym-torcs reward: the weight of its centre-line term, speed times
    /// |trackPos| (1: DDPG-Keras-Torcs's; less lets a racing line use the
    /// track's width, for pace: docs/RESULTS.md section 8)
    #[arg(long, default_value_t = 1.0)]
    centre_weight: f32,
    /// When the runtime shifts down, in training and in the model file:
    /// current-gear-rpm (under 5,000 rpm in the current gear: every model
    /// before format version 3) or power-band (while the gear below stays
    /// under 8,000 rpm: the engine near its torque peak through corners,
    /// and no corner on the downshift point; two seeds each on g-track-1
    /// came out level, docs/RESULTS.md section 10)
    #[arg(long, default_value = "current-gear-rpm", value_parser = gearbox)]
    gearbox: export::Gearbox,
    /// What the policy observes: 1 (the 29 SCR sensor values), 2 (those
    /// and the road's curvature over the next 300 m, read from the track's
    /// file: the bot then needs --track) or 3 (v1's and each rangefinder's
    /// rate over the last 0.1 s: a wall the car closes on against one that
    /// stays ahead; runtime/src/obs.rs)
    #[arg(long, default_value = "1", value_parser = obs_spec)]
    obs_spec: runtime::obs::ObsSpec,
    /// The critic (and OPGD's f^grad) also read the road's curvature
    /// ahead (ObsSpec v2's extra inputs) while the policy and the model
    /// file keep --obs-spec: an asymmetric actor-critic, so the bot needs
    /// no track file (the model file then holds the policy alone)
    #[arg(long)]
    critic_sees_road: bool,
    /// A tick on which the car takes damage (a barrier, or its floor
    /// landing on the road) ends the training episode as a crash, with
    /// --crash-penalty (off: damage goes unnoticed in training;
    /// docs/RESULTS.md section 17)
    #[arg(long)]
    damage_ends_episode: bool,
    /// Discount per decision (0.995 per 2-tick decision looks as far ahead,
    /// about 8 s, as 0.99 per 4 ticks; DDPG-Keras-Torcs: 0.99 per tick).
    #[arg(long, default_value_t = 0.995)]
    gamma: f64,
    /// Soft target update rate (DDPG-Keras-Torcs: 0.001).
    #[arg(long, default_value_t = 0.005)]
    tau: f64,
    /// Q networks in the shared critic: 1, or 2 with the minimum of their
    /// targets (clipped double Q; TD3 always uses 2).
    #[arg(long, default_value_t = 2)]
    critics: usize,
    /// With 2 critics, how far the TD target leans from their mean to
    /// their minimum: 1 is the minimum (clipped double Q, TD3's), 0 the
    /// mean; between, the mean less this times half their spread, which
    /// charges less where the critics disagree (fast corners, rare crashes)
    #[arg(long, default_value_t = 1.0, value_parser = bot::parse_unit_interval)]
    critic_pessimism: f64,
    /// Target policy smoothing (TD3, and DDPG/OPGD with
    /// --target-smoothing): the spread and the clip of the noise on the
    /// target actor's next action, per action component (Fujimoto et al.:
    /// 0.2,0.5; on the steer 0.2 is some 4 degrees of wheel, a swerve at
    /// 250 km/h, so the critic values a car near the limit as one that
    /// steers that badly)
    #[arg(long, default_value = "0.2,0.5", value_parser = spread_and_clip)]
    target_noise: [f64; 2],
    /// Layer-norm the critics' hidden layers (no gain or bias of their
    /// own): a layer's pre-activations at zero mean and unit variance
    /// before each ReLU, which bounds what a rarely seen input does to Q.
    /// The model file then holds the policy alone (the runtime has no
    /// layer norm, and the policy needs none)
    #[arg(long)]
    critic_layer_norm: bool,
    /// DDPG, OPGD: TD3's target policy smoothing in the critic's TD target
    /// (clipped noise, 0.2 within +-0.5, on the target actor's next action;
    /// TD3 always has it).
    #[arg(long)]
    target_smoothing: bool,
    /// DDPG: the actor and the target networks update every N critic
    /// updates (TD3's delay; TD3 always waits 2).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    policy_delay: u64,
    /// Initial bias of the actor's brake output (0: brake 0.5 at the start,
    /// -3: 0.05).
    #[arg(long, default_value_t = -5.0, allow_negative_numbers = true)]
    brake_bias: f64,
    /// Rewards are multiplied by this in the TD target.
    #[arg(long, default_value_t = 0.01)]
    reward_scale: f32,
    /// Steps before updates start.
    #[arg(long, default_value_t = 1000)]
    learning_starts: u64,
    /// Checkpoint every N steps.
    #[arg(long, default_value_t = 5000)]
    checkpoint_every: u64,
    /// Minibatch size.
    #[arg(long, default_value_t = 32)]
    batch: usize,
    /// Replay capacity in transitions (decisions); the oldest are overwritten
    /// when it is full. 100,000 is DDPG-Keras-Torcs's; a run on many tracks
    /// may keep all of its steps (docs/RESULTS.md section 14). Fixed for a run:
    /// --resume refuses another.
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u64).range(1..))]
    buffer: u64,
    /// Hidden layer widths, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "300,600")]
    hidden: Vec<i64>,
    /// Exploration noise: ornstein-uhlenbeck (DDPG-Keras-Torcs) or gaussian
    /// (the policy's action plus --gaussian-sigma N(0, 1)).
    #[arg(long, value_enum, default_value = "gaussian")]
    noise: trainer::noise::NoiseKind,
    /// Gaussian noise: spread of steer, accel, brake.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.2,0.05")]
    gaussian_sigma: Vec<f32>,
    /// Exploration epsilon decay per step (DDPG-Keras-Torcs: 1e-5; the
    /// default takes it from 1 to 0.25 over the default 60,000 steps).
    #[arg(long, default_value_t = 1.25e-5)]
    noise_decay: f64,
    /// Exploration epsilon at step 0 (DDPG-Keras-Torcs: 1).
    #[arg(long, default_value_t = 1.0)]
    noise_start: f64,
    /// Exploration epsilon never falls below this.
    #[arg(long, default_value_t = 0.0)]
    noise_floor: f64,
    /// Brake pulses: chance per decision (times epsilon) that exploration
    /// starts one, the brake at a random level in [0.2, 1] and the throttle
    /// lifted (0: none).
    #[arg(long, default_value_t = 0.1, value_parser = bot::parse_unit_interval)]
    brake_chance: f64,
    /// A brake pulse holds for a random 1..=N decisions.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    brake_hold: u32,
    /// Exploring starts: this fraction of the training episodes starts at a
    /// random point of the track at a random speed (--start-speed) instead
    /// of on the grid; evaluations always start on the grid [default: 0.5
    /// on the simulator; an SCR server always starts on the grid: 0].
    #[arg(long, value_parser = bot::parse_unit_interval)]
    random_starts: Option<f64>,
    /// Exploring starts fall linearly from --random-starts at step 0 to
    /// this fraction of it at the last step (1: constant; 0: the run ends
    /// on grid starts only, the start every evaluation drives).
    #[arg(long, default_value_t = 1.0, value_parser = bot::parse_unit_interval)]
    random_starts_end: f64,
    /// An exploring start's speed, drawn uniformly from LOW,HIGH km/h
    /// (faster than the policy dares, it meets corners at speeds from which
    /// only the car's full braking saves it)
    #[arg(long, default_value = "0,200", value_parser = speed_range)]
    start_speed: [f64; 2],
    /// OPGD: action refinement steps K through f_grad written into the
    /// model file (the runtime refines each action K times; evaluations
    /// drive with it; the paper's Figure 3). Measured over eight 5-seed
    /// studies: K = 0 drove 24 of 40 final policies clean, K = 1 26; with
    /// these defaults (study15) K = 0 4 of 5, K = 1 2 of 5, the other two
    /// held on the grid by the refinement (docs/RESULTS.md section 4).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=export::MAX_REFINE_STEPS as i64))]
    refine_steps: u32,
    /// OPGD: what the actor's step follows: grad-net (f^grad's fit of the
    /// QTable, the paper's Algorithm 1) or qtable (the QTable's differences
    /// themselves; an ablation of f^grad's approximation). Measured at
    /// 60,000 steps (docs/RESULTS.md, study8): qtable 5 of 5 clean final
    /// policies and near DDPG's return, grad-net 2 of 5 and about half.
    #[arg(long, value_enum, default_value = "grad-net")]
    opgd_actor_gradient: ActorGradient,
    /// OPGD: Adam steps f_grad takes on each update's QTable (the paper: 1).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    opgd_grad_fit_steps: u32,
    /// OPGD: f_grad learns the QTable's differences divided by their
    /// running RMS (its last layer rescaled as that moves, the outputs kept;
    /// the exported f_grad is in Q's units either way).
    #[arg(long)]
    opgd_grad_normalise: bool,
    /// Critic updates before the actor's first (useful after --imitate).
    #[arg(long, default_value_t = 0)]
    actor_warmup: i64,
    /// Actor (policy) learning rate (DDPG-Keras-Torcs: 1e-4).
    #[arg(long, default_value_t = 1e-4)]
    lr_actor: f64,
    /// The actor's learning rate falls linearly to this fraction of
    /// --lr-actor by the last step (1: constant).
    #[arg(long, default_value_t = 0.1)]
    actor_lr_end: f64,
    /// Critic learning rate, also f_grad's (DDPG-Keras-Torcs: 1e-3).
    #[arg(long, default_value_t = 1e-3)]
    lr_critic: f64,
    /// OPGD: start f_grad from this model file's `grad` network.
    #[arg(long)]
    grad_net: Option<PathBuf>,
    /// Warm start: N steps of the built-in controller into the replay buffer,
    /// and the actor fitted to its actions (behaviour cloning) before RL.
    #[arg(long, default_value_t = 0)]
    imitate: u64,
    /// Distillation: --imitate's teachers are specialists, one per
    /// training track in this folder, in place of the built-in controller:
    /// a model file TRACK.model (with the run's observation and gearbox),
    /// or TRACK.plan, a planner's settings as JSON (`{"grip": 1.7, "aero":
    /// 0.0015, "brake": 15, "margin": 2, "rounds": 60, "laps": 3}`: a
    /// driver that knows the track's geometry and learns its speeds in the
    /// simulator when the run starts; `sim plan` shows its laps), else
    /// default.plan, the settings for every track without its own teacher
    /// (generated courses, gen2-SEED: `sim generate`)
    #[arg(long)]
    teachers: Option<PathBuf>,
    /// Rounds of --imitate: after the first (the teacher drives), each
    /// round drives the fitted actor for --imitate more steps, labelled by
    /// the teacher, and refits on all of it (DAgger)
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=20))]
    imitate_rounds: u32,
    /// Each refit of --imitate lowers its learning rate from 1e-3 to 1e-5
    /// along a cosine (default: 1e-3 throughout), for a closer fit
    #[arg(long)]
    imitate_anneal: bool,
    /// Also fit each state --imitate gathers mirrored (left and right
    /// exchanged, the steer's label too): the student learns every
    /// training track's mirror image as well (twice the data per refit)
    #[arg(long)]
    imitate_mirror: bool,
    /// Passes of each --imitate refit over everything gathered so far (a
    /// refit starts from the last round's actor, so later rounds need fewer)
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=100))]
    imitate_passes: u32,
    /// Evaluate every N steps (--eval-laps laps of every training track with
    /// the runtime); the best goes to best.model, every result to
    /// evals.csv; 0 = never.
    #[arg(long, default_value_t = 5000)]
    eval_every: u64,
    /// Laps of each evaluation on every track, in at most 120 s a lap (3
    /// catches the fast policies that leave the track on the third).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..))]
    eval_laps: u32,
    /// Also keep each clean evaluation's model as OUT/snapshots/STEP.model
    /// (about 1.5 MB each), to pick one by racing them in real TORCS:
    /// `scripts/race_table.py --models-from OUT/snapshots`.
    #[arg(long)]
    snapshots: bool,
    /// Export (and evaluate) a running average of the actor's weights at
    /// this rate per update instead of the actor itself (uniform over the
    /// first 1/rate updates); 0: the actor.
    #[arg(long, default_value_t = 0.0, value_parser = bot::parse_unit_interval)]
    policy_average: f64,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Args, Debug)]
struct SweepArgs {
    /// Algorithms, comma-separated (a sweep file's grid.algo wins).
    #[arg(long, value_delimiter = ',', value_enum, default_value = "opgd,ddpg")]
    algos: Vec<Algo>,
    /// Seeds per algorithm (0..K; a sweep file's grid.seed wins).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Tracks, comma-separated [default: --track].
    #[arg(long, value_delimiter = ',')]
    tracks: Vec<String>,
    /// Sweep file (TOML, or JSON by extension): [grid] and [space] of any
    /// `trainer train` option.
    #[arg(long)]
    file: Option<PathBuf>,
    /// Samples of the grid; each draws the [space] options anew.
    #[arg(long, default_value_t = 1)]
    samples: usize,
    /// Trial scheduler: fifo (every trial to the end) or asha (stops poor
    /// trials early on --metric).
    #[arg(long, value_enum, default_value = "fifo")]
    scheduler: Scheduler,
    /// The metrics.csv column ASHA compares (return, critic_loss, laps,
    /// distance, ...).
    #[arg(long, default_value = "return")]
    metric: String,
    /// Whether --metric is better high (max) or low (min).
    #[arg(long, value_parser = ["max", "min"], default_value = "max")]
    mode: String,
    /// Steps before ASHA may stop a trial [default: a quarter of --steps].
    #[arg(long)]
    grace_steps: Option<u64>,
    /// A Ray cluster to run on (`auto` after `ray start`, or `ray://HOST:10001`);
    /// none: a local Ray on this machine.
    #[arg(long)]
    address: Option<String>,
    /// CPUs of the local Ray [default: this machine's].
    #[arg(long)]
    num_cpus: Option<usize>,
    /// CPUs per trial.
    #[arg(long, default_value_t = 1.0)]
    cpus_per_trial: f64,
    /// GPUs per trial (fractions share one; the trainer uses CUDA when it
    /// has one).
    #[arg(long, default_value_t = 0.0)]
    gpus_per_trial: f64,
    /// The training options of every trial; --out is the sweep folder
    /// (Tune's storage path; shared storage on a cluster), --resume restores
    /// an interrupted sweep, --algo, --seed and --track are the grid's.
    #[command(flatten)]
    train: TrainArgs,
}

/// Trial schedulers of `sweep`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Scheduler {
    Fifo,
    Asha,
}

#[derive(clap::Args, Debug)]
struct EvalArgs {
    /// The model file.
    #[arg(long)]
    model: PathBuf,
    /// Tracks, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "opgd-speedway")]
    tracks: Vec<String>,
    /// Laps per track.
    #[arg(long, default_value_t = 2)]
    laps: u32,
    /// Give up after this many ticks per track.
    #[arg(long, default_value_t = 20_000)]
    max_ticks: u64,
    /// Refinement steps K to compare (the file's default when omitted), comma-separated.
    #[arg(long, value_delimiter = ',')]
    refine: Vec<u32>,
    /// Hold each decision's steer and pedals for this many ticks (the
    /// trainer's --action-repeat: how its training episodes drive); 1: a
    /// decision every tick, as the bot drives.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    decision_ticks: u32,
    /// A policy's brake under this counts as none, as the bot drives (its
    /// --brake-floor; 0: the policy's own brake, as in training episodes).
    #[arg(long, default_value_t = runtime::DriverConfig::default().brake_floor, value_parser = bot::parse_pedal)]
    brake_floor: f32,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("trainer: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn device(cpu: bool) -> Device {
    if cpu {
        Device::Cpu
    } else {
        Device::cuda_if_available()
    }
}

fn train_config(a: &TrainArgs) -> TrainConfig {
    TrainConfig {
        algo: a.algo,
        track: a.track.clone(),
        env: a.env.clone(),
        steps: a.steps,
        seed: a.seed,
        max_episode_ticks: a.max_episode_ticks,
        action_repeat: a.action_repeat.max(1),
        crash_penalty: a.crash_penalty,
        stall_ticks: a.stall_ticks,
        edge: a.edge,
        actor_lr_end: a.actor_lr_end,
        learning_starts: a.learning_starts,
        checkpoint_every: a.checkpoint_every.max(1),
        agent: AgentConfig {
            batch: a.batch,
            buffer: a.buffer as usize,
            hidden: a.hidden.clone(),
            actor_warmup: a.actor_warmup,
            lr_actor: a.lr_actor,
            lr_critic: a.lr_critic,
            gamma: a.gamma,
            tau: a.tau,
            reward_scale: a.reward_scale,
            critics: a.critics.max(1),
            pessimism: a.critic_pessimism,
            critic_layer_norm: a.critic_layer_norm,
            td3_noise: a.target_noise,
            target_smoothing: a.target_smoothing,
            policy_delay: a.policy_delay,
            brake_bias: a.brake_bias,
            actor_gradient: a.opgd_actor_gradient,
            grad_fit_steps: a.opgd_grad_fit_steps as usize,
            grad_normalise: a.opgd_grad_normalise,
            ..AgentConfig::default()
        },
        noise: Noise {
            kind: a.noise,
            gaussian_sigma: [0, 1, 2].map(|i| a.gaussian_sigma.get(i).copied().unwrap_or(Noise::default().gaussian_sigma[i])),
            decay: a.noise_decay,
            start: a.noise_start,
            floor: a.noise_floor,
            brake_chance: a.brake_chance,
            brake_hold: a.brake_hold,
            ..Noise::default()
        },
        grad_net: a.grad_net.clone(),
        imitation_steps: a.imitate,
        teachers: a.teachers.clone(),
        imitation_rounds: a.imitate_rounds,
        imitation_anneal: a.imitate_anneal,
        imitation_mirror: a.imitate_mirror,
        imitation_passes: a.imitate_passes,
        eval_every: a.eval_every,
        eval_laps: a.eval_laps,
        snapshots: a.snapshots,
        policy_average: a.policy_average,
        random_starts: a.random_starts.unwrap_or(if a.env == "sim" { 0.5 } else { 0.0 }),
        random_starts_end: a.random_starts_end,
        start_speed: a.start_speed,
        refine_steps: a.refine_steps,
        reward: a.reward,
        centre_weight: a.centre_weight,
        gearbox: a.gearbox,
        obs_spec: a.obs_spec,
        critic_sees_road: a.critic_sees_road,
        damage_ends: a.damage_ends_episode,
        command: command_line(),
    }
}

/// Two comma-separated numbers, each passing `valid`.
fn two_numbers(value: &str, valid: impl Fn(f64) -> bool) -> Option<[f64; 2]> {
    match value.split(',').map(|v| v.trim().parse::<f64>().ok().filter(|v| valid(*v))).collect::<Vec<_>>()[..] {
        [Some(a), Some(b)] => Some([a, b]),
        _ => None,
    }
}

/// `SPREAD,CLIP`, both numbers >= 0.
fn spread_and_clip(value: &str) -> Result<[f64; 2], String> {
    two_numbers(value, |v| v.is_finite() && v >= 0.0).ok_or_else(|| format!("`{value}` is not SPREAD,CLIP (two numbers >= 0, say 0.2,0.5)"))
}

/// `LOW,HIGH` km/h, 0 <= LOW <= HIGH <= 400.
fn speed_range(value: &str) -> Result<[f64; 2], String> {
    two_numbers(value, |v| (0.0..=400.0).contains(&v))
        .filter(|[low, high]| low <= high)
        .ok_or_else(|| format!("`{value}` is not LOW,HIGH (km/h, 0 <= LOW <= HIGH <= 400, say 0,300)"))
}

fn obs_spec(version: &str) -> Result<runtime::obs::ObsSpec, String> {
    version.parse().ok().and_then(runtime::obs::ObsSpec::from_version).ok_or_else(|| "1, 2 or 3".into())
}

fn gearbox(name: &str) -> Result<export::Gearbox, String> {
    match name {
        "power-band" => Ok(export::Gearbox::PowerBand),
        "current-gear-rpm" => Ok(export::Gearbox::CurrentGearRpm),
        _ => Err("power-band or current-gear-rpm".into()),
    }
}

/// This process's command line, as the model file's provenance records it
/// (`trainer` for the program's path).
fn command_line() -> String {
    let mut words: Vec<String> = std::env::args().skip(1).collect();
    words.insert(0, "trainer".into());
    words.join(" ")
}

/// `compare` with `jobs` runs at once, each a `trainer train-config` child
/// process (one libtorch thread each, so every run stays reproducible).
fn compare_in_processes(base: &TrainConfig, algos: &[Algo], seeds: u64, out: &std::path::Path, jobs: usize, resume: bool, cpu: bool) -> Result<Vec<trainer::compare::RunSummary>> {
    let exe = std::env::current_exe().context("cannot find the trainer binary")?;
    let grid = trainer::compare::grid(algos, seeds);
    let mut pending = grid.iter();
    let mut running: Vec<(std::process::Child, String)> = Vec::new();
    loop {
        while running.len() < jobs {
            let Some(&(algo, seed)) = pending.next() else { break };
            let dir = trainer::compare::run_dir(out, &base.track, algo, seed);
            std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
            let config = dir.join("run.json");
            std::fs::write(&config, serde_json::to_vec_pretty(&TrainConfig { algo, seed, ..base.clone() })?)?;
            let mut cmd = std::process::Command::new(&exe);
            cmd.args(["--threads", "1"]);
            if cpu {
                cmd.arg("--cpu");
            }
            eprintln!("compare: {algo:?} seed {seed} -> {}", dir.display());
            cmd.arg("train-config").arg("--config").arg(config).arg("--out").arg(dir);
            if resume {
                cmd.arg("--resume");
            }
            end_with_parent(&mut cmd);
            running.push((cmd.spawn().context("cannot start a training process")?, format!("{algo:?} seed {seed}")));
        }
        if running.is_empty() {
            break;
        }
        // Wait for whichever run ends first.
        let done = loop {
            if let Some(i) = running.iter_mut().position(|(child, _)| matches!(child.try_wait(), Ok(Some(_)))) {
                break i;
            }
            std::thread::sleep(std::time::Duration::from_millis(200));
        };
        let (mut child, name) = running.swap_remove(done);
        let status = child.wait()?;
        if !status.success() {
            for (other, _) in &mut running {
                let _ = other.kill();
            }
            anyhow::bail!("compare: the run {name} failed ({status})");
        }
        eprintln!("compare: {name} done");
    }
    trainer::compare::finish(base, &grid, out)
}

/// A run ends when `compare` does, however it ends (a SIGTERM or SIGKILL
/// to `compare` alone included): no orphan keeps training. Its checkpoint
/// and `metrics.csv` stay as they were, and `compare --resume` goes on.
fn end_with_parent(cmd: &mut std::process::Command) {
    #[cfg(target_os = "linux")]
    // SAFETY: prctl is async-signal-safe and touches no memory of ours.
    unsafe {
        use std::os::unix::process::CommandExt;
        let parent = libc::getpid();
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // A parent that died between the fork and the prctl sent no
            // signal (a loaded machine widens that window): end now.
            if libc::getppid() != parent {
                return Err(std::io::Error::from_raw_os_error(libc::ESRCH));
            }
            Ok(())
        });
    }
}

/// The `train` options given on a `sweep` command line, as arguments for
/// every trial's `trainer train` (the grid's own and the sweep's folder
/// left out).
fn shared_train_args(sweep: &ArgMatches) -> Vec<String> {
    let own = ["out", "resume", "algo", "seed", "track", "quiet"];
    let train = <TrainArgs as clap::Args>::augment_args(clap::Command::new("train"));
    let mut args = Vec::new();
    for arg in train.get_arguments() {
        let id = arg.get_id().as_str();
        if own.contains(&id) || sweep.value_source(id) != Some(ValueSource::CommandLine) {
            continue;
        }
        let long = arg.get_long().expect("train options are long");
        if arg.get_action().takes_values() {
            let values: Vec<String> = sweep.get_raw(id).into_iter().flatten().map(|v| v.to_string_lossy().into_owned()).collect();
            args.extend([format!("--{long}"), values.join(",")]);
        } else {
            args.push(format!("--{long}"));
        }
    }
    args
}

fn sweep_spec(a: &SweepArgs, matches: &ArgMatches, cpu: bool) -> Result<trainer::sweep::Spec> {
    use serde_json::Value;
    let mut grid = std::collections::BTreeMap::new();
    grid.insert("algo".to_string(), a.algos.iter().map(|x| Value::from(format!("{x:?}").to_lowercase())).collect());
    grid.insert("seed".to_string(), (0..a.seeds.max(1)).map(Value::from).collect());
    let tracks = if a.tracks.is_empty() { vec![a.train.track.clone()] } else { a.tracks.clone() };
    grid.insert("track".to_string(), tracks.into_iter().map(Value::from).collect());
    let mut spaces = std::collections::BTreeMap::new();
    if let Some(file) = &a.file {
        let f = trainer::sweep::read_sweep_file(file)?;
        grid.extend(f.grid);
        spaces = f.space;
    }
    let storage = std::path::absolute(&a.train.out).with_context(|| format!("bad --out {}", a.train.out.display()))?;
    Ok(trainer::sweep::Spec {
        trainer: std::env::current_exe().context("cannot find the trainer binary")?,
        global_args: if cpu { vec!["--cpu".into()] } else { Vec::new() },
        base_args: shared_train_args(matches),
        grid,
        spaces,
        samples: a.samples.max(1),
        scheduler: format!("{:?}", a.scheduler).to_lowercase(),
        metric: a.metric.clone(),
        mode: a.mode.clone(),
        max_steps: a.train.steps,
        grace_steps: a.grace_steps.unwrap_or(a.train.steps / 4).max(1),
        address: a.address.clone(),
        num_cpus: a.num_cpus.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1),
        cpus_per_trial: a.cpus_per_trial,
        gpus_per_trial: a.gpus_per_trial,
        storage,
        name: trainer::sweep::EXPERIMENT.into(),
        resume: a.train.resume,
    })
}

fn run() -> Result<()> {
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches)?;
    trainer::keep_freed_memory();
    tch::set_num_threads(cli.threads.max(1));
    match cli.command {
        Command::Compare { algos, seeds, jobs, train } => {
            let base = train_config(&train);
            if base.tracks().len() != 1 {
                bail!("compare runs on one track (`--track {}` names {}); train a multi-track policy with `trainer train`", base.track, base.tracks().len());
            }
            let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
            let runs = if jobs == 1 {
                trainer::compare::compare(&base, &algos, seeds.max(1), &train.out, train.resume, device(cli.cpu))?
            } else {
                compare_in_processes(&base, &algos, seeds.max(1), &train.out, jobs, train.resume, cli.cpu)?
            };
            print!("{}", trainer::compare::summary_markdown(&base, &runs));
            for file in ["summary.md", "reward.png", "loss.png"] {
                println!("written: {}", train.out.join(file).display());
            }
            Ok(())
        }
        Command::Sweep(a) => {
            let sub = matches.subcommand_matches("sweep").expect("the sweep subcommand");
            let spec = sweep_spec(&a, sub, cli.cpu)?;
            eprintln!("sweep: {} on Ray Tune, trials in {}/{}", spec.scheduler, spec.storage.display(), trainer::sweep::EXPERIMENT);
            let runs = trainer::sweep::run(&spec)?;
            println!("{} finished trials summarised", runs.len());
            println!("written: {}", spec.storage.join("summary.md").display());
            Ok(())
        }
        Command::TrainConfig { config, out, resume } => {
            let text = std::fs::read_to_string(&config).with_context(|| format!("cannot read {}", config.display()))?;
            let config: TrainConfig = serde_json::from_str(&text).with_context(|| format!("{}: not a TrainConfig", config.display()))?;
            train(&config, &out, resume, device(cli.cpu), true)?;
            Ok(())
        }
        Command::Train(a) => {
            let config = train_config(&a);
            let dev = device(cli.cpu);
            eprintln!("trainer: {:?} on {} ({}), {} steps, seed {}, device {:?}", config.algo, config.track, config.env, config.steps, config.seed, dev);
            let outcome = train(&config, &a.out, a.resume, dev, a.quiet)?;
            println!(
                "trained {} episodes in {:.1} s; mean return of the last 10: {:.0}; model: {}",
                outcome.episodes,
                outcome.wall_s,
                outcome.final_return,
                outcome.model.display()
            );
            Ok(())
        }
        Command::Eval(a) => {
            let bytes = std::fs::read(&a.model).with_context(|| format!("cannot read model {}", a.model.display()))?;
            let ks: Vec<Option<u32>> = if a.refine.is_empty() { vec![None] } else { a.refine.iter().map(|k| Some(*k)).collect() };
            let mut results: Vec<(Option<u32>, EvalResult)> = Vec::new();
            for track in &a.tracks {
                for k in &ks {
                    results.push((*k, evaluate_held(&bytes, track, a.laps, a.max_ticks, *k, a.decision_ticks, a.brake_floor)?));
                }
            }
            if a.json {
                let rows: Vec<serde_json::Value> = results
                    .iter()
                    .map(|(k, r)| serde_json::json!({"refine_steps": k, "result": r}))
                    .collect();
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                let mut weights = vec![0.0; export::weights_needed(&bytes)?];
                let header = export::load(&bytes, &mut weights)?.header;
                let p = header.provenance;
                println!("{}: {:?}, trained on {} (seed {}, {} steps) at {}", a.model.display(), header.algorithm, p.track, p.seed, p.steps, p.git_revision);
                if !p.command.is_empty() {
                    println!("  by: {}", p.command);
                }
                println!("{:<16} {:>3} {:>5} {:>9} {:>7} {:>9} {:>8}  lap times", "track", "K", "laps", "best lap", "damage", "off-track", "off at");
                for (k, r) in &results {
                    let laps: Vec<String> = r.lap_times.iter().map(|t| format!("{t:.3}")).collect();
                    let k = k.map_or("file".into(), |k| k.to_string());
                    let best = r.best_lap.map_or("-".into(), |b| format!("{b:.3}"));
                    let off_at = r.first_off_m.map_or("-".into(), |m| format!("{m:.0} m"));
                    println!("{:<16} {:>3} {:>5} {:>9} {:>7.0} {:>9} {:>8}  {}", r.track, k, r.laps, best, r.damage, r.off_track_ticks, off_at, laps.join(" "));
                }
            }
            Ok(())
        }
        Command::Episodes { run, epsilon, episodes, decision_ticks, json } => {
            let r = trainer::eval::training_episodes(&run, epsilon, episodes, decision_ticks)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                let ended: Vec<String> = r.ended_at_m.iter().map(|m| format!("{m:.0}")).collect();
                println!(
                    "{}: {} episodes at epsilon {}, decisions every {} ticks: mean return {:.0}; {} ended on the track's edge, backwards or stalled{}",
                    run.display(),
                    r.returns.len(),
                    r.epsilon,
                    r.decision_ticks,
                    r.mean_return(),
                    ended.len(),
                    if ended.is_empty() { String::new() } else { format!(" (at {} m)", ended.join(", ")) }
                );
            }
            Ok(())
        }
        Command::Plot { dir } => {
            let written = if dir.join("metrics.csv").is_file() {
                trainer::plot::run_png(&dir)?;
                vec![dir.join("train.png")]
            } else {
                trainer::compare::replot(&dir)?
            };
            for png in written {
                println!("wrote {}", png.display());
            }
            Ok(())
        }
        Command::GradFit { run, steps, batch, states } => {
            let report = trainer::grad_fit::measure(&run, steps, batch, states, 8)?;
            print!("{}", report.to_markdown(&run));
            Ok(())
        }
        Command::Export { run, out } => {
            let bytes = trainer::train::export_checkpoint(&run, device(cli.cpu))?;
            let out = out.unwrap_or_else(|| run.join("policy.model"));
            trainer::train::write_atomic(&out, &bytes)?;
            println!("wrote {}", out.display());
            Ok(())
        }
    }
}
