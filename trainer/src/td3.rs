//! TD3 (Fujimoto, van Hoof, Meger 2018), the stronger third baseline: twin
//! critics with the minimum in the target, target policy smoothing (clipped
//! Gaussian noise on the target action), and a delayed actor and target
//! update. Everything else (networks, exploration, budget) is shared.

use export::{Algorithm, Network, Role};
use tch::{Device, Tensor};

use sim::rng::Rng;

use crate::{
    agent::{self, Agent, AgentConfig, Critic, Losses},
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
    /// Target smoothing noise comes from this (not torch's generator), so a
    /// checkpoint holds its state and resuming repeats the same noise.
    rng: Rng,
}

impl Td3 {
    /// Fresh networks.
    pub fn new(config: AgentConfig, device: Device) -> Td3 {
        let actor = agent::actor(&config, device);
        Td3 {
            actor_target: actor.copy(),
            critic: Critic::new(&config, config.critics.max(2), device),
            actor_opt: Adam::new(&actor.parameters(), config.lr_actor),
            actor,
            config,
            updates: 0,
            last_actor_loss: 0.0,
            rng: Rng::new(0x7D3),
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
        let [noise, clip] = c.td3_noise;
        let shape = batch.action.size();
        let normals: Vec<f32> = (0..shape[0] * shape[1]).map(|_| self.rng.gauss(0.0, 1.0) as f32).collect();
        let normals = Tensor::from_slice(&normals).view([shape[0], shape[1]]).to_device(batch.action.device());
        // Target policy smoothing: clipped noise on the target action.
        let next_a = tch::no_grad(|| {
            let smoothing = (normals * noise).clamp(-clip, clip);
            agent::clamp_actions(&(self.actor_target.forward(&batch.next_obs) + smoothing))
        });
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
        v.push(("td3.updates".into(), Tensor::from_slice(&[self.updates as i64, self.rng.state() as i64])));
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
        self.rng = Rng::from_state(t.int64_value(&[1]) as u64);
        self.last_actor_loss = crate::nets::find(saved, "td3.last_actor_loss")?.double_value(&[0]);
        Ok(())
    }
}
