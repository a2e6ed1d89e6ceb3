//! TD3 (Fujimoto, van Hoof, Meger 2018), the stronger third baseline: twin
//! critics with the minimum in the target, target policy smoothing (clipped
//! Gaussian noise on the target action), and a delayed actor and target
//! update. Everything else (networks, exploration, budget) is shared.

use export::{Algorithm, Network, Role};
use tch::{Device, Tensor};

use sim::rng::Rng;

use crate::{
    agent::{self, Agent, AgentConfig, Losses},
    nets::{Adam, Mlp},
    replay::Batch,
};

/// The TD3 agent.
#[derive(Debug)]
pub struct Td3 {
    config: AgentConfig,
    actor: Mlp,
    actor_target: Mlp,
    critics: [Mlp; 2],
    critic_targets: [Mlp; 2],
    actor_opt: Adam,
    critic_opts: [Adam; 2],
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
        let critics = [agent::critic(&config, device), agent::critic(&config, device)];
        Td3 {
            actor_target: actor.copy(),
            critic_targets: [critics[0].copy(), critics[1].copy()],
            actor_opt: Adam::new(&actor.parameters(), config.lr_actor),
            critic_opts: [
                Adam::new(&critics[0].parameters(), config.lr_critic),
                Adam::new(&critics[1].parameters(), config.lr_critic),
            ],
            actor,
            critics,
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

    fn critic(&self) -> &Mlp {
        &self.critics[0]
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
        let target = tch::no_grad(|| {
            let next_a = self.actor_target.forward(&batch.next_obs);
            let smoothing = (normals * noise).clamp(-clip, clip);
            let next_a = agent::clamp_actions(&(next_a + smoothing));
            let sa = agent::state_action(&batch.next_obs, &next_a);
            let next_q = self.critic_targets[0].forward(&sa).minimum(&self.critic_targets[1].forward(&sa));
            agent::td_target(batch, c.gamma, &next_q)
        });
        let sa = agent::state_action(&batch.obs, &batch.action);
        let mut critic_loss = 0.0;
        for (critic, opt) in self.critics.iter().zip(self.critic_opts.iter_mut()) {
            let loss = critic.forward(&sa).mse_loss(&target, tch::Reduction::Mean);
            opt.minimize(&critic.parameters(), &loss);
            critic_loss += loss.double_value(&[]) / 2.0;
        }
        self.updates += 1;
        if self.updates % c.td3_delay == 0 && self.critic_opts[0].t > c.actor_warmup {
            self.last_actor_loss = agent::actor_step_through(&self.actor, &mut self.actor_opt, &self.critics[0], batch, true);
            self.actor.soft_update_into(&mut self.actor_target, c.tau);
            for (critic, target) in self.critics.iter().zip(self.critic_targets.iter_mut()) {
                critic.soft_update_into(target, c.tau);
            }
        }
        Losses { critic: critic_loss, actor: self.last_actor_loss, ..Losses::default() }
    }

    fn export(&self) -> Vec<Network> {
        vec![agent::policy_network(&self.actor), self.critics[0].to_export(Role::Q)]
    }

    fn named(&self) -> Vec<(String, Tensor)> {
        let mut v = self.actor.named("actor");
        v.extend(self.actor_target.named("actor_target"));
        for i in 0..2 {
            v.extend(self.critics[i].named(&format!("critic{i}")));
            v.extend(self.critic_targets[i].named(&format!("critic_target{i}")));
            v.extend(self.critic_opts[i].named(&format!("critic_opt{i}")));
        }
        v.extend(self.actor_opt.named("actor_opt"));
        v.push(("td3.updates".into(), Tensor::from_slice(&[self.updates as i64, self.rng.state() as i64])));
        v.push(("td3.last_actor_loss".into(), Tensor::from_slice(&[self.last_actor_loss])));
        v
    }

    fn load(&mut self, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
        self.actor.load("actor", saved)?;
        self.actor_target.load("actor_target", saved)?;
        for i in 0..2 {
            self.critics[i].load(&format!("critic{i}"), saved)?;
            self.critic_targets[i].load(&format!("critic_target{i}"), saved)?;
            self.critic_opts[i].load(&format!("critic_opt{i}"), saved)?;
        }
        self.actor_opt.load("actor_opt", saved)?;
        let t = crate::nets::find(saved, "td3.updates")?;
        self.updates = t.int64_value(&[0]) as u64;
        self.rng = Rng::from_state(t.int64_value(&[1]) as u64);
        self.last_actor_loss = crate::nets::find(saved, "td3.last_actor_loss")?.double_value(&[0]);
        Ok(())
    }
}
