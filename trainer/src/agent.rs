//! What the three algorithms share: their configuration (the design's
//! defaults, after DDPG-Keras-Torcs), the networks every one of them has,
//! and the interface the training loop drives.

use export::{Activation, Algorithm, Network, Role};
use runtime::obs::{ACTION_DIM, ACTION_HIGH, ACTION_LOW, OBS_DIM};

use crate::env::Obs;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

use sim::rng::Rng;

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
    /// DDPG and OPGD: TD3's target policy smoothing (`td3_noise`) in the
    /// critic's TD target too (TD3 always has it).
    #[serde(default)]
    pub target_smoothing: bool,
    /// DDPG: the actor and the target networks update every this many
    /// critic updates (1: every update; TD3 always waits `td3_delay`).
    #[serde(default = "one_u64")]
    pub policy_delay: u64,
    /// Critic updates before the actor's first (0 in the papers). After an
    /// imitation warm start the critic must learn the teacher's values
    /// before its gradient may move the actor, or it wrecks the start.
    #[serde(default)]
    pub actor_warmup: i64,
    /// Critics in the shared critic: 1 (DDPG-Keras-Torcs), or 2 with the
    /// minimum of their targets in the TD target (clipped double Q,
    /// Fujimoto et al.), against the overestimation measured with one
    /// (README, "Learning from scratch"). TD3 always has 2.
    #[serde(default = "one")]
    pub critics: usize,
    /// With several critics, how far the TD target leans to their minimum:
    /// the targets' mean less this times half their spread (max - min).
    /// 1 is the minimum itself for two critics (clipped double Q, exactly:
    /// the minimum is taken then); 0 is their mean. Less than 1 charges
    /// states where the critics disagree (fast corners, rare crashes)
    /// less (runs before it existed: 1).
    #[serde(default = "full_pessimism")]
    pub pessimism: f64,
    /// The critics' hidden layers are layer-normed (no gain or bias of
    /// their own: [`crate::nets::Mlp::layer_normed`]), which bounds what an
    /// input the data has seen little of can do to Q (Ball et al. 2023 on
    /// layer-normed critics). The model file then holds the policy alone:
    /// the runtime has no layer norm (runs before it existed: off).
    #[serde(default)]
    pub critic_layer_norm: bool,
    /// Initial bias of the actor's brake output (before its sigmoid). 0
    /// starts a fresh policy at brake 0.5 against accel 0.5, a car that
    /// never leaves the grid; -3 starts it at brake 0.05.
    #[serde(default)]
    pub brake_bias: f64,
    /// OPGD: what the actor's step follows (f^grad, the paper's line 7).
    #[serde(default)]
    pub actor_gradient: ActorGradient,
    /// OPGD: Adam steps f^grad takes on each update's QTable (1, the
    /// paper's one fit per update).
    #[serde(default = "one")]
    pub grad_fit_steps: usize,
    /// OPGD: f^grad learns the QTable's differences divided by their
    /// running RMS, its last layer rescaled whenever that scale moves (the
    /// outputs preserved, PopArt's scale half): the differences grow about
    /// a hundredfold over a run, which an unnormalised net chases with a
    /// fixed step size.
    #[serde(default)]
    pub grad_normalise: bool,
    /// The observation's width, the networks' state input (ObsSpec v1:
    /// 29); not saved: the training config's `obs_spec` sets it.
    #[serde(skip, default = "v1_obs_dim")]
    pub obs_dim: usize,
    /// The critic's (and f^grad's) state input: `obs_dim`, or wider when
    /// the critic also reads what the policy does not (the training
    /// config's `critic_sees_road`); the policy reads the first `obs_dim`
    /// of its floats. Not saved either.
    #[serde(skip, default = "v1_obs_dim")]
    pub critic_obs_dim: usize,
}

fn v1_obs_dim() -> usize {
    OBS_DIM
}

/// The dQ/da an OPGD actor step follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum ActorGradient {
    /// f^grad(s, pi(s)), fitted to the QTable (the paper's Algorithm 1).
    #[default]
    GradNet,
    /// The QTable's central differences of this update themselves, which
    /// f^grad is fitted to (an ablation: f^grad still learns, for the
    /// residual and the runtime's refinement, but the actor does not
    /// follow its approximation).
    #[value(name = "qtable")]
    QTable,
}

fn one() -> usize {
    1
}

fn one_u64() -> u64 {
    1
}

fn full_pessimism() -> f64 {
    1.0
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
            target_smoothing: false,
            policy_delay: 1,
            actor_warmup: 0,
            critics: 1,
            pessimism: 1.0,
            critic_layer_norm: false,
            brake_bias: 0.0,
            actor_gradient: ActorGradient::GradNet,
            grad_fit_steps: 1,
            grad_normalise: false,
            obs_dim: OBS_DIM,
            critic_obs_dim: OBS_DIM,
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
    /// `opgd/grad_rel_error`: OPGD's f^grad against the QTable differences
    /// it was just fitted to, |f^grad - g| / |g| over the batch: how far the
    /// actor's direction is from the critic's (the loss alone grows with Q).
    pub grad_rel_error: f64,
}

/// An algorithm as the training loop sees it.
pub trait Agent {
    /// Which algorithm (for the model file and the metrics).
    fn algorithm(&self) -> Algorithm;
    /// The policy network.
    fn actor(&self) -> &Mlp;
    /// The critic `Q(s, a)` (TD3: the first of its two).
    fn critic(&self) -> &Mlp;
    /// The actor's optimizer (the training loop schedules its rate).
    fn actor_optimizer(&mut self) -> &mut Adam;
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
    fn act(&self, obs: &Obs, device: Device) -> [f32; ACTION_DIM] {
        let v = self.actor().forward_one(&obs[..self.actor().inputs()], device);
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

/// The actor `pi(s)`: tanh steer, sigmoid accel and brake; the brake's
/// output starts at `config.brake_bias`.
pub fn actor(config: &AgentConfig, device: Device) -> Mlp {
    let actor = Mlp::new(&widths(config.obs_dim, &config.hidden, ACTION_DIM), Activation::SteerPedals, device);
    if config.brake_bias != 0.0 {
        actor.set_output_bias(2, config.brake_bias);
    }
    actor
}

/// The actor's actions on a batch of states that may be wider than what it
/// reads (a critic that sees more: `AgentConfig::critic_obs_dim`): the
/// policy reads the first `actor.inputs()` features.
pub fn policy(actor: &Mlp, obs: &Tensor) -> Tensor {
    let inputs = actor.inputs() as i64;
    if obs.size()[1] == inputs {
        actor.forward(obs)
    } else {
        actor.forward(&obs.narrow(1, 0, inputs))
    }
}

/// A critic `Q(s, a)` on the concatenated state and action. (DDPG-Keras-Torcs
/// sums a state branch and an action branch; a plain MLP on the
/// concatenation has the same capacity and is what the model file stores.)
pub fn critic(config: &AgentConfig, device: Device) -> Mlp {
    Mlp::new(&widths(config.critic_obs_dim + ACTION_DIM, &config.hidden, 1), Activation::Identity, device)
        .layer_normed(config.critic_layer_norm)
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

/// Target policy smoothing (Fujimoto et al.): clipped Gaussian noise on the
/// target actor's next actions in the TD target, so that the critic is
/// fitted over a neighbourhood of the target policy's action instead of at
/// one point, and the slope the actor climbs is that of a smoother critic.
#[derive(Debug)]
pub struct TargetSmoothing {
    noise: f64,
    clip: f64,
    /// The noise comes from this (not torch's generator), so a checkpoint
    /// holds its state and resuming repeats the same noise.
    rng: Rng,
}

impl TargetSmoothing {
    /// Noise of spread `noise` clipped to `+-clip`, per action component.
    pub fn new([noise, clip]: [f64; 2]) -> TargetSmoothing {
        TargetSmoothing { noise, clip, rng: Rng::new(0x7D3) }
    }

    /// The target actor's actions at `next_obs`, smoothed, within bounds.
    pub fn next_actions(&mut self, actor_target: &Mlp, next_obs: &Tensor) -> Tensor {
        tch::no_grad(|| {
            let a = policy(actor_target, next_obs);
            let shape = a.size();
            let normals: Vec<f32> = (0..shape[0] * shape[1]).map(|_| self.rng.gauss(0.0, 1.0) as f32).collect();
            let normals = Tensor::from_slice(&normals).view([shape[0], shape[1]]).to_device(a.device());
            clamp_actions(&(a + (normals * self.noise).clamp(-self.clip, self.clip)))
        })
    }

    /// The noise generator's state, for a checkpoint.
    pub fn rng_state(&self) -> u64 {
        self.rng.state()
    }

    /// Restores [`TargetSmoothing::rng_state`].
    pub fn set_rng_state(&mut self, state: u64) {
        self.rng = Rng::from_state(state);
    }
}

/// The next actions of DDPG's and OPGD's TD target: the target actor's,
/// smoothed when the configuration asks for it.
pub fn next_actions(smoothing: &mut Option<TargetSmoothing>, actor_target: &Mlp, next_obs: &Tensor) -> Tensor {
    match smoothing {
        Some(s) => s.next_actions(actor_target, next_obs),
        None => tch::no_grad(|| policy(actor_target, next_obs)),
    }
}

/// [`TargetSmoothing`] when `config` asks DDPG or OPGD for it.
pub fn optional_smoothing(config: &AgentConfig) -> Option<TargetSmoothing> {
    config.target_smoothing.then(|| TargetSmoothing::new(config.td3_noise))
}

/// The checkpoint tensor of an optional smoothing's generator (none without).
pub fn smoothing_named(smoothing: &Option<TargetSmoothing>) -> Vec<(String, Tensor)> {
    smoothing.iter().map(|s| (SMOOTHING_STATE.to_string(), Tensor::from_slice(&[s.rng_state() as i64]))).collect()
}

/// Restores [`smoothing_named`].
pub fn smoothing_load(smoothing: &mut Option<TargetSmoothing>, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
    if let Some(s) = smoothing {
        s.set_rng_state(crate::nets::find(saved, SMOOTHING_STATE)?.int64_value(&[0]) as u64);
    }
    Ok(())
}

const SMOOTHING_STATE: &str = "target_smoothing.rng";

/// The critic every algorithm shares (design line 6): one Q network or
/// several, each with its target network and optimizer, all regressed on
/// one TD target that takes the minimum over the target networks (or leans
/// less far to it: [`AgentConfig::pessimism`]). The first network is the
/// one the actor, OPGD's QTable and the model file use.
#[derive(Debug)]
pub struct Critic {
    nets: Vec<Mlp>,
    targets: Vec<Mlp>,
    opts: Vec<Adam>,
    pessimism: f64,
}

impl Critic {
    /// `count` fresh Q networks (at least one).
    pub fn new(config: &AgentConfig, count: usize, device: Device) -> Critic {
        let nets: Vec<Mlp> = (0..count.max(1)).map(|_| critic(config, device)).collect();
        Critic {
            targets: nets.iter().map(Mlp::copy).collect(),
            opts: nets.iter().map(|n| Adam::new(&n.parameters(), config.lr_critic)).collect(),
            nets,
            pessimism: config.pessimism,
        }
    }

    /// The first Q network.
    pub fn q(&self) -> &Mlp {
        &self.nets[0]
    }

    /// Updates taken.
    pub fn updates(&self) -> i64 {
        self.opts[0].t
    }

    /// One step of every network on the TD target, the next actions
    /// `next_a` (from the target actor) given. Returns the mean MSE.
    pub fn step(&mut self, batch: &Batch, next_a: &Tensor, gamma: f64) -> f64 {
        let target = tch::no_grad(|| {
            let sa = state_action(&batch.next_obs, next_a);
            let next_q: Vec<Tensor> = self.targets.iter().map(|t| t.forward(&sa)).collect();
            td_target(batch, gamma, &lean_to_minimum(&next_q, self.pessimism))
        });
        let sa = state_action(&batch.obs, &batch.action);
        let mut total = 0.0;
        for (net, opt) in self.nets.iter().zip(&mut self.opts) {
            let loss = net.forward(&sa).mse_loss(&target, tch::Reduction::Mean);
            opt.minimize(&net.parameters(), &loss);
            total += loss.double_value(&[]);
        }
        total / self.nets.len() as f64
    }

    /// Soft update of every target network.
    pub fn soft_update(&mut self, tau: f64) {
        for (net, target) in self.nets.iter().zip(&mut self.targets) {
            net.soft_update_into(target, tau);
        }
    }

    /// Named tensors for a checkpoint (network 0 as `critic`, then `critic1`, ...).
    pub fn named(&self) -> Vec<(String, Tensor)> {
        let mut v = Vec::new();
        for (i, ((net, target), opt)) in self.nets.iter().zip(&self.targets).zip(&self.opts).enumerate() {
            let name = Critic::name(i);
            v.extend(net.named(&name));
            v.extend(target.named(&format!("{name}_target")));
            v.extend(opt.named(&format!("{name}_opt")));
        }
        v
    }

    /// Restores [`Critic::named`].
    pub fn load(&mut self, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
        for (i, ((net, target), opt)) in self.nets.iter_mut().zip(&mut self.targets).zip(&mut self.opts).enumerate() {
            let name = Critic::name(i);
            net.load(&name, saved)?;
            target.load(&format!("{name}_target"), saved)?;
            opt.load(&format!("{name}_opt"), saved)?;
        }
        Ok(())
    }

    fn name(i: usize) -> String {
        if i == 0 {
            "critic".into()
        } else {
            format!("critic{i}")
        }
    }
}

/// The critics' targets `qs` (one at least) leant `pessimism` of the way
/// from their mean to their minimum, by half their spread; at 1 (and for a
/// lone critic) the minimum itself.
fn lean_to_minimum(qs: &[Tensor], pessimism: f64) -> Tensor {
    let min = qs.iter().skip(1).fold(qs[0].shallow_clone(), |m, q| m.minimum(q));
    if qs.len() == 1 || pessimism == 1.0 {
        return min;
    }
    let max = qs.iter().skip(1).fold(qs[0].shallow_clone(), |m, q| m.maximum(q));
    let mean = qs.iter().skip(1).fold(qs[0].shallow_clone(), |s, q| s + q) / qs.len() as f64;
    mean - (max - min) * (0.5 * pessimism)
}

/// The deterministic policy gradient step DDPG and TD3 share: the actor
/// climbs `Q(s, pi(s))` of `critic` (frozen: only dQ/da flows back). Steps
/// only when `step`; returns the actor's loss, `-mean Q`.
pub fn actor_step_through(actor: &Mlp, opt: &mut Adam, critic: &Mlp, batch: &Batch, step: bool) -> f64 {
    let loss = critic.frozen(|| {
        let a = policy(actor, &batch.obs);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn values(t: &Tensor) -> Vec<f32> {
        Vec::<f32>::try_from(t.flatten(0, -1)).expect("a float tensor")
    }

    #[test]
    fn the_target_leans_from_the_critics_mean_to_their_minimum() {
        let q1 = Tensor::from_slice(&[1.0f32, 4.0, -2.0]);
        let q2 = Tensor::from_slice(&[3.0f32, 0.0, -2.0]);
        let qs = [q1, q2];
        assert_eq!(values(&lean_to_minimum(&qs, 1.0)), [1.0, 0.0, -2.0], "1: clipped double Q");
        assert_eq!(values(&lean_to_minimum(&qs, 0.0)), [2.0, 2.0, -2.0], "0: the mean");
        assert_eq!(values(&lean_to_minimum(&qs, 0.5)), [1.5, 1.0, -2.0], "halfway");
        assert_eq!(values(&lean_to_minimum(&qs[..1], 0.0)), [1.0, 4.0, -2.0], "a lone critic is its own target");
    }

    #[test]
    fn a_run_saved_before_the_pessimism_setting_resumes_with_the_minimum() {
        let mut saved = serde_json::to_value(AgentConfig { pessimism: 0.25, ..AgentConfig::default() }).expect("serialises");
        saved.as_object_mut().expect("an object").remove("pessimism");
        let loaded: AgentConfig = serde_json::from_value(saved).expect("an old config loads");
        assert_eq!(loaded.pessimism, 1.0);
    }
}
