//! Exploration noise, shared by all three algorithms so they compare fairly:
//! DDPG-Keras-Torcs's per-action "Ornstein-Uhlenbeck" term
//! `theta (mu - a) + sigma N(0, 1)`, pulled toward each action's `mu`,
//! scaled by epsilon that falls by 1/100000 per step.

use runtime::obs::ACTION_DIM;
use sim::rng::Rng;

/// Per-action noise parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Noise {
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

impl Default for Noise {
    fn default() -> Self {
        Noise {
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
            let ou = self.theta[i] * (self.mu[i] - a[i]) + self.sigma[i] * rng.gauss(0.0, 1.0) as f32;
            out[i] = a[i] + eps * ou;
        }
        runtime::obs::clip_action(out)
    }
}
