//! TD3 (Fujimoto, van Hoof, Meger 2018), the stronger third baseline: twin
//! critics with the minimum in the target, target policy smoothing (clipped
//! Gaussian noise on the target action), and a delayed actor and target
//! update. Everything else (networks, exploration, budget) is shared.

use export::{Algorithm, Network, Role};
use tch::{Device, Tensor};

use crate::{
    agent::{self, Agent, AgentConfig, Critic, Losses, TargetSmoothing},
    nets::{Adam, Mlp},
    replay::Batch,
};

/// The TD3 agent.
#[derive(Debug)]
pub struct Td3 {
    config: AgentConfig,
    actor: Mlp,
    actor_target: Mlp,
    critic: Critic,
    actor_opt: Adam,
    updates: u64,
    last_actor_loss: f64,
    smoothing: TargetSmoothing,
}

impl Td3 {
    /// Fresh networks.
    pub fn new(config: AgentConfig, device: Device) -> Td3 {
        let actor = agent::actor(&config, device);
        Td3 {
            actor_target: actor.copy(),
            critic: Critic::new(&config, config.critics.max(2), device),
            actor_opt: Adam::new(&actor.parameters(), config.lr_actor),
            smoothing: TargetSmoothing::new(config.td3_noise),
            actor,
            config,
            updates: 0,
            last_actor_loss: 0.0,
        }
    }
}

impl Agent for Td3 {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Td3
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
        let next_a = self.smoothing.next_actions(&self.actor_target, &batch.next_obs);
        let critic_loss = self.critic.step(batch, &next_a, c.gamma);
        self.updates += 1;
        if self.updates % c.td3_delay == 0 && self.critic.updates() > c.actor_warmup {
            self.last_actor_loss = agent::actor_step_through(&self.actor, &mut self.actor_opt, self.critic.q(), batch, true);
            self.actor.soft_update_into(&mut self.actor_target, c.tau);
            self.critic.soft_update(c.tau);
        }
        Losses { critic: critic_loss, actor: self.last_actor_loss, ..Losses::default() }
    }

    fn export(&self) -> Vec<Network> {
        vec![agent::policy_network(&self.actor), self.critic.q().to_export(Role::Q)]
    }

    fn named(&self) -> Vec<(String, Tensor)> {
        let mut v = self.actor.named("actor");
        v.extend(self.actor_target.named("actor_target"));
        v.extend(self.actor_opt.named("actor_opt"));
        v.extend(self.critic.named());
        v.push(("td3.updates".into(), Tensor::from_slice(&[self.updates as i64, self.smoothing.rng_state() as i64])));
        v.push(("td3.last_actor_loss".into(), Tensor::from_slice(&[self.last_actor_loss])));
        v
    }

    fn load(&mut self, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
        self.actor.load("actor", saved)?;
        self.actor_target.load("actor_target", saved)?;
        self.actor_opt.load("actor_opt", saved)?;
        self.critic.load(saved)?;
        let t = crate::nets::find(saved, "td3.updates")?;
        self.updates = t.int64_value(&[0]) as u64;
        self.smoothing.set_rng_state(t.int64_value(&[1]) as u64);
        self.last_actor_loss = crate::nets::find(saved, "td3.last_actor_loss")?.double_value(&[0]);
        Ok(())
    }
}
