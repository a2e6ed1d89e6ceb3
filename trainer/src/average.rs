//! The policy a run exports: a running average of the actor's weights.
//!
//! Why: a deterministic policy near the limit of the track flips between a
//! clean lap and a wall touch from one evaluation to the next, because every
//! minibatch update moves it a little (measured: docs/RESULTS.md, section 3).
//! Averaging the weights along the trajectory (Polyak averaging; for deep RL,
//! Nikishin et al. 2018, "Improving Stability in Deep Reinforcement Learning
//! with Weight Averaging") keeps what the updates agree on and cancels their
//! noise. The actor itself still drives the training episodes; the average
//! only decides what is evaluated, kept as `best.model` and exported.
//!
//! The average is uniform over the first `1 / rate` updates and exponential
//! (rate `rate` per update) after them, so it neither starts as the random
//! initial network nor forgets faster than its horizon.
use tch::{Kind, Tensor};

use crate::nets::{self, Mlp};

/// The running average, or nothing when the run exports the actor itself.
pub struct PolicyAverage {
    average: Option<Mlp>,
    rate: f64,
    updates: u64,
}

impl PolicyAverage {
    /// An average of `actor` at `rate` per update; `rate` 0 means none.
    pub fn new(actor: &Mlp, rate: f64) -> PolicyAverage {
        PolicyAverage { average: (rate > 0.0).then(|| actor.copy()), rate, updates: 0 }
    }

    /// Takes the actor's weights after one more update into the average.
    pub fn update(&mut self, actor: &Mlp) {
        if let Some(average) = &mut self.average {
            self.updates += 1;
            let weight = self.rate.max(1.0 / self.updates as f64);
            actor.soft_update_into(average, weight);
        }
    }

    /// Starts the average again from the actor as it is (after the warm
    /// start replaced the actor).
    pub fn restart(&mut self, actor: &Mlp) {
        if self.average.is_some() {
            self.average = Some(actor.copy());
            self.updates = 0;
        }
    }

    /// The policy to evaluate and export: the average, or the actor.
    pub fn policy<'a>(&'a self, actor: &'a Mlp) -> &'a Mlp {
        self.average.as_ref().unwrap_or(actor)
    }

    /// Whether there is an average (otherwise the actor is the policy).
    pub fn is_averaging(&self) -> bool {
        self.average.is_some()
    }

    /// Checkpoint tensors.
    pub fn named(&self) -> Vec<(String, Tensor)> {
        let Some(average) = &self.average else { return Vec::new() };
        let mut v = average.named("policy_average");
        v.push(("policy_average.updates".into(), Tensor::from_slice(&[self.updates as i64])));
        v
    }

    /// Restores [`PolicyAverage::named`].
    pub fn load(&mut self, saved: &[(String, Tensor)]) -> anyhow::Result<()> {
        let Some(average) = &mut self.average else { return Ok(()) };
        average.load("policy_average", saved)?;
        self.updates = nets::find(saved, "policy_average.updates")?.to_kind(Kind::Int64).int64_value(&[0]) as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use export::Activation;
    use tch::Device;

    fn weights(m: &Mlp) -> Vec<f32> {
        m.layers().iter().flat_map(|(w, b)| [w, b]).flat_map(|t| Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()).collect()
    }

    #[test]
    fn the_average_is_uniform_first_then_exponential() {
        tch::manual_seed(3);
        let actor = Mlp::new(&[2, 3, 1], Activation::Tanh, Device::Cpu);
        let mut avg = PolicyAverage::new(&actor, 0.25);
        for k in 0..6 {
            tch::no_grad(|| {
                for p in actor.parameters() {
                    let _ = p.shallow_clone().fill_(k as f64);
                }
            });
            avg.update(&actor);
        }
        // Updates 1-4: 1/n (uniform over 0, 1, 2, 3 = 1.5); 5, 6: rate 0.25.
        let expected = (1.5f32 * 0.75 + 4.0 * 0.25) * 0.75 + 5.0 * 0.25;
        for w in weights(avg.policy(&actor)) {
            assert!((w - expected).abs() < 1e-5, "{w} against {expected}");
        }
    }

    #[test]
    fn rate_zero_exports_the_actor_and_saves_nothing() {
        let actor = Mlp::new(&[2, 3, 1], Activation::Tanh, Device::Cpu);
        let mut avg = PolicyAverage::new(&actor, 0.0);
        avg.update(&actor);
        assert!(!avg.is_averaging());
        assert!(std::ptr::eq(avg.policy(&actor), &actor));
        assert!(avg.named().is_empty());
    }

    #[test]
    fn the_checkpoint_restores_weights_and_count() {
        tch::manual_seed(4);
        let actor = Mlp::new(&[2, 3, 1], Activation::Tanh, Device::Cpu);
        let mut avg = PolicyAverage::new(&actor, 0.1);
        avg.update(&Mlp::new(&[2, 3, 1], Activation::Tanh, Device::Cpu));
        avg.update(&actor);
        let mut back = PolicyAverage::new(&Mlp::new(&[2, 3, 1], Activation::Tanh, Device::Cpu), 0.1);
        back.load(&avg.named()).unwrap();
        assert_eq!(weights(back.policy(&actor)), weights(avg.policy(&actor)));
        assert_eq!(back.updates, 2);
    }
}
