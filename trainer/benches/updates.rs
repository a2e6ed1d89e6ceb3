//! Updates per second for each algorithm (batch 32 and 256, 300-600
//! networks, one CPU thread), and the runtime's forward next to tch's
//! batch-1 forward of the same exported policy, measured in the same run.
//! `OPGD_BENCH_FORWARD_ONLY=1` skips the updates.

use std::{hint::black_box, time::Instant};

use export::Activation;
use runtime::{
    obs::OBS_DIM,
    policy::{Backend, Scratch},
    Model,
};
use sim::rng::Rng;
use tch::{Device, Kind, Tensor};
use trainer::{
    agent::{Agent, AgentConfig},
    ddpg::Ddpg,
    env::Obs,
    nets::Mlp,
    opgd::Opgd,
    replay::Replay,
    td3::Td3,
};

fn filled_replay() -> Replay {
    let mut replay = Replay::new(20_000, OBS_DIM);
    let mut rng = Rng::new(1);
    for _ in 0..20_000 {
        let o: Obs = std::array::from_fn(|_| rng.next_f64() as f32);
        let n: Obs = std::array::from_fn(|_| rng.next_f64() as f32);
        let a = [rng.next_f64() as f32 * 2.0 - 1.0, rng.next_f64() as f32, rng.next_f64() as f32];
        replay.push(&o, &a, rng.next_f64() as f32 * 100.0, &n, false);
    }
    replay
}

fn main() {
    trainer::keep_freed_memory();
    tch::set_num_threads(1);
    tch::manual_seed(0);
    if std::env::var_os("OPGD_BENCH_FORWARD_ONLY").is_none() {
        updates_per_second();
    }
    forward_race();
}

/// Updates per second of a plain PyTorch DDPG update (`ddpg_reference.py`,
/// the same shapes and batch, one thread), run with the project's `.venv`
/// python (`OPGD_BENCH_PYTHON` picks another); `None` when it cannot run.
fn pytorch_reference(batch: usize, updates: usize) -> Option<f64> {
    let python = std::env::var_os("OPGD_BENCH_PYTHON")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python"));
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/ddpg_reference.py");
    let out = std::process::Command::new(python)
        .arg(script)
        .args([batch.to_string(), updates.to_string()])
        .env("OMP_NUM_THREADS", "1")
        .output()
        .ok()?;
    if !out.status.success() {
        eprintln!("PyTorch reference failed: {}", String::from_utf8_lossy(&out.stderr));
        return None;
    }
    String::from_utf8_lossy(&out.stdout).split_whitespace().nth(1)?.parse().ok()
}

fn agent(name: &str, batch: usize) -> Box<dyn Agent> {
    let config = AgentConfig { batch, ..AgentConfig::default() };
    match name {
        "opgd" => Box::new(Opgd::new(config, Device::Cpu)),
        "ddpg" => Box::new(Ddpg::new(config, Device::Cpu)),
        _ => Box::new(Td3::new(config, Device::Cpu)),
    }
}

fn rust_updates_per_second(agent: &mut dyn Agent, replay: &Replay, batch: usize, n: usize) -> f64 {
    let mut rng = Rng::new(2);
    for _ in 0..10 {
        agent.update(&replay.sample(batch, &mut rng, 0.01, Device::Cpu));
    }
    let t = Instant::now();
    for _ in 0..n {
        let b = replay.sample(batch, &mut rng, 0.01, Device::Cpu);
        black_box(agent.update(&b));
    }
    n as f64 / t.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Each algorithm's updates per second next to the PyTorch reference's,
/// rounds interleaved so that all see the same machine load; medians of 5.
fn updates_per_second() {
    let replay = filled_replay();
    println!("updates per second (one CPU thread, 300-600 networks, median of 5 interleaved rounds):");
    println!("{:<8} {:>10} {:>12} {:>10} {:>12}", "", "batch 32", "vs PyTorch", "batch 256", "vs PyTorch");
    let names = ["pytorch", "ddpg", "opgd", "td3"];
    let mut table = vec![[0.0f64; 2]; names.len()];
    for (col, batch) in [32usize, 256].into_iter().enumerate() {
        let n = if batch == 32 { 300 } else { 100 };
        let mut agents: Vec<Box<dyn Agent>> = names[1..].iter().map(|name| agent(name, batch)).collect();
        let mut rounds = vec![Vec::new(); names.len()];
        for _ in 0..5 {
            rounds[0].push(pytorch_reference(batch, n).unwrap_or(f64::NAN));
            for (i, a) in agents.iter_mut().enumerate() {
                rounds[i + 1].push(rust_updates_per_second(a.as_mut(), &replay, batch, n));
            }
        }
        for (row, r) in table.iter_mut().zip(rounds) {
            row[col] = median(r);
        }
    }
    let py = table[0];
    for (name, row) in names.iter().zip(&table) {
        println!("{:<8} {:>10.0} {:>11.2}x {:>10.0} {:>11.2}x", name, row[0], row[0] / py[0], row[1], row[1] / py[1]);
    }
    let (ddpg, opgd) = (table[1], table[2]);
    println!("opgd / ddpg: {:.2}x at batch 32, {:.2}x at batch 256", opgd[0] / ddpg[0], opgd[1] / ddpg[1]);
    if py[0].is_nan() {
        println!("(no PyTorch reference: run `make torch`, or set OPGD_BENCH_PYTHON)");
    }
}

/// The exported policy the forward race runs: `OPGD_BENCH_MODEL` (say a
/// trained `runs/demo/policy.model`) or a freshly initialised OPGD agent's.
fn bench_model() -> (Vec<u8>, String) {
    if let Some(path) = std::env::var_os("OPGD_BENCH_MODEL") {
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("OPGD_BENCH_MODEL {}: {e}", path.to_string_lossy()));
        return (bytes, path.to_string_lossy().into_owned());
    }
    let agent = Opgd::new(AgentConfig::default(), Device::Cpu);
    let config = trainer::train::TrainConfig {
        algo: trainer::train::Algo::Opgd,
        track: "bench".into(),
        env: "sim".into(),
        steps: 0,
        seed: 0,
        max_episode_ticks: 0,
        action_repeat: 1,
        crash_penalty: 0.0,
        stall_ticks: 0,
        edge: 1.0,
        actor_lr_end: 1.0,
        learning_starts: 0,
        checkpoint_every: 1,
        agent: AgentConfig::default(),
        noise: trainer::noise::Noise::default(),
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
        obs_spec: runtime::obs::ObsSpec::V1,
        damage_ends: false,
        critic_sees_road: false,
        command: String::new(),
    };
    (trainer::train::model_file(&agent, agent.actor(), &config, 0, "bench").unwrap(), "a fresh OPGD agent".into())
}

/// The runtime's forward (its default backend, and faer's dense product)
/// against tch's batch-1 forward of the same exported policy, on 1000
/// observations recorded in TORCS; rounds interleave so that both see the
/// same machine load.
fn forward_race() {
    let (bytes, what) = bench_model();
    let needed = export::weights_needed(&bytes).unwrap();
    let mut columns = vec![0.0; needed];
    let model = Model::load(&bytes, &mut columns).unwrap();
    let mut rows = vec![0.0; needed];
    let loaded = export::load(&bytes, &mut rows).unwrap();
    let policy = loaded.policy();
    let widths: Vec<i64> =
        std::iter::once(policy.inputs() as i64).chain(policy.layers().iter().map(|l| l.outputs as i64)).collect();
    let mut actor = Mlp::new(&widths, Activation::SteerPedals, Device::Cpu);
    actor.load_export(policy, &rows).unwrap();

    let observations: Vec<[f32; OBS_DIM]> = tests::recorded_observations();
    let flat: Vec<f32> = observations.iter().flatten().copied().collect();
    let x = Tensor::from_slice(&flat).view([observations.len() as i64, OBS_DIM as i64]);
    let (w1, b1) = &actor.layers()[0];
    let zeros = tch::no_grad(|| (x.matmul(&w1.tr()) + b1).relu().eq(0.0).to_kind(Kind::Float).mean(Kind::Float));
    let zeros = f64::try_from(zeros).unwrap();

    let mut scratch = Scratch::default();
    let dense = model.with_backend(Backend::Faer);
    let mut worst = 0.0f32;
    for o in &observations {
        let a = model.policy_action(o, &mut scratch);
        let t = actor.forward_one(o, Device::Cpu);
        worst = (0..3).map(|k| (a[k] - t[k]).abs()).fold(worst, f32::max);
    }
    assert!(worst <= 1e-5, "runtime and tch disagree by {worst}");

    // Mean microseconds per forward over the recorded observations.
    let round = |f: &mut dyn FnMut(&[f32; OBS_DIM])| {
        let t = Instant::now();
        for o in &observations {
            f(black_box(o));
        }
        t.elapsed().as_secs_f64() / observations.len() as f64 * 1e6
    };
    let mut times: [Vec<f64>; 3] = Default::default();
    for r in 0..21 {
        let runtime_us = round(&mut |o| {
            black_box(model.policy_action(o, &mut scratch));
        });
        let faer_us = round(&mut |o| {
            black_box(dense.policy_action(o, &mut scratch));
        });
        let tch_us = round(&mut |o| {
            black_box(actor.forward_one(o, Device::Cpu));
        });
        if r > 0 {
            // Round 0 warms the caches.
            for (t, v) in times.iter_mut().zip([runtime_us, faer_us, tch_us]) {
                t.push(v);
            }
        }
    }
    let [runtime_us, faer_us, tch_us] = times.map(|mut t| {
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    });
    let shape: Vec<String> = widths.iter().map(i64::to_string).collect();
    println!("\nbatch-1 forward of the same {} policy ({what}),", shape.join("-"));
    println!("1000 observations recorded in TORCS, median of 20 rounds:");
    println!("{:.0} % of the first hidden layer is zero (columns the runtime skips)", zeros * 100.0);
    println!("runtime (active columns)  {runtime_us:8.2} us   {:5.1}x faster than tch", tch_us / runtime_us);
    println!("runtime (faer, dense)     {faer_us:8.2} us   {:5.1}x faster than tch", tch_us / faer_us);
    println!("tch                       {tch_us:8.2} us");
}
