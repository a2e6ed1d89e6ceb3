//! `trainer compare`: every algorithm on the same budget, environment and
//! seeds, summarised in `summary.md` (the paper's comparison in numbers;
//! its Figure 2 plots are not drawn yet).

use std::{fmt::Write as _, path::Path};

use anyhow::Result;
use tch::Device;

use crate::train::{train, Algo, TrainConfig};

/// One run's numbers, read back from its `metrics.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// Algorithm.
    pub algo: Algo,
    /// Seed.
    pub seed: u64,
    /// Mean return of the last 10 episodes.
    pub final_return: f64,
    /// Fastest lap completed during training, s.
    pub best_lap: Option<f64>,
    /// Environment steps when an episode first completed a lap.
    pub first_lap_step: Option<u64>,
    /// Wall time, s.
    pub wall_s: f64,
}

/// One `metrics.csv` row as the summary needs it: (step, return, laps, lap time).
pub type EpisodeRow = (u64, f64, u32, Option<f64>);

/// Reads the per-episode rows of a `metrics.csv`.
pub fn read_metrics(path: &Path) -> Result<Vec<EpisodeRow>> {
    let text = std::fs::read_to_string(path)?;
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 11 {
            continue;
        }
        rows.push((f[0].parse()?, f[2].parse()?, f[9].parse()?, f[10].parse().ok()));
    }
    Ok(rows)
}

/// Trains `algos` x `seeds` from `base` into `out/ALGO__SEED` and writes
/// `out/summary.md`.
pub fn compare(base: &TrainConfig, algos: &[Algo], seeds: u64, out: &Path, device: Device) -> Result<Vec<RunSummary>> {
    let mut runs = Vec::new();
    for &algo in algos {
        for seed in 0..seeds {
            let dir = out.join(format!("{}__{:?}__{seed}", base.track, algo).to_lowercase());
            let config = TrainConfig { algo, seed, ..base.clone() };
            eprintln!("compare: {algo:?} seed {seed} -> {}", dir.display());
            let outcome = train(&config, &dir, false, device, true)?;
            let rows = read_metrics(&dir.join("metrics.csv"))?;
            runs.push(RunSummary {
                algo,
                seed,
                final_return: outcome.final_return,
                best_lap: rows.iter().filter_map(|r| r.3).reduce(f64::min),
                first_lap_step: rows.iter().find(|r| r.2 > 0).map(|r| r.0),
                wall_s: outcome.wall_s,
            });
        }
    }
    std::fs::write(out.join("summary.md"), summary_markdown(base, &runs))?;
    Ok(runs)
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// The summary table.
pub fn summary_markdown(base: &TrainConfig, runs: &[RunSummary]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Comparison on {} ({} steps per run, env {})\n", base.track, base.steps, base.env);
    let _ = writeln!(md, "| algorithm | seeds | final return (mean +- std of last 10 episodes) | best lap | steps to first lap | wall time |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    let mut algos: Vec<Algo> = runs.iter().map(|r| r.algo).collect();
    algos.dedup();
    for algo in algos {
        let rs: Vec<&RunSummary> = runs.iter().filter(|r| r.algo == algo).collect();
        let (m, s) = mean_std(&rs.iter().map(|r| r.final_return).collect::<Vec<_>>());
        let best = rs.iter().filter_map(|r| r.best_lap).reduce(f64::min).map_or("-".into(), |b| format!("{b:.3} s"));
        let mut firsts: Vec<u64> = rs.iter().filter_map(|r| r.first_lap_step).collect();
        firsts.sort();
        let first = if firsts.is_empty() {
            "never".to_string()
        } else {
            format!("{} (median of {} of {})", firsts[firsts.len() / 2], firsts.len(), rs.len())
        };
        let wall: f64 = rs.iter().map(|r| r.wall_s).sum::<f64>() / rs.len().max(1) as f64;
        let _ = writeln!(md, "| {algo:?} | {} | {m:.0} +- {s:.0} | {best} | {first} | {wall:.0} s |", rs.len());
    }
    md
}
