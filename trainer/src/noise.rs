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
//! of the decisions the brake is set to a random level in [0.2, 1], held
//! for up to [`Noise::brake_hold`] decisions with the throttle lifted. The idea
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
    /// Chance per decision, scaled by epsilon, that a brake pulse starts:
    /// the brake replaced by a random level in [0.2, 1], the throttle lifted
    /// (0: never).
    #[serde(default)]
    pub brake_chance: f64,
    /// A pulse holds for a uniformly drawn 1..=this many decisions. One
    /// decision of braking sheds about 1 km/h at 200 km/h; slowing for a
    /// corner takes seconds of it, which single-decision pulses never give
    /// the critic to learn from.
    #[serde(default = "one_decision")]
    pub brake_hold: u32,
}

/// A brake pulse in progress (checkpointed with the run: it carries from
/// one decision to the next).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BrakePulse {
    /// Decisions it still holds for after the current one.
    pub left: u32,
    /// Its brake level.
    pub level: f32,
}

fn one_decision() -> u32 {
    1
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
            brake_hold: 1,
        }
    }
}

impl Noise {
    /// Epsilon after `step` steps.
    pub fn epsilon(&self, step: u64) -> f64 {
        (self.start - step as f64 * self.decay).max(self.floor)
    }

    /// The noisy action for `a` at `step`, clipped to the action bounds;
    /// `pulse` is the brake pulse carried between decisions.
    pub fn apply(&self, a: [f32; ACTION_DIM], step: u64, rng: &mut Rng, pulse: &mut BrakePulse) -> [f32; ACTION_DIM] {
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
        let braking = if pulse.left > 0 {
            pulse.left -= 1;
            true
        // No draw at all without pulses, so runs without them replay as before.
        } else if self.brake_chance > 0.0 && rng.next_f64() < self.brake_chance * eps as f64 {
            pulse.level = 0.2 + 0.8 * rng.next_f64() as f32;
            // Single-decision pulses draw no length, as before holding existed.
            pulse.left = if self.brake_hold > 1 { rng.below(self.brake_hold as usize) as u32 } else { 0 };
            true
        } else {
            false
        };
        if braking {
            out[1] = 0.0;
            out[2] = pulse.level;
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
        let pulses = |noise: &Noise, step: u64, rng: &mut Rng| {
            (0..20_000).filter(|_| noise.apply(policy, step, rng, &mut BrakePulse::default())[2] >= 0.2).count()
        };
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
            noise.apply([0.1, 0.5, 0.0], step, &mut a, &mut BrakePulse::default());
            for _ in 0..ACTION_DIM {
                b.gauss(0.0, 1.0);
            }
        }
        assert_eq!(a.state(), b.state());
    }

    #[test]
    fn a_held_pulse_brakes_with_the_throttle_lifted_for_its_length() {
        let noise = Noise { brake_chance: 0.05, brake_hold: 10, ..gaussian(0.0) };
        let (mut rng, mut pulse) = (Rng::new(3), BrakePulse::default());
        let mut runs = Vec::new();
        let mut current: Option<(usize, f32)> = None;
        for _ in 0..100_000 {
            let a = noise.apply([0.0, 1.0, 0.0], 0, &mut rng, &mut pulse);
            let braking = a[2] >= 0.2 && a[1] == 0.0;
            match (&mut current, braking) {
                (Some((n, level)), true) if a[2] == *level => *n += 1,
                (Some((n, _)), _) => {
                    runs.push(*n);
                    current = braking.then_some((1, a[2]));
                }
                (None, true) => current = Some((1, a[2])),
                (None, false) => {}
            }
        }
        // Lengths 1..=10 (two pulses can meet end to end: at most 20).
        assert!(runs.iter().all(|&n| (1..=20).contains(&n)), "{runs:?}");
        let mean = runs.iter().sum::<usize>() as f64 / runs.len() as f64;
        assert!((5.0..6.5).contains(&mean), "mean pulse length {mean}");
        // A pulse starts in 5 % of the decisions outside pulses.
        let braking: usize = runs.iter().sum();
        let starts = runs.len() as f64 / (100_000 - braking) as f64;
        assert!((starts - 0.05).abs() < 0.006, "{starts}");
    }
}
