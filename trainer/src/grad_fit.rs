//! `trainer grad-fit`: can f_grad follow the critic at all? From a finished
//! OPGD run's checkpoint (critic, actor, f_grad, replay buffer), with the
//! critic and the actor held fixed, it measures f_grad's relative error
//! against the QTable's differences at (s, pi(s)) on states it was last
//! fitted to and on states held out, then goes on fitting f_grad (the
//! run's own and a fresh one) on the rest of the buffer and measures the
//! held-out error again. An error that falls with more fitting on a fixed
//! critic means training's one fit per update lags the critic; one that
//! stays means f_grad cannot generalise the critic's slopes across states.

use std::path::Path;

use anyhow::{ensure, Result};
use sim::rng::Rng;
use tch::{Device, Tensor};

use crate::{
    agent::{self, Agent},
    nets::Mlp,
    opgd::{q_table, relative_error, Opgd},
    replay::Replay,
    train::{read_checkpoint, Algo, SavedRun},
};

/// What `trainer grad-fit` measures.
#[derive(Clone, Debug, PartialEq)]
pub struct GradFitReport {
    /// Steps the run had trained.
    pub run_steps: u64,
    /// States per measurement.
    pub states: usize,
    /// f_grad's error on the newest transitions' states (the last policy's).
    pub newest: f64,
    /// Its error on states held out of the fits below.
    pub held_out: f64,
    /// The QTable's differences at half the probe distance against those
    /// at the run's, on the held-out states: how much the critic's slope
    /// changes within one probe step (a rough critic has slopes no smooth
    /// f_grad matches).
    pub half_delta: f64,
    /// The critic's exact dQ/da at (s, pi(s)) (autograd: the direction
    /// DDPG's actor follows) against the QTable's differences, held out:
    /// how close a perfect f_grad could come to the critic's true slope.
    pub exact_slope: f64,
    /// `(fit steps, held-out error)` of the run's f_grad fitted further.
    pub continued: Vec<(usize, f64)>,
    /// The same for a freshly initialised f_grad.
    pub fresh: Vec<(usize, f64)>,
}

/// Held-out states come in whole blocks of up to this many consecutive
/// transitions (one in five blocks), so that the neighbours of a held-out
/// state (a tick apart, nearly the same state) are not fitted instead.
const BLOCK: usize = 1000;

/// Runs the measurement: `steps` fit steps at batch `batch`, measured
/// `checkpoints` times along the way, on `states` held-out states.
pub fn measure(run: &Path, steps: usize, batch: usize, states: usize, checkpoints: usize) -> Result<GradFitReport> {
    let SavedRun { named, steps: run_steps, config } = read_checkpoint(run, Device::Cpu)?;
    ensure!(config.algo == Algo::Opgd, "{} is a {:?} run; only OPGD has an f_grad", run.display(), config.algo);
    let replay = Replay::load(&named)?;
    ensure!(replay.len() >= 100, "{}: the replay buffer holds {} transitions, too few to hold states out", run.display(), replay.len());
    // At least 50 blocks, so that the held-out fifth spans the buffer.
    let block = (replay.len() / 50).min(BLOCK);
    let mut agent = Opgd::new(config.agent.clone(), Device::Cpu);
    agent.load(&named)?;

    let held_out_slot = |i: usize| (i / block) % 5 == 4;
    let (held, fit): (Vec<usize>, Vec<usize>) = (0..replay.len()).partition(|&i| held_out_slot(i));
    let mut rng = Rng::new(config.seed ^ 0x6AD);
    let pick = |from: &[usize], n: usize, rng: &mut Rng| -> Vec<usize> { (0..n).map(|_| from[rng.below(from.len())]).collect() };
    let held_states = replay.states(&pick(&held, states, &mut rng), Device::Cpu);
    let newest: Vec<usize> = (1..=states.min(replay.len())).map(|k| (replay.next_slot() + replay.len() - k) % replay.len()).collect();
    let newest = agent.grad_error(&replay.states(&newest, Device::Cpu));
    // The critic and the actor stay fixed: the held-out slopes are measured once.
    let (g, mu) = agent.critic_slopes(&held_states);
    let held_sa = agent::state_action(&held_states, &mu);
    let held_error = |agent: &Opgd| relative_error(&agent.grad_at(&held_sa), &g);
    let held_out = held_error(&agent);
    let half_delta = {
        let (actions, q) = tch::no_grad(|| q_table(&held_states, &mu, config.agent.opgd_delta / 2.0, |sa| agent.critic().forward(sa)));
        relative_error(&Opgd::central_differences(&actions, &q), &g)
    };
    let exact_slope = relative_error(&exact_slopes(agent.critic(), &held_states, &mu), &g);

    let every = (steps / checkpoints.max(1)).max(1);
    let curve = |agent: &mut Opgd, rng: &mut Rng| -> Vec<(usize, f64)> {
        let mut out = vec![(0, held_error(agent))];
        for step in 1..=steps {
            agent.fit_grad_to_critic(&replay.states(&pick(&fit, batch, rng), Device::Cpu));
            if step % every == 0 || step == steps {
                out.push((step, held_error(agent)));
            }
        }
        out
    };
    let continued = curve(&mut agent, &mut rng);
    agent.reset_grad();
    let fresh = curve(&mut agent, &mut rng);
    Ok(GradFitReport { run_steps, states, newest, held_out, half_delta, exact_slope, continued, fresh })
}

/// dQ/da of `critic` at `(obs, actions)` by autograd, detached.
fn exact_slopes(critic: &Mlp, obs: &Tensor, actions: &Tensor) -> Tensor {
    let a = actions.detach().set_requires_grad(true);
    let q = critic.forward(&agent::state_action(obs, &a)).sum(tch::Kind::Float);
    // Rows are independent, so the gradient of the sum is each row's dQ/da.
    Tensor::run_backward(&[q], &[&a], false, false).remove(0)
}

impl GradFitReport {
    /// The report as a Markdown table.
    pub fn to_markdown(&self, run: &Path) -> String {
        let mut s = format!(
            "f_grad against the critic's QTable differences at (s, pi(s)), |f_grad - g| / |g| over {} states, {} after {} steps; critic and actor fixed\n\n",
            self.states,
            run.display(),
            self.run_steps
        );
        s += &format!("| states | relative error |\n|---|---|\n| newest transitions (the last policy's states) | {:.3} |\n| held out (never fitted below) | {:.3} |\n| the QTable at delta / 2 against delta (held out) | {:.3} |\n| the critic's exact dQ/da against the QTable (held out) | {:.3} |\n\n", self.newest, self.held_out, self.half_delta, self.exact_slope);
        s += "| fit steps on the rest of the buffer | run's f_grad, held-out error | fresh f_grad, held-out error |\n|---|---|---|\n";
        for ((k, c), (_, f)) in self.continued.iter().zip(&self.fresh) {
            s += &format!("| {k} | {c:.3} | {f:.3} |\n");
        }
        s
    }
}
