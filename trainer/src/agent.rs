//! What the three algorithms share: their configuration (the design's
//! defaults, after DDPG-Keras-Torcs), the networks every one of them has,
//! and the interface the training loop drives.

use export::{Activation, Algorithm, Network, Role};
use runtime::obs::{ACTION_DIM, ACTION_HIGH, ACTION_LOW, OBS_DIM};
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

use crate::{
    nets::{Adam, Mlp},
    replay::Batch,
};

/// Hyperparameters shared by OPGD, DDPG and TD3; a fair comparison changes
/// only the actor's gradient path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentConfig {
    /// Hidden widths of every network (DDPG-Keras-Torcs: 300, 600).
    pub hidden: Vec<i64>,
    /// Discount (0.99).
    pub gamma: f64,
    /// Soft target update rate (0.001).
    pub tau: f64,
    /// Actor learning rate (1e-4).
    pub lr_actor: f64,
    /// Critic (and f^grad) learning rate (1e-3).
    pub lr_critic: f64,
    /// Minibatch size (32).
    pub batch: usize,
    /// Replay capacity (100,000).
    pub buffer: usize,
    /// Rewards are multiplied by this inside the TD target: the design's
    /// reward reaches about 300 per tick, which saturates an untuned critic.
    pub reward_scale: f32,
    /// OPGD: probe distance delta along each action axis (QTable).
    pub opgd_delta: f64,
    /// TD3: target policy smoothing noise and its clip (Fujimoto: 0.2, 0.5).
    pub td3_noise: [f64; 2],
    /// TD3: actor and target update every this many critic updates (2).
    pub td3_delay: u64,
    /// Critic updates before the actor's first (0 in the papers). After an
    /// imitation warm start the critic must learn the teacher's values
    /// before its gradient may move the actor, or it wrecks the start.
    #[serde(default)]
    pub actor_warmup: i64,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            hidden: vec![300, 600],
            gamma: 0.99,
            tau: 0.001,
            lr_actor: 1e-4,
            lr_critic: 1e-3,
            batch: 32,
            buffer: 100_000,
            reward_scale: 0.01,
            opgd_delta: 0.05,
            td3_noise: [0.2, 0.5],
            td3_delay: 2,
            actor_warmup: 0,
        }
    }
}

/// Losses of one update, under the metric names of `metrics.csv`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Losses {
    /// `losses/critic`: TD error (MSE).
    pub critic: f64,
    /// `losses/actor`: the actor's objective (DDPG, TD3: -Q; OPGD: -a.g).
    pub actor: f64,
    /// `losses/grad`: OPGD's f^grad fit to the QTable differences.
    pub grad: f64,
    /// `losses/orth_residual`: OPGD's orthogonality residual |f^grad(s, mu)|.
    pub orth_residual: f64,
}

/// An algorithm as the training loop sees it.
pub trait Agent {
    /// Which algorithm (for the model file and the metrics).
    fn algorithm(&self) -> Algorithm;
    /// The policy network.
    fn actor(&self) -> &Mlp;
    /// The critic `Q(s, a)` (TD3: the first of its two).
    fn critic(&self) -> &Mlp;
    /// One gradient update on a minibatch.
    fn update(&mut self, batch: &Batch) -> Losses;
    /// The networks the model file holds (policy first).
    fn export(&self) -> Vec<Network>;
    /// Every tensor a checkpoint needs to resume exactly.
    fn named(&self) -> Vec<(String, Tensor)>;
    /// Restores [`Agent::named`].
    fn load(&mut self, saved: &[(String, Tensor)]) -> anyhow::Result<()>;
    /// Copies the actor into its target (after imitation changed the actor).
    fn sync_actor_target(&mut self);

    /// The policy's action for one observation (no noise).
    fn act(&self, obs: &[f32; OBS_DIM], device: Device) -> [f32; ACTION_DIM] {
        let v = self.actor().forward_one(obs, device);
        [v[0], v[1], v[2]]
    }
}

/// Widths of a network from `inputs` through the hidden layers to `outputs`.
pub fn widths(inputs: usize, hidden: &[i64], outputs: usize) -> Vec<i64> {
    let mut w = vec![inputs as i64];
    w.extend_from_slice(hidden);
    w.push(outputs as i64);
    w
}

/// The actor `pi(s)`: tanh steer, sigmoid accel and brake.
pub fn actor(config: &AgentConfig, device: Device) -> Mlp {
    Mlp::new(&widths(OBS_DIM, &config.hidden, ACTION_DIM), Activation::SteerPedals, device)
}

/// A critic `Q(s, a)` on the concatenated state and action. (DDPG-Keras-Torcs
/// sums a state branch and an action branch; a plain MLP on the
/// concatenation has the same capacity and is what the model file stores.)
pub fn critic(config: &AgentConfig, device: Device) -> Mlp {
    Mlp::new(&widths(OBS_DIM + ACTION_DIM, &config.hidden, 1), Activation::Identity, device)
}

/// `[s, a]` along the feature axis.
pub fn state_action(s: &Tensor, a: &Tensor) -> Tensor {
    Tensor::cat(&[s, a], 1)
}

/// Clamps a batch of actions to the action bounds.
pub fn clamp_actions(a: &Tensor) -> Tensor {
    let lo = Tensor::from_slice(&ACTION_LOW).to_device(a.device()).to_kind(Kind::Float);
    let hi = Tensor::from_slice(&ACTION_HIGH).to_device(a.device()).to_kind(Kind::Float);
    a.maximum(&lo).minimum(&hi)
}

/// The TD target `r + gamma (1 - terminated) Q'(s', pi'(s'))`.
pub fn td_target(batch: &Batch, gamma: f64, next_q: &Tensor) -> Tensor {
    &batch.reward + (1.0 - &batch.terminated) * gamma * next_q
}

/// The critic step OPGD and DDPG share (design line 6): MSE of `Q(s, a)`
/// against the TD target of the target networks. Returns the loss.
pub fn critic_step(critic: &Mlp, opt: &mut Adam, critic_target: &Mlp, actor_target: &Mlp, batch: &Batch, gamma: f64) -> f64 {
    let target = tch::no_grad(|| {
        let next_a = actor_target.forward(&batch.next_obs);
        let next_q = critic_target.forward(&state_action(&batch.next_obs, &next_a));
        td_target(batch, gamma, &next_q)
    });
    let q = critic.forward(&state_action(&batch.obs, &batch.action));
    let loss = q.mse_loss(&target, tch::Reduction::Mean);
    opt.minimize(&critic.parameters(), &loss);
    loss.double_value(&[])
}

/// The deterministic policy gradient step DDPG and TD3 share: the actor
/// climbs `Q(s, pi(s))` of `critic` (frozen: only dQ/da flows back). Steps
/// only when `step`; returns the actor's loss, `-mean Q`.
pub fn actor_step_through(actor: &Mlp, opt: &mut Adam, critic: &Mlp, batch: &Batch, step: bool) -> f64 {
    let loss = critic.frozen(|| {
        let a = actor.forward(&batch.obs);
        let loss = -critic.forward(&state_action(&batch.obs, &a)).mean(Kind::Float);
        if step {
            opt.minimize(&actor.parameters(), &loss);
        }
        loss
    });
    loss.double_value(&[])
}

/// Common export: the policy, then whatever else the agent learned.
pub fn policy_network(actor: &Mlp) -> Network {
    actor.to_export(Role::Policy)
}
