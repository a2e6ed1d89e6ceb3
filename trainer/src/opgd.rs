//! OPGD, Orthogonal Policy Gradient Descent (Luo, Tong, Liu 2018,
//! arXiv 1811.06151), as shared/DESIGN.md reads its Algorithm 1.
//!
//! Networks: the policy `pi(s)`, the critic `f_Q(s, a)`, and the gradient
//! network `f_grad(s, a)`: R^(S+A) -> R^A, an estimate of dQ/da.
//!
//! Per update, on a minibatch of states:
//! * line 4, the QTable: f_Q at mu +- delta e_i along the action axes
//!   (clipped) around the policy's mu = pi(s), K = 2|A| probes (the
//!   design's Q(s, mu) column is never read, so it is not computed);
//! * line 6, the critic: TD target with target networks, MSE (optionally
//!   with TD3's target policy smoothing, `target_smoothing`);
//! * f_grad is fitted (MSE) to the QTable's central differences
//!   (Q[+i] - Q[-i]) / (a[+i] - a[-i]) at (s, mu): one Adam step in the
//!   paper, or several (`grad_fit_steps`), optionally on the differences
//!   divided by their running RMS (`grad_normalise`, [`GradScale`]);
//! * line 7, the actor: theta_a += eta dpi/dtheta_a . f_grad(s, pi(s)),
//!   with f_grad detached (the chain rule with dQ/da supplied by f_grad);
//!   or, with [`ActorGradient::QTable`], along the QTable's differences
//!   themselves (what f_grad is fitted to: the ablation that tells what
//!   f_grad's approximation costs the actor);
//! * line 5, the orthogonality residual: mean |f_grad(s, mu)|, zero at a
//!   stationary policy except where an action sits on its bound; logged as
//!   OPGD's loss curve (the paper's Figure 2).

use export::{Activation, Algorithm, Network, Role};
use runtime::obs::ACTION_DIM;
use tch::{Device, Tensor};

use crate::{
    agent::{self, ActorGradient, Agent, AgentConfig, Critic, Losses, TargetSmoothing},
    nets::{self, Adam, Mlp},
    replay::Batch,
};

/// The OPGD agent.
#[derive(Debug)]
pub struct Opgd {
    config: AgentConfig,
    actor: Mlp,
    actor_target: Mlp,
    critic: Critic,
    grad: Mlp,
    actor_opt: Adam,
    grad_opt: Adam,
    grad_scale: GradScale,
    smoothing: Option<TargetSmoothing>,
}

/// f_grad's output unit with `grad_normalise`: the running RMS sigma of the
/// QTable's differences. The net learns g / sigma and f_grad is sigma times
/// its output; when sigma moves, the last layer is rescaled so that f_grad
/// itself does not jump (PopArt's output preservation, without the shift:
/// a gradient has no offset to track). Without normalisation sigma is 1.
#[derive(Debug, Default)]
struct GradScale {
    /// Running mean of the differences' squares; 0 until measured.
    mean_square: f64,
}

impl GradScale {
    /// The running mean's rate per update: a time constant of about a
    /// thousand updates, slow against the fit, fast against the hundredfold
    /// growth of the differences over tens of thousands of updates.
    const RATE: f64 = 1e-3;
    /// sigma's floor, so that a flat critic never blows the net's output
    /// weights up by rescaling.
    const FLOOR: f64 = 1e-3;

    fn sigma(&self) -> f64 {
        if self.mean_square > 0.0 {
            self.mean_square.sqrt().max(Self::FLOOR)
        } else {
            1.0
        }
    }

    /// Folds this batch's differences into sigma and rescales `net` so that
    /// sigma times its output stays what it was; returns the new sigma.
    fn observe(&mut self, g: &Tensor, net: &Mlp) -> f64 {
        let before = self.sigma();
        let batch = g.square().mean(tch::Kind::Float).double_value(&[]);
        self.mean_square = if self.mean_square > 0.0 { self.mean_square + Self::RATE * (batch - self.mean_square) } else { batch };
        let after = self.sigma();
        if after != before {
            net.scale_output(before / after);
        }
        after
    }
}

impl Opgd {
    /// Fresh networks.
    pub fn new(config: AgentConfig, device: Device) -> Opgd {
        let actor = agent::actor(&config, device);
        let grad = grad_net(&config, device);
        Opgd {
            actor_target: actor.copy(),
            actor_opt: Adam::new(&actor.parameters(), config.lr_actor),
            critic: Critic::new(&config, config.critics, device),
            grad_opt: Adam::new(&grad.parameters(), config.lr_critic),
            grad_scale: GradScale::default(),
            smoothing: agent::optional_smoothing(&config),
            actor,
            grad,
            config,
        }
    }

    /// Trains f_grad and the actor against a known `q([s, a])` instead of the
    /// critic (the critic is left alone): what the paper's pre-training of
    /// f_grad does, and how the tests check OPGD's machinery. Returns the
    /// losses of the first and the last of `updates` updates.
    pub fn train_on_known_q(&mut self, obs: &Tensor, q: impl Fn(&Tensor) -> Tensor, updates: usize) -> (Losses, Losses) {
        let mut first = None;
        let mut last = Losses::default();
        for _ in 0..updates {
            let a = agent::policy(&self.actor, obs);
            let mu = a.detach();
            let g_target = tch::no_grad(|| {
                let (actions, qv) = q_table(obs, &mu, self.config.opgd_delta, &q);
                Opgd::central_differences(&actions, &qv)
            });
            let grad = self.fit_grad(obs, &mu, &g_target);
            let climbed = self.climb(obs, &a, &mu, &g_target, true);
            // Stationarity measured on the known gradient: f_grad starts at zero.
            last = Losses {
                grad,
                actor: climbed.loss,
                orth_residual: mean_norm(&g_target),
                grad_rel_error: climbed.rel_error,
                critic: 0.0,
            };
            first.get_or_insert(last);
        }
        (first.unwrap_or_default(), last)
    }

    /// f_grad(s, mu) fitted (MSE) to the QTable's differences, in
    /// `grad_fit_steps` Adam steps; returns the loss before the first, in
    /// Q's units (f_grad's error on states it has not yet fitted).
    fn fit_grad(&mut self, obs: &Tensor, mu: &Tensor, g_target: &Tensor) -> f64 {
        let sigma = if self.config.grad_normalise { self.grad_scale.observe(g_target, &self.grad) } else { 1.0 };
        let target = g_target / sigma;
        let sa = agent::state_action(obs, mu);
        let mut first = None;
        for _ in 0..self.config.grad_fit_steps.max(1) {
            let loss = self.grad.forward(&sa).mse_loss(&target, tch::Reduction::Mean);
            self.grad_opt.minimize(&self.grad.parameters(), &loss);
            first.get_or_insert_with(|| loss.double_value(&[]));
        }
        first.unwrap_or_default() * sigma * sigma
    }

    /// The critic's slopes at the policy's actions: the QTable's central
    /// differences at mu = pi(obs), and mu.
    pub fn critic_slopes(&self, obs: &Tensor) -> (Tensor, Tensor) {
        let mu = tch::no_grad(|| agent::policy(&self.actor, obs));
        (self.slopes_at(obs, &mu), mu)
    }

    /// Line 4 and the differences f_grad is fitted to, at actions `mu`.
    fn slopes_at(&self, obs: &Tensor, mu: &Tensor) -> Tensor {
        tch::no_grad(|| {
            let (actions, q) = self.q_table(obs, mu);
            Opgd::central_differences(&actions, &q)
        })
    }

    /// f_grad's relative error against the critic's slopes on `obs`, at
    /// the policy's actions (what `grad_rel_error` measures in training,
    /// here on any states: `trainer grad-fit`).
    pub fn grad_error(&self, obs: &Tensor) -> f64 {
        let (g, mu) = self.critic_slopes(obs);
        relative_error(&self.grad_at(&agent::state_action(obs, &mu)), &g)
    }

    /// One training fit of f_grad to the critic's slopes on `obs` (with
    /// this agent's fit steps and normalisation), the critic and the actor
    /// left alone; returns the loss before it.
    pub fn fit_grad_to_critic(&mut self, obs: &Tensor) -> f64 {
        let (g, mu) = self.critic_slopes(obs);
        self.fit_grad(obs, &mu, &g)
    }

    /// Starts f_grad again from fresh weights (and a fresh optimizer).
    pub fn reset_grad(&mut self) {
        self.grad = grad_net(&self.config, self.grad.device());
        self.grad_opt = Adam::new(&self.grad.parameters(), self.config.lr_critic);
        self.grad_scale = GradScale::default();
    }

    /// f_grad at `[s, a]` rows, in Q's units (what the model file holds).
    pub fn grad_at(&self, sa: &Tensor) -> Tensor {
        tch::no_grad(|| self.f_grad(sa))
    }

    /// f_grad in Q's units: sigma times the net.
    fn f_grad(&self, sa: &Tensor) -> Tensor {
        let g = self.grad.forward(sa);
        if self.config.grad_normalise {
            g * self.grad_scale.sigma()
        } else {
            g
        }
    }

    /// Lines 5 and 7: f_grad at (s, mu), detached, is both the orthogonality
    /// residual and dQ/da for the actor's step (taken when `step`; with
    /// [`ActorGradient::QTable`] the step follows `g_target`, the QTable's
    /// differences, instead).
    /// `a` is the actor's output on `obs` with its graph, `mu` the same
    /// values detached (one actor forward serves the QTable and the step).
    fn climb(&mut self, obs: &Tensor, a: &Tensor, mu: &Tensor, g_target: &Tensor, step: bool) -> Climb {
        let f_grad = tch::no_grad(|| self.f_grad(&agent::state_action(obs, mu)));
        let dq_da = match self.config.actor_gradient {
            ActorGradient::GradNet => &f_grad,
            ActorGradient::QTable => g_target,
        };
        let loss = -(a * dq_da).sum_dim_intlist([1i64].as_slice(), false, tch::Kind::Float).mean(tch::Kind::Float);
        if step {
            self.actor_opt.minimize(&self.actor.parameters(), &loss);
        }
        Climb { loss: loss.double_value(&[]), residual: mean_norm(&f_grad), rel_error: relative_error(&f_grad, g_target) }
    }

    /// f_grad, to start from a pre-trained one (`--grad-net`; sigma is 1
    /// until the first update, so the loaded net is f_grad as it stands).
    pub fn grad_mut(&mut self) -> &mut Mlp {
        &mut self.grad
    }

    /// Line 4 with this agent's critic.
    pub fn q_table(&self, obs: &Tensor, mu: &Tensor) -> (Tensor, Tensor) {
        q_table(obs, mu, self.config.opgd_delta, |sa| self.critic.q().forward(sa))
    }
}

/// A fresh f_grad: `[s, a]` in, dQ/da out, a linear head.
fn grad_net(config: &AgentConfig, device: Device) -> Mlp {
    Mlp::new(&agent::widths(config.critic_obs_dim + ACTION_DIM, &config.hidden, ACTION_DIM), Activation::Identity, device)
}

/// What [`Opgd::climb`] measured.
struct Climb {
    /// The actor's loss, `-mean a . dQ/da`.
    loss: f64,
    /// The orthogonality residual, mean |f_grad(s, mu)|.
    residual: f64,
    /// f_grad's relative error against the QTable's differences.
    rel_error: f64,
}

/// `|approx - exact| / |exact|` over the whole batch (Frobenius norms; 0
/// when `exact` is zero): how far the direction the actor would follow
/// is from the one it approximates, whatever the gradients' scale.
pub fn relative_error(approx: &Tensor, exact: &Tensor) -> f64 {
    // Both sums in one tensor: one read back from the device, not two.
    let sums = Tensor::stack(&[(approx - exact).square().sum(tch::Kind::Float), exact.square().sum(tch::Kind::Float)], 0);
    match Vec::<f32>::try_from(sums.to_device(Device::Cpu)).unwrap_or_default()[..] {
        [error, scale] if scale > 0.0 => (error as f64 / scale as f64).sqrt(),
        _ => 0.0,
    }
}

/// Mean over the batch of each row's Euclidean norm.
fn mean_norm(g: &Tensor) -> f64 {
    g.square().sum_dim_intlist([1i64].as_slice(), false, tch::Kind::Float).sqrt().mean(tch::Kind::Float).double_value(&[])
}

/// Line 4: the QTable of any `q([s, a]) -> [N, 1]`. Returns the probe
/// actions `[B, K, A]` and their values `[B, K]`, K = 2|A|: +e_0, -e_0,
/// +e_1, ... around mu. (The design's QTable also holds Q(s, mu); nothing
/// in the update reads it, so it is not evaluated: a seventh of the
/// QTable's cost, the largest part of an OPGD update at batch 256.)
pub fn q_table(obs: &Tensor, mu: &Tensor, delta: f64, q: impl Fn(&Tensor) -> Tensor) -> (Tensor, Tensor) {
    {
        let b = obs.size()[0];
        let a = ACTION_DIM as i64;
        let eye = Tensor::eye(a, (tch::Kind::Float, obs.device())) * delta;
        let mut probes = Vec::new();
        for i in 0..a {
            let e = eye.get(i).unsqueeze(0);
            probes.push(agent::clamp_actions(&(mu + &e)));
            probes.push(agent::clamp_actions(&(mu - &e)));
        }
        let k = probes.len() as i64;
        let actions = Tensor::stack(&probes, 1); // [B, K, A]
        let states = obs.unsqueeze(1).expand([b, k, obs.size()[1]], false);
        let q = q(&agent::state_action(&states.reshape([b * k, -1]), &actions.reshape([b * k, a]))).view([b, k]);
        (actions, q)
    }
}

impl Opgd {
    /// The QTable's central differences along each axis: `[B, A]`.
    pub fn central_differences(actions: &Tensor, q: &Tensor) -> Tensor {
        let cols: Vec<Tensor> = (0..ACTION_DIM as i64)
            .map(|i| {
                let (plus, minus) = (2 * i, 2 * i + 1);
                let dq = q.select(1, plus) - q.select(1, minus);
                let da = actions.select(1, plus).select(1, i) - actions.select(1, minus).select(1, i);
                // A probe squeezed flat against a bound has no difference.
                dq / da.clamp_min(1e-6)
            })
            .collect();
        Tensor::stack(&cols, 1)
    }
}

impl Agent for Opgd {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Opgd
    }

    fn actor(&self) -> &Mlp {
        &self.actor
    }

    fn actor_optimizer(&mut self) -> &mut Adam {
        &mut self.actor_opt
    }

    fn critic(&self) -> &Mlp {
        self.critic.q()
    }

    fn sync_actor_target(&mut self) {
        self.actor_target = self.actor.copy();
    }

    fn update(&mut self, batch: &Batch) -> Losses {
        let (gamma, tau, warmup) = (self.config.gamma, self.config.tau, self.config.actor_warmup);
        // Line 6: the critic.
        let next_a = agent::next_actions(&mut self.smoothing, &self.actor_target, &batch.next_obs);
        let critic_loss = self.critic.step(batch, &next_a, gamma);

        // Line 4: the QTable at mu = pi(s), and f_grad fitted to it.
        let a = agent::policy(&self.actor, &batch.obs);
        let mu = a.detach();
        let g_target = self.slopes_at(&batch.obs, &mu);
        let grad_loss = self.fit_grad(&batch.obs, &mu, &g_target);

        // Lines 5 and 7: the residual, and the actor along f_grad (detached).
        let climbed = self.climb(&batch.obs, &a, &mu, &g_target, self.critic.updates() > warmup);

        self.actor.soft_update_into(&mut self.actor_target, tau);
        self.critic.soft_update(tau);
        Losses {
            critic: critic_loss,
            actor: climbed.loss,
            grad: grad_loss,
            orth_residual: climbed.residual,
            grad_rel_error: climbed.rel_error,
        }
    }

    fn export(&self) -> Vec<Network> {
        // The model file's f_grad is in Q's units: sigma folded into it.
        let grad = self.grad.copy();
        grad.scale_output(self.grad_scale.sigma());
        vec![agent::policy_network(&self.actor), self.critic.q().to_export(Role::Q), grad.to_export(Role::Grad)]
    }

    fn named(&self) -> Vec<(String, Tensor)> {
        let mut v = self.actor.named("actor");
        v.extend(self.actor_target.named("actor_target"));
        v.extend(self.grad.named("grad"));
        v.extend(self.actor_opt.named("actor_opt"));
        v.extend(self.critic.named());
        v.extend(self.grad_opt.named("grad_opt"));
        v.push(("grad_scale".into(), Tensor::from_slice(&[self.grad_scale.mean_square])));
        v.extend(agent::smoothing_named(&self.smoothing));
        v
    }

    fn load(&mut self, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
        self.actor.load("actor", saved)?;
        self.actor_target.load("actor_target", saved)?;
        self.grad.load("grad", saved)?;
        self.actor_opt.load("actor_opt", saved)?;
        self.critic.load(saved)?;
        self.grad_opt.load("grad_opt", saved)?;
        // Checkpoints from before normalisation have no scale: sigma 1.
        self.grad_scale.mean_square = nets::find(saved, "grad_scale").map_or(0.0, |t| t.double_value(&[0]));
        agent::smoothing_load(&mut self.smoothing, saved)
    }
}
