//! `metrics.csv` read back: one row per episode, columns found by their
//! header names (see [`crate::train::METRICS_HEADER`]).

use std::path::Path;

use anyhow::{bail, Context, Result};

/// One episode of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Environment steps at the end of the episode.
    pub step: u64,
    /// Undiscounted return.
    pub ret: f64,
    /// Mean critic loss over the episode's updates (0 before learning starts).
    pub critic_loss: f64,
    /// Mean actor loss (DDPG, TD3: -Q; OPGD: -Q through f^grad).
    pub actor_loss: f64,
    /// Mean OPGD orthogonality residual (0 for the other algorithms).
    pub orth_residual: f64,
    /// Mean OPGD f_grad loss (0 for the other algorithms).
    pub grad_loss: f64,
    /// Laps completed.
    pub laps: u32,
    /// Last lap time, s, when a lap was completed.
    pub lap_time: Option<f64>,
    /// Environment ticks (20 ms) at the end of the episode (= `step` in
    /// files written before the column existed).
    pub ticks: u64,
    /// Wall time at the end of the episode, s (NaN when not logged).
    pub wall_s: f64,
    /// The critic's mean Q(s, a) over the episode's first half (NaN when not logged).
    pub q_estimate: f64,
    /// The discounted return actually obtained from those decisions (NaN when not logged).
    pub mc_return: f64,
    /// Mean OPGD f_grad relative error against the QTable's differences (0
    /// for the other algorithms, NaN when not logged).
    pub grad_rel_error: f64,
}

/// Reads every episode of a `metrics.csv`.
pub fn read(path: &Path) -> Result<Vec<Episode>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let column = |name: &str| {
        header.iter().position(|h| *h == name).with_context(|| format!("{}: no `{name}` column", path.display()))
    };
    let [step, ret, critic, actor, orth, laps, lap_time] =
        ["step", "return", "critic_loss", "actor_loss", "orth_residual", "laps", "lap_time"].map(column);
    let (step, ret, critic, actor, orth, laps, lap_time) = (step?, ret?, critic?, actor?, orth?, laps?, lap_time?);
    // Columns later versions added: optional.
    let [ticks, wall_s, q_estimate, mc_return, grad_loss, grad_rel_error] =
        ["ticks", "wall_s", "q_estimate", "mc_return", "grad_loss", "grad_rel_error"].map(|name| header.iter().position(|h| *h == name));
    let mut episodes = Vec::new();
    for (n, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != header.len() {
            bail!("{} line {}: {} fields, the header has {}", path.display(), n + 2, f.len(), header.len());
        }
        let bad = |col: usize| format!("{} line {}: bad `{}` value {:?}", path.display(), n + 2, header[col], f[col]);
        let optional = |col: Option<usize>| -> Result<f64> {
            col.map_or(Ok(f64::NAN), |c| f[c].parse().with_context(|| bad(c)))
        };
        episodes.push(Episode {
            step: f[step].parse().with_context(|| bad(step))?,
            ret: f[ret].parse().with_context(|| bad(ret))?,
            critic_loss: f[critic].parse().with_context(|| bad(critic))?,
            actor_loss: f[actor].parse().with_context(|| bad(actor))?,
            orth_residual: f[orth].parse().with_context(|| bad(orth))?,
            grad_loss: optional(grad_loss)?,
            laps: f[laps].parse().with_context(|| bad(laps))?,
            lap_time: if f[lap_time].is_empty() { None } else { Some(f[lap_time].parse().with_context(|| bad(lap_time))?) },
            ticks: match ticks {
                Some(c) => f[c].parse().with_context(|| bad(c))?,
                None => f[step].parse().with_context(|| bad(step))?,
            },
            wall_s: optional(wall_s)?,
            q_estimate: optional(q_estimate)?,
            mc_return: optional(mc_return)?,
            grad_rel_error: optional(grad_rel_error)?,
        });
    }
    Ok(episodes)
}

/// Resamples in the bootstrap intervals (percentile method, fixed seed, so
/// a summary is reproducible).
const RESAMPLES: usize = 2000;

/// The 95 % bootstrap confidence interval of the mean of `values`; `None`
/// when there are none.
pub fn bootstrap_mean_ci(values: &[f64]) -> Option<(f64, f64)> {
    bootstrap(&[values], |means| means[0])
}

/// The 95 % bootstrap confidence interval of `mean(a) - mean(b)` for two
/// independent samples; `None` when either is empty.
pub fn bootstrap_difference_ci(a: &[f64], b: &[f64]) -> Option<(f64, f64)> {
    bootstrap(&[a, b], |means| means[0] - means[1])
}

fn bootstrap(samples: &[&[f64]], statistic: impl Fn(&[f64]) -> f64) -> Option<(f64, f64)> {
    if samples.iter().any(|s| s.is_empty()) {
        return None;
    }
    let mut rng = sim::rng::Rng::new(0xB007);
    let mut stats: Vec<f64> = (0..RESAMPLES)
        .map(|_| {
            let means: Vec<f64> = samples
                .iter()
                .map(|s| (0..s.len()).map(|_| s[rng.below(s.len())]).sum::<f64>() / s.len() as f64)
                .collect();
            statistic(&means)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    Some((stats[RESAMPLES * 25 / 1000], stats[RESAMPLES * 975 / 1000 - 1]))
}
