//! The trainer's contracts: the runtime drives exactly what tch learned,
//! OPGD's pieces do what the paper says, runs repeat and resume bit for bit,
//! and every algorithm exports a model the runtime loads.

mod common;

use std::{
    path::Path,
    sync::{Mutex, MutexGuard},
};

use common::ScratchPath;

use runtime::{
    obs::{ObsSpec, OBS_DIM},
    policy::{Backend, Scratch},
    Model,
};
use export::{Network, Role};
use tch::{Device, Kind, Tensor};
use trainer::{
    agent::{ActorGradient, Agent, AgentConfig, Losses},
    noise::Noise,
    opgd::{q_table, Opgd},
    train::{Algo, TrainConfig, TrainOutcome},
};

/// Torch's global generator is one per process, and these tests run in
/// parallel: whatever seeds it or draws from it (every network's
/// initialisation) holds this, so that a run compared for exactness starts
/// from the weights its seed gives and not from a neighbour's draws.
static TORCH_RNG: Mutex<()> = Mutex::new(());

fn torch_rng() -> MutexGuard<'static, ()> {
    // A test that failed holding it leaves it poisoned, not held.
    TORCH_RNG.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// `trainer::train::train` with torch's generator to itself.
fn train(config: &TrainConfig, out: &Path, resume: bool, device: Device, quiet: bool) -> anyhow::Result<TrainOutcome> {
    let _rng = torch_rng();
    trainer::train::train(config, out, resume, device, quiet)
}

fn run_dir(name: &str) -> ScratchPath {
    ScratchPath::new("trainer-test", name)
}

fn small(algo: Algo, steps: u64) -> TrainConfig {
    TrainConfig {
        algo,
        track: "opgd-oval".into(),
        env: "sim".into(),
        steps,
        seed: 7,
        max_episode_ticks: 400,
        action_repeat: 1,
        crash_penalty: 0.0,
        stall_ticks: 0,
        edge: 1.0,
        actor_lr_end: 1.0,
        learning_starts: 100,
        checkpoint_every: 500,
        agent: AgentConfig { hidden: vec![32, 32], batch: 16, buffer: 5000, ..AgentConfig::default() },
        noise: Noise::default(),
        grad_net: None,
        imitation_steps: 0,
        teachers: None,
        imitation_rounds: 1,
        imitation_anneal: false,
        imitation_mirror: false,
        imitation_passes: 20,
        eval_every: 0,
        eval_laps: 2,
        snapshots: false,
        policy_average: 0.0,
        random_starts: 0.0,
        random_starts_end: 1.0,
        start_speed: trainer::env::START_SPEED_KMH,
        refine_steps: 0,
        reward: trainer::env::Reward::GymTorcs,
        centre_weight: 1.0,
        gearbox: export::Gearbox::CurrentGearRpm,
        obs_spec: ObsSpec::V1,
        damage_ends: false,
        critic_sees_road: false,
        command: String::new(),
    }
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

/// A run's `metrics.csv` without its `wall_s` column (the one thing that
/// differs between two identical runs).
fn metrics_without_wall_time(run: &Path) -> String {
    let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_s").expect("a wall_s column");
    text.lines()
        .map(|line| line.split(',').enumerate().filter(|(i, _)| *i != wall).map(|(_, f)| f).collect::<Vec<_>>().join(","))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn runtime_forward_equals_tch_on_recorded_observations() {
    let _rng = torch_rng();
    tch::manual_seed(3);
    let agent = Opgd::new(AgentConfig::default(), Device::Cpu);
    let config = small(Algo::Opgd, 0);
    let bytes = trainer::train::model_file(&agent, agent.actor(), &config, 0, "test").unwrap();
    let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
    let model = Model::load(&bytes, &mut weights).unwrap();
    let observations: Vec<[f32; OBS_DIM]> = tests::recorded_observations();
    assert_eq!(observations.len(), 1000);
    let flat: Vec<f32> = observations.iter().flatten().copied().collect();
    let torch = agent.actor().forward(&Tensor::from_slice(&flat).view([1000, OBS_DIM as i64]));
    let torch = Vec::<f32>::try_from(torch.flatten(0, -1)).unwrap();
    let mut worst = 0.0f32;
    for &backend in Backend::ALL {
        let m = model.with_backend(backend);
        let mut scratch = Scratch::default();
        for (i, o) in observations.iter().enumerate() {
            let mut out = [0.0; 3];
            m.policy().forward_with(backend, o, &mut out, &mut scratch).unwrap();
            for k in 0..3 {
                worst = worst.max((out[k] - torch[i * 3 + k]).abs());
            }
        }
    }
    assert!(worst <= 1e-5, "runtime vs tch: {worst}");
}

/// Q(s, a) = -|a - a*|^2 with a* = (0.3, 0.6, 0.2): dQ/da = -2 (a - a*).
fn quadratic_q(sa: &Tensor) -> Tensor {
    let a = sa.narrow(1, OBS_DIM as i64, 3);
    let best = Tensor::from_slice(&[0.3f32, 0.6, 0.2]).view([1, 3]);
    -(a - best).square().sum_dim_intlist([1i64].as_slice(), true, Kind::Float)
}

#[test]
fn q_table_central_differences_are_the_analytic_gradient() {
    let obs = Tensor::zeros([4, OBS_DIM as i64], (Kind::Float, Device::Cpu));
    let mu = Tensor::from_slice(&[0.0f32, 0.5, 0.1, -0.5, 0.2, 0.8, 0.3, 0.6, 0.2, 0.9, 0.1, 0.5]).view([4, 3]);
    let (actions, q) = q_table(&obs, &mu, 0.05, quadratic_q);
    assert_eq!(q.size(), [4, 6], "K = 2|A| probes, +-delta along each action axis");
    let g = Opgd::central_differences(&actions, &q);
    let analytic = (&mu - Tensor::from_slice(&[0.3f32, 0.6, 0.2]).view([1, 3])) * -2.0;
    let err = (g - analytic).abs().max().double_value(&[]);
    assert!(err < 1e-4, "central differences of a quadratic are exact: {err}");
}

/// `train_on_known_q` on `q_scale` times the quadratic: the actor's
/// distance to the optimum before and after, the first and last losses,
/// and the agent.
fn climb_known_q(config: AgentConfig, q_scale: f64) -> (f64, f64, Losses, Losses, Opgd) {
    let _rng = torch_rng();
    tch::manual_seed(5);
    let config = AgentConfig { hidden: vec![64, 64], lr_actor: 1e-3, lr_critic: 1e-3, ..config };
    let mut agent = Opgd::new(config, Device::Cpu);
    let obs = Tensor::zeros([64, OBS_DIM as i64], (Kind::Float, Device::Cpu));
    let best = Tensor::from_slice(&[0.3f32, 0.6, 0.2]).view([1, 3]);
    let distance = |agent: &Opgd| {
        let a = tch::no_grad(|| agent.actor().forward(&obs));
        (a - &best).square().sum(Kind::Float).sqrt().double_value(&[])
    };
    let before = distance(&agent);
    let (first, last) = agent.train_on_known_q(&obs, |sa| quadratic_q(sa) * q_scale, 600);
    (before, distance(&agent), first, last, agent)
}

fn with_gradient(actor_gradient: ActorGradient) -> AgentConfig {
    AgentConfig { actor_gradient, ..AgentConfig::default() }
}

/// A model-file network's forward in tch: ReLU hidden layers, a linear head.
fn exported_forward(net: &Network, x: &Tensor) -> Tensor {
    let n = net.layers.len();
    net.layers.iter().enumerate().fold(x.shallow_clone(), |h, (i, layer)| {
        let w = Tensor::from_slice(&layer.weights).view([layer.shape.outputs as i64, layer.shape.inputs as i64]);
        let y = h.matmul(&w.tr()) + Tensor::from_slice(&layer.bias);
        if i + 1 < n {
            y.relu()
        } else {
            y
        }
    })
}

#[test]
fn f_grad_learns_the_gradient_and_the_actor_climbs_it() {
    let (before, after, first, last, _) = climb_known_q(with_gradient(ActorGradient::GradNet), 1.0);
    assert!(last.grad < first.grad * 0.2, "f_grad fits the QTable: {} -> {}", first.grad, last.grad);
    assert!(
        last.grad_rel_error < 0.5 * first.grad_rel_error,
        "f_grad's relative error falls: {} -> {}",
        first.grad_rel_error,
        last.grad_rel_error
    );
    assert!(after < before * 0.5, "the actor moves toward the optimum: {before} -> {after}");
    assert!(last.orth_residual < first.orth_residual * 0.5, "residual falls: {} -> {}", first.orth_residual, last.orth_residual);
}

#[test]
fn the_actor_also_climbs_the_qtable_differences_themselves() {
    let (before, after, _, last, _) = climb_known_q(with_gradient(ActorGradient::QTable), 1.0);
    assert!(after < before * 0.5, "the actor moves toward the optimum: {before} -> {after}");
    assert!(last.grad_rel_error.is_finite(), "f_grad is still fitted and measured");
}

#[test]
fn a_normalised_f_grad_steers_the_actor_up_a_steep_q_and_exports_in_q_units() {
    // A hundredfold Q: the differences' RMS, sigma, is far from 1, so a
    // model file without sigma folded in would be off by that factor. (An
    // unnormalised f_grad is still chasing that scale after these updates:
    // its actor covers a quarter of the way, measured.)
    let config = AgentConfig { grad_normalise: true, grad_fit_steps: 4, ..AgentConfig::default() };
    let (before, after, first, last, agent) = climb_known_q(config, 100.0);
    assert!(after < before * 0.5, "the actor moves toward the optimum along f_grad: {before} -> {after}");
    assert!(last.orth_residual < first.orth_residual * 0.5, "residual falls: {} -> {}", first.orth_residual, last.orth_residual);
    let grad = agent.export().into_iter().find(|n| n.role == Role::Grad).expect("OPGD exports f_grad");
    let sa = {
        let _rng = torch_rng();
        Tensor::rand([16, (OBS_DIM + 3) as i64], (Kind::Float, Device::Cpu))
    };
    let (exported, own) = (exported_forward(&grad, &sa), agent.grad_at(&sa));
    let err = (&exported - &own).abs().max().double_value(&[]) / own.abs().max().double_value(&[]);
    assert!(err < 1e-5, "the model file's f_grad is the agent's, in Q's units: relative error {err}");
}

#[test]
fn same_seed_same_metrics() {
    tch::set_num_threads(1);
    let (a, b) = (run_dir("det-a"), run_dir("det-b"));
    for dir in [&a, &b] {
        train(&small(Algo::Opgd, 1200), dir, false, Device::Cpu, true).unwrap();
    }
    let metrics = metrics_without_wall_time(&a);
    assert!(metrics.lines().count() > 2, "episodes were logged");
    assert_eq!(metrics, metrics_without_wall_time(&b));
    assert_eq!(read(&a.join("policy.model")), read(&b.join("policy.model")));
}

/// The run's TensorBoard events hold one return per `metrics.csv` row, at
/// the same steps: readable, and nothing duplicated by a resume.
fn assert_events_follow_metrics(run: &Path) {
    let rows = trainer::metrics::read(&run.join("metrics.csv")).unwrap();
    let returns: Vec<(i64, f32)> = trainer::tensorboard::read(&run.join(trainer::tensorboard::FILE))
        .unwrap()
        .into_iter()
        .filter(|(tag, _, _)| tag == "episode/return")
        .map(|(_, step, v)| (step, v))
        .collect();
    assert!(!rows.is_empty());
    assert_eq!(returns.len(), rows.len(), "{}", run.display());
    for ((step, v), row) in returns.iter().zip(&rows) {
        assert_eq!(*step, row.step as i64);
        assert!((*v as f64 - row.ret).abs() <= 1e-3 * row.ret.abs().max(1.0), "{v} against {}", row.ret);
    }
}

#[test]
fn resume_continues_exactly() {
    tch::set_num_threads(1);
    let (whole, split) = (run_dir("whole"), run_dir("split"));
    train(&small(Algo::Td3, 2000), &whole, false, Device::Cpu, true).unwrap();
    // Stop after 1000 steps (a checkpoint lands mid-episode), then resume.
    train(&small(Algo::Td3, 1000), &split, false, Device::Cpu, true).unwrap();
    train(&small(Algo::Td3, 2000), &split, true, Device::Cpu, true).unwrap();
    assert_eq!(metrics_without_wall_time(&whole), metrics_without_wall_time(&split));
    assert_events_follow_metrics(&whole);
    assert_events_follow_metrics(&split);
    // Provenance differs only in nothing: same steps, same weights.
    assert_eq!(read(&whole.join("policy.model")), read(&split.join("policy.model")));
}

/// Trains `config(1000)` whole and as 500 steps resumed to 1000, after a
/// resume with `other` settings that must be refused; asserts that both
/// runs wrote the same metrics and model file. Returns the whole run's
/// folder, its model file and the refusal.
fn resumed_alike(name: &str, config: impl Fn(u64) -> TrainConfig, other: TrainConfig) -> (ScratchPath, Vec<u8>, String) {
    tch::set_num_threads(1);
    let (whole, split) = (run_dir(&format!("whole-{name}")), run_dir(&format!("split-{name}")));
    train(&config(1000), &whole, false, Device::Cpu, true).unwrap();
    train(&config(500), &split, false, Device::Cpu, true).unwrap();
    let refused = train(&other, &split, true, Device::Cpu, true).unwrap_err().to_string();
    train(&config(1000), &split, true, Device::Cpu, true).unwrap();
    assert_eq!(metrics_without_wall_time(&whole), metrics_without_wall_time(&split));
    let bytes = read(&whole.join("policy.model"));
    assert_eq!(bytes, read(&split.join("policy.model")));
    (whole, bytes, refused)
}

/// A TD3 run of ObsSpec `spec` resumes exactly, refuses to resume as v1,
/// and exports a model of its spec: the run folder, the model file and
/// the run's config by steps.
fn spec_resumes_and_exports(spec: ObsSpec) -> (ScratchPath, Vec<u8>, impl Fn(u64) -> TrainConfig) {
    let config = move |steps| TrainConfig { obs_spec: spec, eval_every: 500, ..small(Algo::Td3, steps) };
    let version = spec.version();
    let (whole, bytes, v1) = resumed_alike(&format!("v{version}"), config, small(Algo::Td3, 1000));
    // A run is resumed only with the spec it trained on.
    assert!(v1.contains(&format!("ObsSpec v{version}")) && v1.contains(&format!("--obs-spec {version}")), "{v1}");
    let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
    let model = Model::load(&bytes, &mut weights).unwrap();
    assert_eq!((model.obs_spec(), model.header.obs_spec_version), (spec, version));
    assert_eq!(model.policy().inputs(), spec.dim());
    (whole, bytes, config)
}

#[test]
fn a_policy_that_reads_the_road_ahead_trains_resumes_exactly_and_exports_its_spec() {
    let (whole, _, _) = spec_resumes_and_exports(ObsSpec::V2);
    // The evaluations drove it with the track's curvature.
    let evals = std::fs::read_to_string(whole.join("evals.csv")).unwrap();
    assert_eq!(evals.lines().count(), 3, "{evals}");
}

#[test]
fn a_policy_that_reads_the_rangefinders_rates_trains_resumes_exactly_and_exports_its_spec() {
    let (_, _, config) = spec_resumes_and_exports(ObsSpec::V3);
    // The critic's road extends v1 only.
    let road = TrainConfig { critic_sees_road: true, ..config(500) };
    let err = train(&road, &run_dir("v3-road"), false, Device::Cpu, true).unwrap_err().to_string();
    assert!(err.contains("--obs-spec 1"), "{err}");
}

#[test]
fn a_critic_that_reads_the_road_ahead_trains_a_v1_policy_and_resumes_exactly() {
    // OPGD: its f^grad reads the critic's view too.
    let config = |steps| TrainConfig { critic_sees_road: true, eval_every: 500, ..small(Algo::Opgd, steps) };
    let (whole, bytes, plain) = resumed_alike("asym", config, small(Algo::Opgd, 1000));
    assert!(plain.contains("with --critic-sees-road"), "{plain}");
    // The policy and its file are v1; the critic and f^grad read v2's 39
    // floats (and the action), so the file holds the policy alone.
    let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
    let model = Model::load(&bytes, &mut weights).unwrap();
    assert_eq!((model.obs_spec(), model.policy().inputs()), (ObsSpec::V1, OBS_DIM));
    assert!(model.q().is_none() && model.refinement().steps == 0);
    let saved = trainer::train::read_checkpoint(&whole, Device::Cpu).unwrap();
    let inputs = |name: &str| saved.named.iter().find(|(n, _)| n == name).map(|(_, t)| t.size()[1]).unwrap();
    assert_eq!((inputs("actor.0.w"), inputs("critic.0.w"), inputs("grad.0.w")), (29, 42, 42));
    let evals = std::fs::read_to_string(whole.join("evals.csv")).unwrap();
    assert_eq!(evals.lines().count(), 3, "{evals}");
}

#[test]
fn a_normalised_opgd_resumes_exactly() {
    tch::set_num_threads(1);
    let (whole, split) = (run_dir("whole-norm"), run_dir("split-norm"));
    let config = |steps| {
        let mut c = small(Algo::Opgd, steps);
        c.agent.grad_normalise = true;
        c.agent.grad_fit_steps = 2;
        c
    };
    train(&config(1400), &whole, false, Device::Cpu, true).unwrap();
    train(&config(700), &split, false, Device::Cpu, true).unwrap();
    train(&config(1400), &split, true, Device::Cpu, true).unwrap();
    // f_grad's scale is part of the checkpoint: the split run's f_grad
    // losses and model file are the whole run's.
    assert_eq!(metrics_without_wall_time(&whole), metrics_without_wall_time(&split));
    assert_eq!(read(&whole.join("policy.model")), read(&split.join("policy.model")));
}

#[test]
fn a_smoothed_and_delayed_ddpg_resumes_exactly_and_learns_other_values_than_a_plain_one() {
    tch::set_num_threads(1);
    let (whole, split, plain) = (run_dir("whole-smooth"), run_dir("split-smooth"), run_dir("plain-smooth"));
    let config = |steps, smoothing| {
        let mut c = small(Algo::Ddpg, steps);
        c.agent.target_smoothing = smoothing;
        c.agent.policy_delay = if smoothing { 3 } else { 1 };
        c
    };
    train(&config(1400, true), &whole, false, Device::Cpu, true).unwrap();
    train(&config(800, true), &split, false, Device::Cpu, true).unwrap();
    train(&config(1400, true), &split, true, Device::Cpu, true).unwrap();
    train(&config(1400, false), &plain, false, Device::Cpu, true).unwrap();
    // The smoothing noise's generator and the delay's phase (the critic's
    // update count: 700 at the checkpoint, 3 not dividing it) are in the checkpoint.
    assert_eq!(metrics_without_wall_time(&whole), metrics_without_wall_time(&split));
    assert_eq!(read(&whole.join("policy.model")), read(&split.join("policy.model")));
    assert_ne!(metrics_without_wall_time(&whole), metrics_without_wall_time(&plain), "smoothing and delay change the learning");
}

#[test]
fn grad_fit_measures_f_grad_on_held_out_states_and_refuses_other_algorithms() {
    tch::set_num_threads(1);
    let dir = run_dir("grad-fit");
    train(&small(Algo::Opgd, 1200), &dir, false, Device::Cpu, true).unwrap();
    // Its fresh f_grad draws from torch's generator.
    let report = {
        let _rng = torch_rng();
        trainer::grad_fit::measure(&dir, 150, 64, 256, 3).unwrap()
    };
    assert_eq!(report.run_steps, 1200);
    assert!(report.held_out.is_finite() && report.held_out > 0.0, "{report:?}");
    assert!(report.half_delta.is_finite() && report.half_delta < 1.0, "the QTable is about the same at half the probe distance: {report:?}");
    // A zero or wrong-signed slope would be 1 or more away.
    assert!(report.exact_slope < 0.3, "the QTable's differences approximate the critic's own slope: {report:?}");
    assert_eq!(report.continued.iter().map(|c| c.0).collect::<Vec<_>>(), [0, 50, 100, 150]);
    assert_eq!(report.continued[0].1, report.held_out, "fit step 0 is the run's f_grad as it was");
    // A fresh f_grad outputs about 0: its error is about the whole
    // gradient, and fitting on the other states brings it down.
    let (first, last) = (report.fresh[0].1, report.fresh.last().unwrap().1);
    assert!(first > 0.9 && last < first, "fresh f_grad: {first} -> {last}");
    assert!(report.to_markdown(&dir).contains("| 150 |"));

    let ddpg = run_dir("grad-fit-ddpg");
    train(&small(Algo::Ddpg, 300), &ddpg, false, Device::Cpu, true).unwrap();
    let err = {
        let _rng = torch_rng();
        trainer::grad_fit::measure(&ddpg, 10, 16, 16, 1).unwrap_err().to_string()
    };
    assert!(err.contains("only OPGD has an f_grad"), "{err}");
}

#[test]
fn every_algorithm_exports_a_model_the_runtime_drives() {
    for algo in [Algo::Opgd, Algo::Ddpg, Algo::Td3] {
        let dir = run_dir(&format!("e2e-{algo:?}"));
        let outcome = train(&TrainConfig { refine_steps: 2, ..small(algo, 600) }, &dir, false, Device::Cpu, true).unwrap();
        let bytes = read(&outcome.model);
        let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
        let model = Model::load(&bytes, &mut weights).unwrap();
        assert_eq!(model.grad().is_some(), algo == Algo::Opgd, "{algo:?}");
        // The file asks for the run's refinement when it has f_grad to refine with.
        assert_eq!(model.refinement().steps, if algo == Algo::Opgd { 2 } else { 0 }, "{algo:?}");
        let r = trainer::eval::evaluate(&bytes, "opgd-oval", 1, 200, None).unwrap();
        assert_eq!(r.ticks, 200, "{algo:?} drives");
        // 3 panels (return, critic, actor), 4 with OPGD's residual.
        let panels = if algo == Algo::Opgd { 4 } else { 3 };
        assert_eq!(png_size(&dir.join("train.png")), (1000, 330 * panels), "{algo:?}");
    }
}

#[test]
fn a_runs_training_episodes_replay_with_its_rules_and_noise_from_the_grid() {
    let dir = run_dir("episodes");
    train(&TrainConfig { action_repeat: 4, ..small(Algo::Ddpg, 300) }, &dir, false, Device::Cpu, true).unwrap();
    let quiet = trainer::eval::training_episodes(&dir, 0.0, 3, None).unwrap();
    assert_eq!((quiet.returns.len(), quiet.decision_ticks), (3, 4), "the run's own decision period");
    // No noise and every episode from the grid: the same episode three times.
    assert!(quiet.returns.iter().all(|r| r.is_finite() && *r == quiet.returns[0]), "{quiet:?}");
    let noisy = trainer::eval::training_episodes(&dir, 1.0, 3, Some(1)).unwrap();
    assert_eq!(noisy.decision_ticks, 1);
    assert!(noisy.returns.windows(2).any(|w| w[0] != w[1]), "the noise differs per episode: {noisy:?}");
    assert_eq!(noisy, trainer::eval::training_episodes(&dir, 1.0, 3, Some(1)).unwrap(), "deterministic");
    let err = trainer::eval::training_episodes(&run_dir("episodes-none"), 0.0, 1, None).unwrap_err();
    assert!(format!("{err:#}").contains("config.json"), "{err:#}");
}

/// Width and height of a PNG file (its IHDR chunk).
fn png_size(path: &Path) -> (u32, u32) {
    let b = read(path);
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is a PNG", path.display());
    let be = |i: usize| u32::from_be_bytes(b[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn figure_2_is_drawn_across_seeds_and_bad_metrics_are_named() {
    use trainer::metrics::Episode;
    let run = |scale: f64| -> Vec<Episode> {
        (1..=30)
            .map(|i| Episode {
                step: i * 100,
                ret: scale * i as f64,
                critic_loss: 1.0 / i as f64,
                actor_loss: -(i as f64),
                orth_residual: 0.0,
                grad_loss: 0.0,
                laps: 0,
                lap_time: None,
                ticks: i * 100,
                wall_s: i as f64,
                q_estimate: f64::NAN,
                mc_return: f64::NAN,
                grad_rel_error: 0.0,
            })
            .collect()
    };
    let dir = run_dir("figure2");
    std::fs::create_dir_all(&dir).unwrap();
    let runs = vec![(Algo::Opgd, run(1.0)), (Algo::Opgd, run(2.0)), (Algo::Ddpg, run(0.5))];
    trainer::plot::figure2(&runs, &dir).unwrap();
    assert_eq!(png_size(&dir.join("reward.png")), (1000, 660), "return against ticks and against wall time");
    assert_eq!(png_size(&dir.join("loss.png")), (1000, 1650), "critic loss, overestimation, residual, f_grad loss and relative error");

    let metrics = dir.join("metrics.csv");
    let header = trainer::train::METRICS_HEADER;
    std::fs::write(&metrics, format!("{header}\n100,0,5.0,0.1,-1,0,0,100,20.0,0,,100,1.0,0,0,0\n200,1,oops,0.1,-1,0,0,100,20.0,0,,200,2.0,0,0,0\n")).unwrap();
    let e = format!("{:#}", trainer::metrics::read(&metrics).unwrap_err());
    assert!(e.contains("metrics.csv line 3") && e.contains("return"), "{e}");
}

#[test]
fn corrupted_checkpoint_is_a_clear_error() {
    let dir = run_dir("corrupt");
    train(&small(Algo::Ddpg, 500), &dir, false, Device::Cpu, true).unwrap();
    std::fs::write(dir.join("checkpoint.ot"), b"not a checkpoint").unwrap();
    let e = train(&small(Algo::Ddpg, 800), &dir, true, Device::Cpu, true).unwrap_err();
    assert!(format!("{e:#}").contains("cannot read checkpoint"), "{e:#}");
}

#[test]
fn the_replay_capacity_is_fixed_for_a_run_and_never_below_a_minibatch() {
    let dir = run_dir("buffer");
    let mut short = small(Algo::Td3, 500);
    short.agent.buffer = 300;
    train(&short, &dir, false, Device::Cpu, true).unwrap();
    // The run's 500 steps went round the 300-slot ring: a resume with the
    // default capacity would silently train on another buffer; it is refused.
    let mut longer = small(Algo::Td3, 800);
    let e = format!("{:#}", train(&longer, &dir, true, Device::Cpu, true).unwrap_err());
    assert!(e.contains("replay buffer of 300") && e.contains("--buffer 300"), "{e}");
    longer.agent.buffer = 300;
    train(&longer, &dir, true, Device::Cpu, true).unwrap();
    let mut tiny = small(Algo::Td3, 200);
    tiny.agent.buffer = tiny.agent.batch - 1;
    let e = format!("{:#}", train(&tiny, &run_dir("buffer-tiny"), false, Device::Cpu, true).unwrap_err());
    assert!(e.contains("smaller than --batch"), "{e}");
}

#[test]
fn trains_against_an_scr_server_with_restarts() {
    // `sim serve` in a thread; episodes of 100 ticks end with (meta 1).
    let (ports, _server) = tests::race::start_server("opgd-oval", 50, 1);
    let dir = run_dir("scr");
    let config = TrainConfig {
        env: format!("scr:127.0.0.1:{}", ports[0]),
        max_episode_ticks: 100,
        action_repeat: 1,
        crash_penalty: 0.0,
        stall_ticks: 0,
        edge: 1.0,
        actor_lr_end: 1.0,
        learning_starts: 50,
        ..small(Algo::Ddpg, 350)
    };
    let outcome = train(&config, &dir, false, Device::Cpu, true).unwrap();
    assert!(outcome.episodes >= 3, "three restarts at least: {}", outcome.episodes);
    let metrics = String::from_utf8_lossy(&read(&dir.join("metrics.csv"))).into_owned();
    let lengths: Vec<u32> = metrics.lines().skip(1).filter_map(|l| l.split(',').nth(7)?.parse().ok()).collect();
    assert!(lengths.len() >= 3 && lengths.iter().all(|&n| n <= 100), "{metrics}");
    // The server thread keeps waiting for answers; the process ends it.
}

#[test]
fn fused_adam_steps_as_the_textbook_adam() {
    // Loss sum(c p^2) / 2, so the gradient is c p; the reference runs
    // Kingma and Ba's formula in f64 beside the trainer's fused f32 pass.
    let n = 1000;
    let c: Vec<f32> = (0..n).map(|i| 0.1 + (i % 17) as f32 * 0.3).collect();
    let start: Vec<f32> = (0..n).map(|i| ((i * 7919) % 1000) as f32 / 500.0 - 0.999).collect();
    let p = Tensor::from_slice(&start).set_requires_grad(true);
    let ct = Tensor::from_slice(&c);
    let lr = 1e-2;
    let mut opt = trainer::nets::Adam::new(&[&p], lr);
    let (mut rp, mut m, mut v): (Vec<f64>, Vec<f64>, Vec<f64>) =
        (start.iter().map(|&x| x as f64).collect(), vec![0.0; n], vec![0.0; n]);
    for t in 1..=20 {
        let loss = (&ct * p.square()).sum(Kind::Float) * 0.5;
        opt.minimize(&[&p], &loss);
        for (((p, m), v), c) in rp.iter_mut().zip(&mut m).zip(&mut v).zip(&c) {
            let g = *c as f64 * *p;
            *m = 0.9 * *m + 0.1 * g;
            *v = 0.999 * *v + 0.001 * g * g;
            let (mh, vh) = (*m / (1.0 - 0.9f64.powi(t)), *v / (1.0 - 0.999f64.powi(t)));
            *p -= lr * mh / (vh.sqrt() + 1e-8);
        }
    }
    let got = Vec::<f32>::try_from(p.detach()).unwrap();
    let worst = got.iter().zip(&rp).map(|(a, b)| (*a as f64 - b).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-5, "fused Adam strays from the formula by {worst}");
    let moved = got.iter().zip(&start).filter(|(a, b)| a != b).count();
    assert_eq!(moved, n, "every parameter stepped");
}

#[test]
fn compare_in_two_processes_summarises_every_run() {
    let out = run_dir("compare-jobs");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["compare", "--algos", "opgd,ddpg", "--seeds", "2", "--jobs", "2", "--steps", "300", "--track", "opgd-oval"])
        .args(["--max-episode-ticks", "200", "--hidden", "32,32", "--batch", "16", "--learning-starts", "50", "--eval-every", "150"])
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    for run in ["opgd-oval__opgd__0", "opgd-oval__opgd__1", "opgd-oval__ddpg__0", "opgd-oval__ddpg__1"] {
        assert!(out.join(run).join("policy.model").is_file(), "{run} trained");
        assert_eq!(trainer::train::read_evals(&out.join(run)).unwrap().len(), 2, "{run}: evaluations at 150 and 300 steps");
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| OPGD | 2 |") && summary.contains("| DDPG | 2 |"), "{summary}");
    assert!(summary.contains("| final return |"), "the OPGD - DDPG difference: {summary}");
    for row in ["| OPGD | 0 |", "| OPGD | 1 |", "| DDPG | 0 |", "| DDPG | 1 |"] {
        assert!(summary.lines().any(|l| l.starts_with(row)), "a row for each run ({row}): {summary}");
    }
    // The same figures and summary again from the folder alone.
    std::fs::remove_file(out.join("summary.md")).unwrap();
    trainer::compare::replot(&out).unwrap();
    assert_eq!(std::fs::read_to_string(out.join("summary.md")).unwrap(), summary);
    // Resumed, the finished runs are not trained again: the same summary.
    let resumed = std::process::Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["compare", "--algos", "opgd,ddpg", "--seeds", "2", "--jobs", "2", "--steps", "300", "--track", "opgd-oval"])
        .args(["--max-episode-ticks", "200", "--hidden", "32,32", "--batch", "16", "--learning-starts", "50", "--eval-every", "150"])
        .arg("--resume")
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(resumed.success());
    assert_eq!(std::fs::read_to_string(out.join("summary.md")).unwrap(), summary);
}

#[test]
fn compare_killed_leaves_no_training_process_behind() {
    let out = run_dir("compare-killed");
    let mut compare = std::process::Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["compare", "--algos", "opgd", "--seeds", "2", "--jobs", "2", "--steps", "100000", "--track", "opgd-oval"])
        .args(["--hidden", "32,32", "--batch", "16"])
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    let runs = loop {
        let runs = tests::procs::children(compare.id());
        if runs.len() == 2 {
            break runs;
        }
        assert!(started.elapsed().as_secs() < 30, "compare started {} runs", runs.len());
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    compare.kill().unwrap(); // SIGKILL: compare itself gets no say
    compare.wait().unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while runs.iter().any(|&pid| tests::procs::alive(pid)) {
        assert!(std::time::Instant::now() < deadline, "training processes outlived compare");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

#[test]
fn the_actor_rate_and_exploring_starts_fall_linearly_to_their_end_fractions() {
    let config = TrainConfig {
        steps: 1100,
        learning_starts: 100,
        actor_lr_end: 0.1,
        random_starts: 0.8,
        random_starts_end: 0.0,
        ..small(Algo::Opgd, 0)
    };
    let lr = |step| config.actor_lr(step) / config.agent.lr_actor;
    // The rate falls from the first update; exploring starts from step 0.
    for (step, want_lr, want_starts) in [(0, 1.0, 0.8), (100, 1.0, 0.8 * 1000.0 / 1100.0), (600, 0.55, 0.8 * 500.0 / 1100.0), (1100, 0.1, 0.0), (5000, 0.1, 0.0)] {
        assert!((lr(step) - want_lr).abs() < 1e-12, "step {step}: {} != {want_lr}", lr(step));
        let starts = config.random_starts_at(step);
        assert!((starts - want_starts).abs() < 1e-12, "step {step}: {starts} != {want_starts}");
    }
    let constant = TrainConfig { actor_lr_end: 1.0, random_starts_end: 1.0, ..config.clone() };
    assert_eq!(constant.actor_lr(900), constant.agent.lr_actor);
    assert_eq!(constant.random_starts_at(900), 0.8);
}

/// A checkpoint's tensors, its metadata without the wall time.
fn checkpoint_without_wall_time(run: &Path) -> (Vec<(String, Tensor)>, serde_json::Value) {
    let mut named = Tensor::load_multi(run.join("checkpoint.ot")).unwrap();
    let at = named.iter().position(|(n, _)| n == "meta.json").expect("meta.json in the checkpoint");
    let (_, meta) = named.remove(at);
    let mut meta: serde_json::Value = serde_json::from_slice(&Vec::<u8>::try_from(meta).unwrap()).unwrap();
    meta[0]["wall_s"] = serde_json::Value::Null;
    named.sort_by(|a, b| a.0.cmp(&b.0));
    (named, meta)
}

/// SIGKILL at random moments (`OPGD_KILLS`, 4 by default; the README's
/// command asks for 20), each time `--resume`d: the run ends with the
/// metrics, evaluations, checkpoint and model files of an uninterrupted
/// run, wall time aside.
#[test]
fn a_run_killed_at_random_and_resumed_ends_as_an_uninterrupted_one() {
    let kills: usize = std::env::var("OPGD_KILLS").ok().and_then(|k| k.parse().ok()).unwrap_or(4);
    // With the exported policy an average of the actor: its state resumes
    // too; and with exploring starts falling to none, whose schedule
    // resumes with the run.
    let config = TrainConfig {
        checkpoint_every: 10,
        eval_every: 500,
        policy_average: 0.01,
        random_starts: 0.8,
        random_starts_end: 0.0,
        ..small(Algo::Opgd, 1500)
    };
    let (whole, killed) = (run_dir("kill-whole"), run_dir("kill-killed"));
    let file = run_dir("kill-config.json");
    std::fs::write(&file, serde_json::to_vec(&config).unwrap()).unwrap();
    let trainer = |out: &Path, resume: bool| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_trainer"));
        cmd.args(["--cpu", "train-config", "--config"]).arg(&file).arg("--out").arg(out);
        if resume {
            cmd.arg("--resume");
        }
        cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null());
        cmd
    };
    let started = std::time::Instant::now();
    assert!(trainer(&whole, false).status().unwrap().success());
    let whole_s = started.elapsed().as_secs_f64();

    let mut rng = sim::rng::Rng::new(0x5EED);
    let (mut killed_runs, mut mid_checkpoint) = (0, 0);
    loop {
        let mut child = trainer(&killed, true).spawn().unwrap();
        if killed_runs < kills {
            // Anywhere from start-up on; on average the lives add up to
            // less than one whole run (each also starts up and repeats the
            // steps since its checkpoint), so the kills land before the end.
            let life = 2.0 * whole_s / (kills + 1) as f64 * rng.next_f64();
            std::thread::sleep(std::time::Duration::from_secs_f64(life));
            if child.try_wait().unwrap().is_none() {
                child.kill().unwrap(); // SIGKILL
                child.wait().unwrap();
                killed_runs += 1;
                mid_checkpoint += killed.join("checkpoint.ot.tmp").exists() as usize;
                continue;
            }
        }
        assert!(child.wait().unwrap().success(), "the last, unkilled run fails");
        break;
    }
    eprintln!("{killed_runs} kills ({mid_checkpoint} during a checkpoint write) of a {whole_s:.1} s run");
    // A life that outlives its draw finishes the run early: rare, harmless.
    assert!(2 * killed_runs >= kills, "only {killed_runs} of {kills} kills landed in a running trainer");
    assert_eq!(metrics_without_wall_time(&whole), metrics_without_wall_time(&killed));
    assert_events_follow_metrics(&killed);
    assert!(whole.join("evals.csv").exists(), "the run evaluated its policy");
    let evals = trainer::train::read_evals(&whole).unwrap();
    assert!(evals.iter().all(|e| e.actor.is_some()), "every evaluation also drove the actor itself");
    assert_ne!(read(&whole.join("policy.model")), read(&whole.join("actor.model")), "the average is not the actor");
    for file in ["policy.model", "actor.model", "best.model", "evals.csv", "config.json"] {
        assert_eq!(whole.join(file).exists(), killed.join(file).exists(), "{file}");
        if whole.join(file).exists() {
            assert_eq!(read(&whole.join(file)), read(&killed.join(file)), "{file}");
        }
    }
    let ((a, meta_a), (b, meta_b)) = (checkpoint_without_wall_time(&whole), checkpoint_without_wall_time(&killed));
    assert_eq!(meta_a, meta_b);
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x.equal(y), "checkpoint tensor {name}");
    }
}

#[test]
fn one_policy_trains_on_a_set_of_tracks_and_is_judged_on_every_one() {
    let dir = run_dir("tracks");
    let tracks = "opgd-oval,opgd-speedway";
    let command = format!("trainer train --track {tracks} --reward progress");
    let config = TrainConfig {
        track: tracks.into(),
        eval_every: 300,
        snapshots: true,
        reward: trainer::env::Reward::Progress,
        gearbox: export::Gearbox::PowerBand,
        command: command.clone(),
        ..small(Algo::Opgd, 600)
    };
    let outcome = train(&config, &dir, false, Device::Cpu, true).unwrap();
    let bytes = read(&outcome.model);
    let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
    let model = Model::load(&bytes, &mut weights).unwrap();
    assert_eq!(model.header.provenance.track, tracks, "the file names every track it trained on");
    assert_eq!(model.header.provenance.command, command);
    assert_eq!(model.header.provenance.git_revision, trainer::train::git_revision());
    assert_eq!(model.header.gearbox, export::Gearbox::PowerBand, "the file drives with the gearbox it trained with");
    let evals = std::fs::read_to_string(dir.join("evals.csv")).unwrap();
    assert_eq!(evals.lines().count(), 3, "a header and 2 evaluations: {evals}");
    assert!(dir.join("best.model").exists());
    // --snapshots: the model of every clean evaluation and of no other.
    for row in evals.lines().skip(1) {
        let f: Vec<&str> = row.split(',').collect();
        let snapshot = dir.join("snapshots").join(format!("{:07}.model", f[0].parse::<u64>().unwrap()));
        assert_eq!(snapshot.exists(), f[3] == "1", "{row}: {}", snapshot.display());
        if snapshot.exists() {
            let bytes = read(&snapshot);
            let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
            assert_eq!(Model::load(&bytes, &mut weights).unwrap().header.provenance.steps.to_string(), f[0]);
        }
    }

    let bad = TrainConfig { track: "opgd-oval,no-such-track".into(), ..small(Algo::Opgd, 10) };
    let err = train(&bad, &run_dir("tracks-bad"), false, Device::Cpu, true).unwrap_err();
    assert!(format!("{err:#}").contains("no-such-track"), "{err:#}");
}

#[test]
fn a_layer_normed_critic_trains_resumes_exactly_and_stays_out_of_the_model_file() {
    let config = |steps| {
        let mut c = small(Algo::Td3, steps);
        c.agent.critic_layer_norm = true;
        c
    };
    let (_, bytes, plain) = resumed_alike("layer-norm", config, small(Algo::Td3, 1000));
    assert!(plain.contains("--critic-layer-norm"), "{plain}");
    // The policy alone: the runtime has no layer norm to run the critic with.
    let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
    let model = export::load(&bytes, &mut weights).unwrap();
    assert!(model.network(Role::Policy).is_some() && model.network(Role::Q).is_none());
    // And the layer norm changes what is learned.
    let plain_dir = run_dir("plain-beside-layer-norm");
    train(&small(Algo::Td3, 1000), &plain_dir, false, Device::Cpu, true).unwrap();
    let plain = read(&plain_dir.join("policy.model"));
    assert_ne!(bytes, plain);
    let mut weights = vec![0.0; export::weights_needed(&plain).unwrap()];
    assert!(export::load(&plain, &mut weights).unwrap().network(Role::Q).is_some(), "a plain critic is exported");
}

/// `trainer train` on opgd-oval for 60 steps with `option value`; the
/// process's output.
fn train_cli_with(out: &std::path::Path, option: &str, value: &str) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["train", "--algo", "td3", "--track", "opgd-oval", "--steps", "60", "--learning-starts", "30"])
        .args(["--hidden", "16,16", "--batch", "8", "--eval-every", "1000", "--quiet", option, value])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// The run's config.json.
fn run_config(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap()
}

#[test]
fn the_target_noise_on_the_command_line_is_what_the_run_keeps() {
    let out = run_dir("target-noise-cli");
    assert!(train_cli_with(&out, "--target-noise", "0.05,0.125").status.success());
    assert_eq!(run_config(&out)["agent"]["td3_noise"], serde_json::json!([0.05, 0.125]));
    for bad in ["0.1", "0.1,-1", "a,b", "0.1,0.2,0.3"] {
        let refused = train_cli_with(&out, "--target-noise", bad);
        assert!(!refused.status.success(), "{bad}");
        assert!(String::from_utf8_lossy(&refused.stderr).contains("SPREAD,CLIP"), "{bad}");
    }
}

#[test]
fn the_start_speeds_on_the_command_line_are_what_the_run_keeps() {
    let out = run_dir("start-speed-cli");
    assert!(train_cli_with(&out, "--start-speed", "100,300").status.success());
    assert_eq!(run_config(&out)["start_speed"], serde_json::json!([100.0, 300.0]));
    for bad in ["300", "300,100", "10,-1", "0,500", "a,b"] {
        let refused = train_cli_with(&out, "--start-speed", bad);
        assert!(!refused.status.success(), "{bad}");
        assert!(String::from_utf8_lossy(&refused.stderr).contains("LOW,HIGH"), "{bad}");
    }
}

#[test]
fn the_imitation_passes_on_the_command_line_are_what_the_run_keeps() {
    let out = run_dir("imitate-passes-cli");
    assert!(train_cli_with(&out, "--imitate-passes", "5").status.success());
    assert_eq!(run_config(&out)["imitation_passes"], serde_json::json!(5));
    assert_eq!(run_config(&out)["imitation_anneal"], serde_json::json!(false));
    for bad in ["0", "101", "a"] {
        assert!(!train_cli_with(&out, "--imitate-passes", bad).status.success(), "{bad}");
    }
}

/// A folder whose `TRACK.model` is the shipped specialist (power-band
/// gearbox, ObsSpec v1): a teacher for distillation tests.
fn teachers_dir(name: &str, track: &str) -> ScratchPath {
    let dir = run_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(concat!(env!("CARGO_MANIFEST_DIR"), "/../models/g-track-1.model"), dir.join(format!("{track}.model"))).unwrap();
    dir
}

/// Mean |student - teacher| over the actions of 1,500 ticks of the
/// teacher's own driving from g-track-1's grid.
fn action_gap(student: &[u8], teacher: &[u8]) -> f32 {
    let mut weights = vec![0.0; export::weights_needed(teacher).unwrap()];
    let teacher = runtime::Model::load(teacher, &mut weights).unwrap();
    let mut scratch = Scratch::default();
    action_gap_to(student, |obs, _| teacher.policy_action(&obs[..ObsSpec::V1.dim()], &mut scratch))
}

/// [`action_gap`] to a teacher that acts on the observation or the sensors.
fn action_gap_to(student: &[u8], teacher: impl FnMut(&[f32], &runtime::Sensors) -> [f32; 3]) -> f32 {
    mean_over_drive(student, teacher, |student, obs, a, scratch| {
        mean_abs_gap(a, student.policy_action(&obs[..ObsSpec::V1.dim()], scratch))
    })
}

/// The mean |a - b| over an action's three values.
fn mean_abs_gap(a: [f32; 3], b: [f32; 3]) -> f32 {
    a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f32>() / 3.0
}

/// The mean of `measure(student, observation, teacher's action)` over 1,500
/// ticks of the teacher's own driving from g-track-1's grid.
fn mean_over_drive(
    student: &[u8],
    mut teacher: impl FnMut(&[f32], &runtime::Sensors) -> [f32; 3],
    mut measure: impl FnMut(&runtime::Model, &trainer::env::Obs, [f32; 3], &mut Scratch) -> f32,
) -> f32 {
    use trainer::env::{Env, Rules, SimEnv};
    let mut weights = vec![0.0; export::weights_needed(student).unwrap()];
    let student = runtime::Model::load(student, &mut weights).unwrap();
    let track = std::sync::Arc::new(sim::Track::load("g-track-1").unwrap());
    let mut env = SimEnv::new(track, Rules { gearbox: export::Gearbox::PowerBand, ..Rules::DDPG_KERAS_TORCS });
    let (mut obs, mut scratch, mut sum) = (env.reset(1).unwrap(), Scratch::default(), 0.0);
    for _ in 0..1500 {
        let a = teacher(&obs, &env.sensors());
        sum += measure(&student, &obs, a, &mut scratch);
        obs = env.step(a).unwrap().obs;
    }
    sum / 1500.0
}

#[test]
fn distillation_fits_the_actor_to_each_tracks_teacher() {
    let teachers = teachers_dir("teachers", "g-track-1");
    let teacher = read(&teachers.join("g-track-1.model"));
    let config = |imitation_steps, rounds, (anneal, passes)| TrainConfig {
        track: "g-track-1".into(),
        gearbox: export::Gearbox::PowerBand,
        max_episode_ticks: 1500,
        learning_starts: 1000,
        imitation_steps,
        imitation_rounds: rounds,
        imitation_anneal: anneal,
        imitation_mirror: false,
        imitation_passes: passes,
        teachers: Some(teachers.to_path_buf()),
        agent: AgentConfig { hidden: vec![64, 64], batch: 16, buffer: 20_000, ..AgentConfig::default() },
        ..small(Algo::Td3, 20)
    };
    let student_fitted = |name, imitation_steps, rounds, fit| {
        let out = run_dir(name);
        train(&config(imitation_steps, rounds, fit), &out, false, Device::Cpu, true).unwrap();
        read(&out.join("policy.model"))
    };
    let student = |name, imitation_steps, rounds| student_fitted(name, imitation_steps, rounds, (false, 20));
    let fresh = action_gap(&student("untaught", 0, 1), &teacher);
    let taught = action_gap(&student("taught", 3000, 1), &teacher);
    assert!(taught < 0.5 * fresh, "the student acts like its teacher: {taught} against {fresh} untaught");
    // A second round drives the student itself, and refits on both rounds.
    let dagger = student("dagger", 3000, 2);
    assert!(action_gap(&dagger, &teacher) < 0.5 * fresh);
    assert_ne!(dagger, student("taught-again", 3000, 1));
    // More passes fit closer; a falling learning rate fits otherwise, still close.
    let more = student_fitted("60-passes", 3000, 1, (false, 60));
    let more_gap = action_gap(&more, &teacher);
    assert!(more_gap < 0.7 * taught, "60 passes {more_gap} against 20 passes {taught}");
    let annealed = student_fitted("annealed", 3000, 1, (true, 60));
    assert!(action_gap(&annealed, &teacher) < 0.5 * fresh);
    assert_ne!(annealed, more);
}

#[test]
fn distillation_refuses_a_missing_or_mismatched_teacher() {
    let teachers = teachers_dir("teachers-wrong", "g-track-1");
    let config = |track: &str, gearbox| TrainConfig {
        track: track.into(),
        gearbox,
        imitation_steps: 100,
        teachers: Some(teachers.to_path_buf()),
        ..small(Algo::Td3, 20)
    };
    let refused = |config: TrainConfig| format!("{:#}", train(&config, &run_dir("refused-teacher"), false, Device::Cpu, true).unwrap_err());
    let missing = refused(config("g-track-1,opgd-oval", export::Gearbox::PowerBand));
    assert!(missing.contains("no teacher for `opgd-oval`"), "{missing}");
    let gearbox = refused(config("g-track-1", export::Gearbox::CurrentGearRpm));
    assert!(gearbox.contains("shifts with PowerBand"), "{gearbox}");
}

/// A teachers' folder whose g-track-1 teacher is a cautious planner, not
/// learned (quick, and clean on g-track-1), and those settings.
fn plan_teachers_dir(name: &str) -> (ScratchPath, sim::planner::PlannerConfig) {
    let dir = run_dir(name);
    std::fs::create_dir_all(&*dir).unwrap();
    let settings = sim::planner::PlannerConfig { grip: 0.9, rounds: 0, laps: 1, ..Default::default() };
    std::fs::write(dir.join("g-track-1.plan"), serde_json::to_string(&settings).unwrap()).unwrap();
    (dir, settings)
}

/// A small g-track-1 student of the teachers in `dir`.
fn plan_student_config(dir: &Path, imitation_steps: u64) -> TrainConfig {
    TrainConfig {
        track: "g-track-1".into(),
        gearbox: export::Gearbox::PowerBand,
        max_episode_ticks: 1500,
        learning_starts: 1000,
        imitation_steps,
        teachers: Some(dir.to_path_buf()),
        agent: AgentConfig { hidden: vec![64, 64], batch: 16, buffer: 20_000, ..AgentConfig::default() },
        ..small(Algo::Td3, 20)
    }
}

/// A track whose teachers' folder holds `TRACK.plan` is taught by a
/// planner with those settings; settings that are not a planner's are
/// refused with the file's name.
#[test]
fn a_plan_file_makes_the_planner_a_tracks_teacher() {
    use sim::planner::{Plan, PlannerConfig};
    let (dir, settings) = plan_teachers_dir("plan-teacher");
    let config = |imitation_steps| plan_student_config(&dir, imitation_steps);
    let student = |name, imitation_steps| {
        let out = run_dir(name);
        train(&config(imitation_steps), &out, false, Device::Cpu, true).unwrap();
        read(&out.join("policy.model"))
    };
    let plan = Plan::new(&sim::Track::load("g-track-1").unwrap(), &settings);
    let gap = |student: &[u8]| action_gap_to(student, |_, s| runtime::obs::clip_action(plan.pedals(s)));
    let (fresh, taught) = (gap(&student("plan-untaught", 0)), gap(&student("plan-taught", 3000)));
    assert!(taught < 0.5 * fresh, "the student acts like the planner: {taught} against {fresh} untaught");
    let refused = |text: &str| {
        std::fs::write(dir.join("g-track-1.plan"), text).unwrap();
        format!("{:#}", train(&config(100), &run_dir("plan-refused"), false, Device::Cpu, true).unwrap_err())
    };
    let unknown = refused(r#"{"grip": 1.0, "speed": 3}"#);
    assert!(unknown.contains("g-track-1.plan") && unknown.contains("not a planner's settings"), "{unknown}");
    let negative = refused(&serde_json::to_string(&PlannerConfig { grip: -1.0, ..settings }).unwrap());
    assert!(negative.contains("g-track-1.plan") && negative.contains("grip must be a positive number"), "{negative}");
}

/// `default.plan` teaches every track without its own teacher (a generated
/// course, say), and a track's own `TRACK.plan` comes first.
#[test]
fn a_default_plan_teaches_the_tracks_without_their_own() {
    use sim::planner::PlannerConfig;
    let (dir, settings) = plan_teachers_dir("default-plan");
    let on = |track: &str| TrainConfig { track: track.into(), ..plan_student_config(&dir, 100) };
    let bad = serde_json::to_string(&PlannerConfig { grip: -1.0, ..settings }).unwrap();
    std::fs::write(dir.join("default.plan"), bad).unwrap();
    train(&on("g-track-1"), &run_dir("default-plan-own"), false, Device::Cpu, true).expect("g-track-1 is taught by its own plan");
    let refused = format!("{:#}", train(&on("gen-5"), &run_dir("default-plan-bad"), false, Device::Cpu, true).unwrap_err());
    assert!(refused.contains("default.plan") && refused.contains("grip must be a positive number"), "{refused}");
    std::fs::write(dir.join("default.plan"), serde_json::to_string(&settings).unwrap()).unwrap();
    let out = run_dir("default-plan-gen");
    train(&on("gen-5"), &out, false, Device::Cpu, true).expect("gen-5 is taught by default.plan");
    std::fs::remove_file(dir.join("default.plan")).unwrap();
    let missing = format!("{:#}", train(&on("gen-5"), &run_dir("default-plan-none"), false, Device::Cpu, true).unwrap_err());
    assert!(missing.contains("no teacher for `gen-5`"), "{missing}");
}

/// With --imitate-mirror a student also learns the mirror image of the
/// states it is taught: on a mirrored state it steers the other way and
/// works the pedals alike, where a student of one direction only does not,
/// and it still drives like its teacher.
#[test]
fn a_mirrored_student_drives_a_state_and_its_mirror_alike() {
    use runtime::obs::mirror_action;
    use sim::planner::Plan;
    let (dir, settings) = plan_teachers_dir("mirror-teacher");
    let student = |name, mirror| {
        let out = run_dir(name);
        let config = TrainConfig { imitation_mirror: mirror, ..plan_student_config(&dir, 3000) };
        train(&config, &out, false, Device::Cpu, true).unwrap();
        read(&out.join("policy.model"))
    };
    let plan = Plan::new(&sim::Track::load("g-track-1").unwrap(), &settings);
    let teacher = |_: &[f32], s: &runtime::Sensors| runtime::obs::clip_action(plan.pedals(s));
    // How far the action on the mirrored state is from the mirrored action.
    let asymmetry = |student: &[u8]| {
        mean_over_drive(student, teacher, |student, obs, _, scratch| {
            let dim = ObsSpec::V1.dim();
            let (a, m) = (student.policy_action(&obs[..dim], scratch), student.policy_action(&ObsSpec::V1.mirror(obs)[..dim], scratch));
            mean_abs_gap(mirror_action(a), m)
        })
    };
    let (one_way, mirrored) = (student("one-way", false), student("mirrored", true));
    let (one_way_asymmetry, mirrored_asymmetry) = (asymmetry(&one_way), asymmetry(&mirrored));
    let (one_way_gap, mirrored_gap) = (action_gap_to(&one_way, teacher), action_gap_to(&mirrored, teacher));
    eprintln!("asymmetry: one way {one_way_asymmetry}, mirrored {mirrored_asymmetry}; gap to the teacher: {one_way_gap}, {mirrored_gap}");
    assert!(mirrored_asymmetry < 0.5 * one_way_asymmetry, "mirrored {mirrored_asymmetry} against one way {one_way_asymmetry}");
    assert!(mirrored_gap < 1.5 * one_way_gap, "it still drives like its teacher: {mirrored_gap} against {one_way_gap}");
}
