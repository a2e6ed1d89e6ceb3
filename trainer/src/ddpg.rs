//! DDPG (Lillicrap et al. 2015), the paper's actor-critic baseline, with
//! DDPG-Keras-Torcs's settings (`AgentConfig::default`). That repository has
//! two known bugs, both fixed here: its critic has 3 outputs (here 1), and
//! its target networks start from the actions rather than from copies of
//! the online networks (here `Mlp::copy`).
//!
//! Per update: critic on the TD target with target networks (optionally
//! with TD3's target policy smoothing, `target_smoothing`); actor along
//! dQ/da of the critic itself (`-Q(s, pi(s))`); soft target updates (both
//! every `policy_delay` critic updates, 1 by default).

use export::{Algorithm, Network, Role};
use tch::{Device, Tensor};

use crate::{
    agent::{self, Agent, AgentConfig, Critic, Losses, TargetSmoothing},
    nets::{Adam, Mlp},
    replay::Batch,
};

/// The DDPG agent.
#[derive(Debug)]
pub struct Ddpg {
    config: AgentConfig,
    actor: Mlp,
    actor_target: Mlp,
    critic: Critic,
    actor_opt: Adam,
    smoothing: Option<TargetSmoothing>,
}

impl Ddpg {
    /// Fresh networks.
    pub fn new(config: AgentConfig, device: Device) -> Ddpg {
        let actor = agent::actor(&config, device);
        Ddpg {
            actor_target: actor.copy(),
            critic: Critic::new(&config, config.critics, device),
            actor_opt: Adam::new(&actor.parameters(), config.lr_actor),
            smoothing: agent::optional_smoothing(&config),
            actor,
            config,
        }
    }
}

impl Agent for Ddpg {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Ddpg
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
        let c = &self.config;
        let next_a = agent::next_actions(&mut self.smoothing, &self.actor_target, &batch.next_obs);
        let critic_loss = self.critic.step(batch, &next_a, c.gamma);
        // The critic's update count is in the checkpoint, so a resumed run
        // keeps the same phase of the delay.
        let turn = self.critic.updates() % c.policy_delay.max(1) as i64 == 0;
        let step = turn && self.critic.updates() > c.actor_warmup;
        let actor_loss = agent::actor_step_through(&self.actor, &mut self.actor_opt, self.critic.q(), batch, step);
        if turn {
            self.actor.soft_update_into(&mut self.actor_target, c.tau);
            self.critic.soft_update(c.tau);
        }
        Losses { critic: critic_loss, actor: actor_loss, ..Losses::default() }
    }

    fn export(&self) -> Vec<Network> {
        vec![agent::policy_network(&self.actor), self.critic.q().to_export(Role::Q)]
    }

    fn named(&self) -> Vec<(String, Tensor)> {
        let mut v = self.actor.named("actor");
        v.extend(self.actor_target.named("actor_target"));
        v.extend(self.actor_opt.named("actor_opt"));
        v.extend(self.critic.named());
        v.extend(agent::smoothing_named(&self.smoothing));
        v
    }

    fn load(&mut self, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
        self.actor.load("actor", saved)?;
        self.actor_target.load("actor_target", saved)?;
        self.actor_opt.load("actor_opt", saved)?;
        self.critic.load(saved)?;
        agent::smoothing_load(&mut self.smoothing, saved)
    }
}
