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
        runtime::obs::clip_action(out)
    }
}
