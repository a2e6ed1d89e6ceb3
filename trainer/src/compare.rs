//! `trainer compare`: every algorithm on the same budget, environment and
//! seeds, summarised in `summary.md` and drawn as the paper's Figure 2
//! (`reward.png`, `loss.png`: mean and spread across seeds).

use std::{fmt::Write as _, path::Path};

use anyhow::Result;
use tch::Device;

use crate::{
    eval::{evaluate, EvalResult},
    metrics, plot,
    train::{train, Algo, TrainConfig},
};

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
    /// The final policy driven by the runtime for 2 laps without noise, per
    /// refinement step count K (0, and 1 and 3 with OPGD's f_grad).
    pub eval: Vec<(u32, EvalResult)>,
}

/// Refinement step counts measured on every final policy that has f_grad.
pub const REFINE_STEPS: [u32; 3] = [0, 1, 3];

/// Trains `algos` x `seeds` from `base` into `out/TRACK__ALGO__SEED` and
/// writes `out/summary.md`, `out/reward.png` and `out/loss.png`.
pub fn compare(base: &TrainConfig, algos: &[Algo], seeds: u64, out: &Path, device: Device) -> Result<Vec<RunSummary>> {
    let mut runs = Vec::new();
    let mut curves = Vec::new();
    for &algo in algos {
        for seed in 0..seeds {
            let dir = out.join(format!("{}__{:?}__{seed}", base.track, algo).to_lowercase());
            let config = TrainConfig { algo, seed, ..base.clone() };
            eprintln!("compare: {algo:?} seed {seed} -> {}", dir.display());
            let outcome = train(&config, &dir, false, device, true)?;
            let episodes = metrics::read(&dir.join("metrics.csv"))?;
            let model = std::fs::read(&outcome.model)?;
            let ks: &[u32] = if algo == Algo::Opgd { &REFINE_STEPS } else { &REFINE_STEPS[..1] };
            let eval = ks
                .iter()
                .map(|&k| Ok((k, evaluate(&model, &base.track, 2, 12_000, Some(k))?)))
                .collect::<Result<Vec<_>>>()?;
            runs.push(RunSummary {
                algo,
                seed,
                final_return: outcome.final_return,
                best_lap: episodes.iter().filter_map(|e| e.lap_time).reduce(f64::min),
                first_lap_step: episodes.iter().find(|e| e.laps > 0).map(|e| e.step),
                wall_s: outcome.wall_s,
                eval,
            });
            curves.push((algo, episodes));
        }
    }
    std::fs::write(out.join("summary.md"), summary_markdown(base, &runs))?;
    plot::figure2(&curves, base.steps, out)?;
    Ok(runs)
}

fn algos_of(runs: &[RunSummary]) -> Vec<Algo> {
    let mut algos: Vec<Algo> = runs.iter().map(|r| r.algo).collect();
    algos.dedup();
    algos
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
    for algo in algos_of(runs) {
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
    let _ = writeln!(md, "\nFinal policies driven by the runtime, 2 laps without noise (K: action refinement steps through f_grad):\n");
    let _ = writeln!(md, "| algorithm | K | clean 2-lap runs | mean flying lap of those | best lap | mean off-track ticks |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for algo in algos_of(runs) {
        let rs: Vec<&RunSummary> = runs.iter().filter(|r| r.algo == algo).collect();
        for k in REFINE_STEPS {
            let evals: Vec<&EvalResult> = rs.iter().filter_map(|r| r.eval.iter().find(|e| e.0 == k)).map(|e| &e.1).collect();
            if evals.is_empty() {
                continue;
            }
            let clean: Vec<&&EvalResult> = evals.iter().filter(|e| e.laps >= 2 && e.off_track_ticks == 0).collect();
            let flying: Vec<f64> = clean.iter().filter_map(|e| e.lap_times.get(1).copied()).collect();
            let mean_flying = if flying.is_empty() { "-".into() } else { format!("{:.3} s", mean_std(&flying).0) };
            let best = evals.iter().filter_map(|e| e.best_lap).reduce(f64::min).map_or("-".into(), |b| format!("{b:.3} s"));
            let off = evals.iter().map(|e| e.off_track_ticks as f64).sum::<f64>() / evals.len() as f64;
            let _ = writeln!(md, "| {algo:?} | {k} | {} of {} | {mean_flying} | {best} | {off:.0} |", clean.len(), evals.len());
        }
    }
    md
}

/// Redraws a `compare` folder's `reward.png` and `loss.png` from its runs'
/// `metrics.csv` (folders `TRACK__ALGO__SEED`), and each run's `train.png`.
pub fn replot(dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    let mut runs = Vec::new();
    let mut written = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(dir)?.collect::<std::io::Result<_>>()?;
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let name = entry.file_name().to_string_lossy().to_string();
        let algo = name.split("__").nth(1).and_then(|a| <Algo as clap::ValueEnum>::from_str(a, true).ok());
        if let (Some(algo), true) = (algo, entry.path().join("metrics.csv").is_file()) {
            runs.push((algo, plot::run_png(&entry.path())?));
            written.push(entry.path().join("train.png"));
        }
    }
    anyhow::ensure!(!runs.is_empty(), "{}: no TRACK__ALGO__SEED run folders with a metrics.csv", dir.display());
    let steps = runs.iter().filter_map(|r| r.1.last()).map(|e| e.step).max().unwrap_or(1);
    plot::figure2(&runs, steps, dir)?;
    written.extend([dir.join("reward.png"), dir.join("loss.png")]);
    Ok(written)
}
