//! The replay buffer: a fixed-capacity ring of transitions, sampled
//! uniformly with the trainer's seeded generator (so runs repeat and resume
//! exactly), and saved whole in checkpoints.

use runtime::obs::ACTION_DIM;

use crate::env::Obs;
use sim::rng::Rng;
use tch::{Device, Tensor};

/// A sampled minibatch, as tensors.
#[derive(Debug)]
pub struct Batch {
    /// `[B, obs_dim]`.
    pub obs: Tensor,
    /// `[B, 3]`.
    pub action: Tensor,
    /// `[B, 1]`, already scaled.
    pub reward: Tensor,
    /// `[B, obs_dim]`.
    pub next_obs: Tensor,
    /// `[B, 1]`: 1 where the episode terminated (truncation bootstraps).
    pub terminated: Tensor,
}

/// Transitions in flat `f32` arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    capacity: usize,
    /// Floats of an observation kept (the spec's width).
    obs_dim: usize,
    len: usize,
    next: usize,
    obs: Vec<f32>,
    action: Vec<f32>,
    reward: Vec<f32>,
    next_obs: Vec<f32>,
    terminated: Vec<f32>,
}

impl Replay {
    /// An empty buffer of observations `obs_dim` wide.
    pub fn new(capacity: usize, obs_dim: usize) -> Replay {
        Replay {
            capacity,
            obs_dim,
            len: 0,
            next: 0,
            obs: vec![0.0; capacity * obs_dim],
            action: vec![0.0; capacity * ACTION_DIM],
            reward: vec![0.0; capacity],
            next_obs: vec![0.0; capacity * obs_dim],
            terminated: vec![0.0; capacity],
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Transitions it can hold.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores one transition, overwriting the oldest when full.
    pub fn push(&mut self, obs: &Obs, action: &[f32; ACTION_DIM], reward: f32, next: &Obs, terminated: bool) {
        let (i, n) = (self.next, self.obs_dim);
        self.obs[i * n..(i + 1) * n].copy_from_slice(&obs[..n]);
        self.action[i * ACTION_DIM..(i + 1) * ACTION_DIM].copy_from_slice(action);
        self.reward[i] = reward;
        self.next_obs[i * n..(i + 1) * n].copy_from_slice(&next[..n]);
        self.terminated[i] = if terminated { 1.0 } else { 0.0 };
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// The states at storage slots `idx`, `[idx.len(), obs_dim]`.
    pub fn states(&self, idx: &[usize], device: Device) -> Tensor {
        gather(&self.obs, self.obs_dim, idx, device)
    }

    /// Where the next transition goes: the newest is just before it.
    pub fn next_slot(&self) -> usize {
        self.next
    }

    /// A uniform minibatch (with replacement).
    pub fn sample(&self, batch: usize, rng: &mut Rng, reward_scale: f32, device: Device) -> Batch {
        let idx: Vec<usize> = (0..batch).map(|_| rng.below(self.len)).collect();
        let reward: Vec<f32> = idx.iter().map(|&i| self.reward[i] * reward_scale).collect();
        Batch {
            obs: gather(&self.obs, self.obs_dim, &idx, device),
            action: gather(&self.action, ACTION_DIM, &idx, device),
            reward: Tensor::from_slice(&reward).view([batch as i64, 1]).to_device(device),
            next_obs: gather(&self.next_obs, self.obs_dim, &idx, device),
            terminated: gather(&self.terminated, 1, &idx, device),
        }
    }

    /// Named tensors for a checkpoint.
    pub fn named(&self) -> Vec<(String, Tensor)> {
        vec![
            ("replay.obs".into(), Tensor::from_slice(&self.obs)),
            ("replay.action".into(), Tensor::from_slice(&self.action)),
            ("replay.reward".into(), Tensor::from_slice(&self.reward)),
            ("replay.next_obs".into(), Tensor::from_slice(&self.next_obs)),
            ("replay.terminated".into(), Tensor::from_slice(&self.terminated)),
            ("replay.meta".into(), Tensor::from_slice(&[self.capacity as i64, self.len as i64, self.next as i64])),
        ]
    }

    /// Restores what [`Replay::named`] saved.
    pub fn load(saved: &[(String, Tensor)]) -> anyhow::Result<Replay> {
        let vec = |name: &str| -> anyhow::Result<Vec<f32>> {
            Ok(Vec::<f32>::try_from(crate::nets::find(saved, name)?.shallow_clone())?)
        };
        let meta = Vec::<i64>::try_from(crate::nets::find(saved, "replay.meta")?.shallow_clone())?;
        anyhow::ensure!(meta.len() == 3, "bad replay metadata");
        let capacity = meta[0] as usize;
        let obs = vec("replay.obs")?;
        let r = Replay {
            capacity,
            // The width is what the saved rows hold (v1 checkpoints: 29).
            obs_dim: obs.len().checked_div(capacity).unwrap_or(0),
            len: meta[1] as usize,
            next: meta[2] as usize,
            obs,
            action: vec("replay.action")?,
            reward: vec("replay.reward")?,
            next_obs: vec("replay.next_obs")?,
            terminated: vec("replay.terminated")?,
        };
        anyhow::ensure!(
            r.obs.len() == r.capacity * r.obs_dim && r.next_obs.len() == r.obs.len() && r.len <= r.capacity,
            "replay buffer sizes disagree"
        );
        Ok(r)
    }
}

/// Rows `idx` of a flat array of `width`-wide rows, as `[idx.len(), width]`.
fn gather(src: &[f32], width: usize, idx: &[usize], device: Device) -> Tensor {
    let mut out = Vec::with_capacity(idx.len() * width);
    for &i in idx {
        out.extend_from_slice(&src[i * width..(i + 1) * width]);
    }
    Tensor::from_slice(&out).view([idx.len() as i64, width as i64]).to_device(device)
}
