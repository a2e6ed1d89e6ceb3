//! Exploration noise, shared by all three algorithms so they compare fairly,
//! scaled by epsilon that falls linearly per step (DDPG-Keras-Torcs: by
//! 1/100000), in one of two forms:
//!
//! * [`NoiseKind::OrnsteinUhlenbeck`], DDPG-Keras-Torcs's per-action term
//!   `theta (mu - a) + sigma N(0, 1)` pulled toward each action's `mu`. With
//!   its theta of 1 for the pedals and epsilon 1 it *replaces* the policy's
//!   accel and brake by `mu + sigma N` (accel 0.5 +- 0.1, brake -0.1 +-
//!   0.05, clipped to 0): from scratch the data then holds no braking at
//!   all, and the critic cannot learn what braking is worth;
//! * [`NoiseKind::Gaussian`], the policy's action plus `sigma_g N(0, 1)`
//!   per action (Fujimoto et al., CleanRL): the policy always acts, the
//!   noise only perturbs it.
//!
//! Either form can add brake pulses ([`Noise::brake_chance`]): in a fraction
//! of the decisions the brake is set to a random level in [0.2, 1]. The idea
//! is DDPG-Keras-Torcs's "stochastic brake": additive noise around a policy
//! that starts with the brake off almost never brakes hard, so the critic
//! never sees what braking before a corner is worth (measured: with Gaussian
//! noise alone the learned policies never brake and leave opgd-speedway at
//! the first corner after a long straight, docs/RESULTS.md).

use runtime::obs::ACTION_DIM;
use sim::rng::Rng;

/// Which exploration noise.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
pub enum NoiseKind {
    /// DDPG-Keras-Torcs's pull toward per-action means.
    #[default]
    OrnsteinUhlenbeck,
    /// Additive Gaussian noise on the policy's action.
    Gaussian,
}

/// Per-action noise parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Noise {
    /// Which form.
    #[serde(default)]
    pub kind: NoiseKind,
    /// Gaussian: spread per action (steer, accel, brake).
    #[serde(default = "gaussian_sigma")]
    pub gaussian_sigma: [f32; ACTION_DIM],
    /// Means: steer 0, accel 0.5, brake -0.1 (mostly off).
    pub mu: [f32; ACTION_DIM],
    /// Pull toward the mean: steer 0.6, accel 1.0, brake 1.0.
    pub theta: [f32; ACTION_DIM],
    /// Spread: steer 0.3, accel 0.1, brake 0.05.
    pub sigma: [f32; ACTION_DIM],
    /// Epsilon falls by this each step (1/100000 there).
    pub decay: f64,
    /// Epsilon never falls below this (0 in DDPG-Keras-Torcs).
    pub floor: f64,
    /// Epsilon at step 0 (1 in DDPG-Keras-Torcs; lower after a warm start).
    #[serde(default = "one")]
    pub start: f64,
    /// Chance per decision, scaled by epsilon, that the brake is replaced by
    /// a random level in [0.2, 1] (0: never).
    #[serde(default)]
    pub brake_chance: f64,
}

fn one() -> f64 {
    1.0
}

fn gaussian_sigma() -> [f32; ACTION_DIM] {
    [0.1, 0.2, 0.2]
}

impl Default for Noise {
    fn default() -> Self {
        Noise {
            kind: NoiseKind::OrnsteinUhlenbeck,
            gaussian_sigma: gaussian_sigma(),
            mu: [0.0, 0.5, -0.1],
            theta: [0.6, 1.0, 1.0],
            sigma: [0.3, 0.1, 0.05],
            decay: 1.0 / 100_000.0,
            floor: 0.0,
            start: 1.0,
            brake_chance: 0.0,
        }
    }
}

impl Noise {
    /// Epsilon after `step` steps.
    pub fn epsilon(&self, step: u64) -> f64 {
        (self.start - step as f64 * self.decay).max(self.floor)
    }

    /// The noisy action for `a` at `step`, clipped to the action bounds.
    pub fn apply(&self, a: [f32; ACTION_DIM], step: u64, rng: &mut Rng) -> [f32; ACTION_DIM] {
        let eps = self.epsilon(step) as f32;
        let mut out = a;
        for i in 0..ACTION_DIM {
            let n = rng.gauss(0.0, 1.0) as f32;
            out[i] = a[i]
                + eps
                    * match self.kind {
                        NoiseKind::OrnsteinUhlenbeck => self.theta[i] * (self.mu[i] - a[i]) + self.sigma[i] * n,
                        NoiseKind::Gaussian => self.gaussian_sigma[i] * n,
                    };
        }
        // No draw at all without pulses, so runs without them replay as before.
        if self.brake_chance > 0.0 && rng.next_f64() < self.brake_chance * eps as f64 {
            out[2] = 0.2 + 0.8 * rng.next_f64() as f32;
        }
        runtime::obs::clip_action(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gaussian(brake_chance: f64) -> Noise {
        Noise { kind: NoiseKind::Gaussian, brake_chance, decay: 1e-3, ..Noise::default() }
    }

    #[test]
    fn brake_pulses_come_at_their_chance_times_epsilon() {
        let mut rng = Rng::new(5);
        let policy = [0.0, 1.0, 0.0];
        let pulses = |noise: &Noise, step: u64, rng: &mut Rng| (0..20_000).filter(|_| noise.apply(policy, step, rng)[2] >= 0.2).count();
        // Gaussian brake noise alone (sigma 0.2) passes 0.2 in 16 % of draws.
        let alone = pulses(&gaussian(0.0), 0, &mut rng) as f64 / 20_000.0;
        let with = pulses(&gaussian(0.5), 0, &mut rng) as f64 / 20_000.0;
        assert!((alone - 0.159).abs() < 0.01, "{alone}");
        assert!((with - (0.5 + 0.5 * 0.159)).abs() < 0.015, "{with}");
        // At step 500 epsilon is 0.5: half the pulses, and no Gaussian brake
        // above 0.2 (sigma 0.1 there: 2.3 %).
        let late = pulses(&gaussian(0.5), 500, &mut rng) as f64 / 20_000.0;
        assert!((late - (0.25 + 0.75 * 0.023)).abs() < 0.015, "{late}");
    }

    #[test]
    fn without_pulses_the_random_stream_is_unchanged() {
        let (mut a, mut b) = (Rng::new(9), Rng::new(9));
        let noise = gaussian(0.0);
        for step in 0..100 {
            noise.apply([0.1, 0.5, 0.0], step, &mut a);
            for _ in 0..ACTION_DIM {
                b.gauss(0.0, 1.0);
            }
        }
        assert_eq!(a.state(), b.state());
    }
}
