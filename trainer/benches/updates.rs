//! Updates per second for each algorithm (batch 32 and 256, 300-600
//! networks, one CPU thread), and the runtime's forward next to tch's
//! batch-1 forward of the same exported policy, measured in the same run.

use std::{hint::black_box, time::Instant};

use runtime::{obs::OBS_DIM, policy::Scratch, Model};
use sim::rng::Rng;
use tch::Device;
use trainer::{
    agent::{Agent, AgentConfig},
    ddpg::Ddpg,
    opgd::Opgd,
    replay::Replay,
    td3::Td3,
};

fn filled_replay() -> Replay {
    let mut replay = Replay::new(20_000);
    let mut rng = Rng::new(1);
    for _ in 0..20_000 {
        let o: [f32; OBS_DIM] = std::array::from_fn(|_| rng.next_f64() as f32);
        let n: [f32; OBS_DIM] = std::array::from_fn(|_| rng.next_f64() as f32);
        let a = [rng.next_f64() as f32 * 2.0 - 1.0, rng.next_f64() as f32, rng.next_f64() as f32];
        replay.push(&o, &a, rng.next_f64() as f32 * 100.0, &n, false);
    }
    replay
}

fn main() {
    tch::set_num_threads(1);
    tch::manual_seed(0);
    let replay = filled_replay();
    println!("updates per second (one CPU thread, 300-600 networks):");
    println!("{:<6} {:>10} {:>10}", "algo", "batch 32", "batch 256");
    for name in ["opgd", "ddpg", "td3"] {
        let mut row = Vec::new();
        for batch in [32usize, 256] {
            let config = AgentConfig { batch, ..AgentConfig::default() };
            let mut agent: Box<dyn Agent> = match name {
                "opgd" => Box::new(Opgd::new(config, Device::Cpu)),
                "ddpg" => Box::new(Ddpg::new(config, Device::Cpu)),
                _ => Box::new(Td3::new(config, Device::Cpu)),
            };
            let mut rng = Rng::new(2);
            let n = if batch == 32 { 300 } else { 100 };
            for _ in 0..10 {
                agent.update(&replay.sample(batch, &mut rng, 0.01, Device::Cpu));
            }
            let t = Instant::now();
            for _ in 0..n {
                let b = replay.sample(batch, &mut rng, 0.01, Device::Cpu);
                black_box(agent.update(&b));
            }
            row.push(n as f64 / t.elapsed().as_secs_f64());
        }
        println!("{:<6} {:>10.0} {:>10.0}", name, row[0], row[1]);
    }

    // The runtime's forward against tch's on the same exported policy.
    let agent = Opgd::new(AgentConfig::default(), Device::Cpu);
    let config = trainer::train::TrainConfig {
        algo: trainer::train::Algo::Opgd,
        track: "bench".into(),
        env: "sim".into(),
        steps: 0,
        seed: 0,
        max_episode_ticks: 0,
        learning_starts: 0,
        checkpoint_every: 1,
        agent: AgentConfig::default(),
        noise: trainer::noise::Noise::default(),
        grad_net: None,
        imitation_steps: 0,
        eval_every: 0,
    };
    let bytes = trainer::train::model_file(&agent, &config, 0, "bench").unwrap();
    let mut weights = vec![0.0; export::weights_needed(&bytes).unwrap()];
    let model = Model::load(&bytes, &mut weights).unwrap();
    let obs = [0.1f32; OBS_DIM];
    let mut scratch = Scratch::default();
    let n = 5000;
    let time = |f: &mut dyn FnMut()| {
        for _ in 0..200 {
            f();
        }
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        t.elapsed().as_secs_f64() / n as f64 * 1e6
    };
    let runtime_us = time(&mut || {
        black_box(model.policy_action(black_box(&obs), &mut scratch));
    });
    let tch_us = time(&mut || {
        black_box(agent.act(black_box(&obs), Device::Cpu));
    });
    println!("\nbatch-1 forward of the same 29-300-600-3 policy:");
    println!("runtime (faer)  {runtime_us:8.1} us");
    println!("tch             {tch_us:8.1} us");
    println!("runtime is {:.1}x faster", tch_us / runtime_us);
}
