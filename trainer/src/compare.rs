//! `trainer compare`: every algorithm on the same budget, environment and
//! seeds, summarised in `summary.md` and drawn as the paper's Figure 2
//! (`reward.png`, `loss.png`: mean and spread across seeds).

use std::{
    fmt::Write as _,
    path::{Path, PathBuf},
};

use anyhow::Result;
use tch::Device;

use crate::{
    eval::{evaluate, EvalResult},
    metrics, plot,
    train::{train, Algo, TrainConfig},
};

/// One run's numbers, read back from its `metrics.csv` and `evals.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// Algorithm.
    pub algo: Algo,
    /// Seed.
    pub seed: u64,
    /// Mean training return over the last 10 % of the run's ticks.
    pub final_return: f64,
    /// The best 10-episode mean return of the run.
    pub best_return: f64,
    /// Fastest lap completed during training, s.
    pub best_lap: Option<f64>,
    /// Environment ticks at the first clean 2-lap evaluation.
    pub first_clean_eval: Option<u64>,
    /// Wall time, s.
    pub wall_s: f64,
    /// The final policy driven by the runtime for 2 laps without noise, per
    /// refinement step count K (0, and 1 and 3 with OPGD's f_grad).
    pub eval: Vec<(u32, EvalResult)>,
    /// The K the model file asks for: the final policy as exported.
    pub file_refine_steps: u32,
    /// The evaluation-best policy (`best.model`) driven the same way, with
    /// its file's K.
    pub best_eval: Option<EvalResult>,
    /// OPGD: f_grad's mean relative error against the QTable's differences
    /// over the last 10 % of the run (none where not logged).
    pub grad_rel_error: Option<f64>,
}

impl RunSummary {
    /// No collapse: the last 10 % of the run returns at least 80 % of its
    /// best 10-episode mean.
    pub fn stable(&self) -> bool {
        self.best_return > 0.0 && self.final_return >= 0.8 * self.best_return
    }

    /// The final policy's result as exported (with the file's K).
    pub fn final_eval(&self) -> Option<&EvalResult> {
        self.eval.iter().find(|e| e.0 == self.file_refine_steps).map(|e| &e.1)
    }
}

/// Refinement step counts measured on every final policy that has f_grad.
pub const REFINE_STEPS: [u32; 3] = [0, 1, 3];

/// Reads back a finished run folder and drives its final (and
/// evaluation-best) policy with the runtime on `track`.
pub fn summarize(algo: Algo, seed: u64, dir: &Path, track: &str) -> Result<RunSummary> {
    let episodes = metrics::read(&dir.join("metrics.csv"))?;
    let evals = crate::train::read_evals(dir)?;
    let model = std::fs::read(dir.join("policy.model"))?;
    let mut weights = vec![0.0; export::weights_needed(&model)?];
    let file_refine_steps = export::load(&model, &mut weights)?.header.refinement.steps;
    let mut ks: Vec<u32> = if algo == Algo::Opgd { REFINE_STEPS.to_vec() } else { vec![0] };
    if !ks.contains(&file_refine_steps) {
        ks.push(file_refine_steps);
    }
    let eval = ks.iter().map(|&k| Ok((k, evaluate(&model, track, 2, 12_000, Some(k))?))).collect::<Result<Vec<_>>>()?;
    let best_eval = match std::fs::read(dir.join("best.model")) {
        Ok(bytes) => Some(evaluate(&bytes, track, 2, 12_000, None)?),
        Err(_) => None,
    };
    let last_ticks = episodes.last().map_or(0, |e| e.ticks);
    let tail_episodes: Vec<&metrics::Episode> = episodes.iter().filter(|e| e.ticks as f64 >= 0.9 * last_ticks as f64).collect();
    let tail: Vec<f64> = tail_episodes.iter().map(|e| e.ret).collect();
    let rel_errors: Vec<f64> = tail_episodes.iter().map(|e| e.grad_rel_error).filter(|v| v.is_finite() && *v > 0.0).collect();
    let returns: Vec<f64> = episodes.iter().map(|e| e.ret).collect();
    let best_return = returns.windows(10.min(returns.len()).max(1)).map(|w| w.iter().sum::<f64>() / w.len() as f64).fold(f64::NEG_INFINITY, f64::max);
    Ok(RunSummary {
        algo,
        seed,
        final_return: mean(&tail),
        best_return,
        best_lap: episodes.iter().filter_map(|e| e.lap_time).reduce(f64::min),
        first_clean_eval: evals.iter().find(|e| e.clean && e.laps >= 2).map(|e| e.ticks),
        wall_s: episodes.last().map_or(0.0, |e| e.wall_s),
        eval,
        file_refine_steps,
        best_eval,
        grad_rel_error: (!rel_errors.is_empty()).then(|| mean(&rel_errors)),
    })
}

/// The folder of one run of a comparison: `out/TRACK__ALGO__SEED`.
pub fn run_dir(out: &Path, track: &str, algo: Algo, seed: u64) -> PathBuf {
    out.join(format!("{track}__{algo:?}__{seed}").to_lowercase())
}

/// Every (algorithm, seed) of a comparison, seed by seed: a study stopped
/// part-way has every algorithm on the same first seeds.
pub fn grid(algos: &[Algo], seeds: u64) -> Vec<(Algo, u64)> {
    (0..seeds).flat_map(|s| algos.iter().map(move |&a| (a, s))).collect()
}

/// Trains `algos` x `seeds` from `base` one after another in this process
/// into [`run_dir`]s, then [`finish`]es. With `resume` each run continues
/// from its checkpoint, so a study can be spread over several sittings (a
/// finished run is only exported again).
pub fn compare(base: &TrainConfig, algos: &[Algo], seeds: u64, out: &Path, resume: bool, device: Device) -> Result<Vec<RunSummary>> {
    for (algo, seed) in grid(algos, seeds) {
        let dir = run_dir(out, &base.track, algo, seed);
        eprintln!("compare: {algo:?} seed {seed} -> {}", dir.display());
        train(&TrainConfig { algo, seed, ..base.clone() }, &dir, resume, device, true)?;
    }
    finish(base, &grid(algos, seeds), out)
}

/// Reads back finished runs, writes `out/summary.md`, `out/reward.png` and
/// `out/loss.png`.
pub fn finish(base: &TrainConfig, runs: &[(Algo, u64)], out: &Path) -> Result<Vec<RunSummary>> {
    let dirs: Vec<(Algo, u64, PathBuf)> = runs.iter().map(|&(algo, seed)| (algo, seed, run_dir(out, &base.track, algo, seed))).collect();
    let curves: Vec<(Algo, PathBuf)> = dirs.iter().map(|(algo, _, dir)| (*algo, dir.clone())).collect();
    let (summaries, md) = summarize_runs(base, &dirs, &curves, out)?;
    std::fs::write(out.join("summary.md"), md)?;
    Ok(summaries)
}

/// What `compare` and `sweep` share: the finished runs' summaries (and
/// their markdown tables), and Figure 2 (`out/reward.png`, `out/loss.png`)
/// from the curves of every run, finished or stopped early.
pub fn summarize_runs(base: &TrainConfig, finished: &[(Algo, u64, PathBuf)], curves: &[(Algo, PathBuf)], out: &Path) -> Result<(Vec<RunSummary>, String)> {
    let summaries = finished.iter().map(|(algo, seed, dir)| summarize(*algo, *seed, dir, &base.track)).collect::<Result<Vec<_>>>()?;
    let curves = curves.iter().map(|(algo, dir)| Ok((*algo, metrics::read(&dir.join("metrics.csv"))?))).collect::<Result<Vec<_>>>()?;
    plot::figure2(&curves, out)?;
    let md = summary_markdown(base, &summaries);
    Ok((summaries, md))
}

fn algos_of(runs: &[RunSummary]) -> Vec<Algo> {
    distinct(runs.iter().map(|r| r.algo))
}

/// Each algorithm once, in the order of first appearance (the grid runs
/// seed by seed, so the same algorithm comes back after the others).
pub fn distinct(algos: impl IntoIterator<Item = Algo>) -> Vec<Algo> {
    let mut seen: Vec<Algo> = Vec::new();
    for a in algos {
        if !seen.contains(&a) {
            seen.push(a);
        }
    }
    seen
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// `mean [lo, hi]` with the 95 % bootstrap interval, or `-`.
fn with_ci(v: &[f64], digits: usize) -> String {
    match metrics::bootstrap_mean_ci(v) {
        Some((lo, hi)) => format!("{:.digits$} [{lo:.digits$}, {hi:.digits$}]", mean(v)),
        None => "-".into(),
    }
}

/// 2 laps driven with |trackPos| <= 1 on every tick.
fn clean(e: &EvalResult) -> bool {
    e.laps >= 2 && e.off_track_ticks == 0
}

/// Flying laps of the clean 2-lap results among `evals`.
fn clean_flying_laps<'a>(evals: impl Iterator<Item = &'a EvalResult>) -> Vec<f64> {
    evals.filter(|e| clean(e)).filter_map(|e| e.lap_times.get(1).copied()).collect()
}

/// One 2-lap drive in a word: clean, off the track, or too slow (on the
/// track all along but short of 2 laps: it crawled or stopped).
fn verdict(e: Option<&EvalResult>) -> String {
    match e {
        Some(e) if clean(e) => "clean".to_string(),
        Some(e) => {
            let what = if e.off_track_ticks > 0 { "off" } else { "too slow" };
            format!("{what}, {} lap{}", e.laps, if e.laps == 1 { "" } else { "s" })
        }
        None => "-".into(),
    }
}

/// The summary tables, ready to paste.
pub fn summary_markdown(base: &TrainConfig, runs: &[RunSummary]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Comparison on {} ({} steps of {} ticks per run, env {})\n",
        base.track, base.steps, base.action_repeat.max(1), base.env
    );
    let _ = writeln!(md, "Means over seeds with 95 % bootstrap confidence intervals. Final return: mean training return over the last 10 % of the run; stable: that is at least 80 % of the run's best 10-episode mean. Policies driven by the runtime for 2 laps of {} without noise; clean: |trackPos| <= 1 on every tick.\n", base.track);
    let _ = writeln!(md, "| algorithm | seeds | final return | stable | final policy clean | its flying lap | eval-best clean | its flying lap | ticks to first clean eval | wall time |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for algo in algos_of(runs) {
        let rs: Vec<&RunSummary> = runs.iter().filter(|r| r.algo == algo).collect();
        let returns: Vec<f64> = rs.iter().map(|r| r.final_return).collect();
        let stable = rs.iter().filter(|r| r.stable()).count();
        let finals = clean_flying_laps(rs.iter().filter_map(|r| r.final_eval()));
        let bests = clean_flying_laps(rs.iter().filter_map(|r| r.best_eval.as_ref()));
        let with_best = rs.iter().filter(|r| r.best_eval.is_some()).count();
        let mut firsts: Vec<u64> = rs.iter().filter_map(|r| r.first_clean_eval).collect();
        firsts.sort();
        let first = if firsts.is_empty() { "never".to_string() } else { format!("{} (median of {})", firsts[firsts.len() / 2], firsts.len()) };
        let wall: Vec<f64> = rs.iter().map(|r| r.wall_s).collect();
        let n = rs.len();
        let _ = writeln!(
            md,
            "| {} | {n} | {} | {stable} of {n} | {} of {n} | {} | {} of {with_best} | {} | {first} | {:.0} s |",
            format!("{algo:?}").to_uppercase(),
            with_ci(&returns, 0),
            finals.len(),
            with_ci(&finals, 3),
            bests.len(),
            with_ci(&bests, 3),
            mean(&wall),
        );
    }
    let pick = |algo| runs.iter().filter(move |r: &&RunSummary| r.algo == algo);
    let (opgd, ddpg): (Vec<&RunSummary>, Vec<&RunSummary>) = (pick(Algo::Opgd).collect(), pick(Algo::Ddpg).collect());
    if !opgd.is_empty() && !ddpg.is_empty() {
        let _ = writeln!(md, "\nOPGD minus DDPG (95 % bootstrap interval of the difference of the means; lap times over the clean runs only):\n");
        let _ = writeln!(md, "| quantity | OPGD - DDPG |\n|---|---|");
        let diff = |a: &[f64], b: &[f64], digits: usize| match metrics::bootstrap_difference_ci(a, b) {
            Some((lo, hi)) => format!("{:.digits$} [{lo:.digits$}, {hi:.digits$}]", mean(a) - mean(b)),
            None => "- (no data on one side)".into(),
        };
        let returns = |rs: &[&RunSummary]| rs.iter().map(|r| r.final_return).collect::<Vec<_>>();
        let _ = writeln!(md, "| final return | {} |", diff(&returns(&opgd), &returns(&ddpg), 0));
        let finals = |rs: &[&RunSummary]| clean_flying_laps(rs.iter().filter_map(|r| r.final_eval()));
        let _ = writeln!(md, "| flying lap of the final policy, s | {} |", diff(&finals(&opgd), &finals(&ddpg), 3));
        let bests = |rs: &[&RunSummary]| clean_flying_laps(rs.iter().filter_map(|r| r.best_eval.as_ref()));
        let _ = writeln!(md, "| flying lap of the evaluation-best policy, s | {} |", diff(&bests(&opgd), &bests(&ddpg), 3));
    }
    let _ = writeln!(md, "\nEach run (final policy as exported, with its file's K; where it first left the track, as distance raced):\n");
    let _ = writeln!(md, "| algorithm | seed | final return | stable | final policy | its flying lap | left the track at | eval-best policy | f_grad relative error, last 10 % |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let by_algo = algos_of(runs).into_iter().flat_map(|algo| runs.iter().filter(move |r| r.algo == algo));
    for r in by_algo {
        let flying = r.final_eval().and_then(|e| e.lap_times.get(1)).map_or("-".into(), |t| format!("{t:.3} s"));
        let off_at = r.final_eval().and_then(|e| e.first_off_m).map_or("-".into(), |m| format!("{m:.0} m"));
        let rel_error = r.grad_rel_error.map_or("-".into(), |v| format!("{v:.3}"));
        let _ = writeln!(
            md,
            "| {} | {} | {:.0} | {} | {} | {flying} | {off_at} | {} | {rel_error} |",
            format!("{:?}", r.algo).to_uppercase(),
            r.seed,
            r.final_return,
            if r.stable() { "yes" } else { "no" },
            verdict(r.final_eval()),
            verdict(r.best_eval.as_ref()),
        );
    }
    let _ = writeln!(md, "\nFinal policies by refinement steps K through f_grad (OPGD only has f_grad):\n");
    let _ = writeln!(md, "| algorithm | K | clean 2-lap runs | mean flying lap of those | best lap | mean off-track ticks |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for algo in algos_of(runs) {
        let rs: Vec<&RunSummary> = runs.iter().filter(|r| r.algo == algo).collect();
        for k in REFINE_STEPS {
            let evals: Vec<&EvalResult> = rs.iter().filter_map(|r| r.eval.iter().find(|e| e.0 == k)).map(|e| &e.1).collect();
            if evals.is_empty() {
                continue;
            }
            let flying = clean_flying_laps(evals.iter().copied());
            let mean_flying = if flying.is_empty() { "-".into() } else { format!("{:.3} s", mean(&flying)) };
            let best = evals.iter().filter_map(|e| e.best_lap).reduce(f64::min).map_or("-".into(), |b| format!("{b:.3} s"));
            let off = evals.iter().map(|e| e.off_track_ticks as f64).sum::<f64>() / evals.len() as f64;
            let _ = writeln!(md, "| {} | {k} | {} of {} | {mean_flying} | {best} | {off:.0} |", format!("{algo:?}").to_uppercase(), flying.len(), evals.len());
        }
    }
    md
}

/// Redraws a `compare` folder's `reward.png` and `loss.png` from its runs'
/// `metrics.csv` (folders `TRACK__ALGO__SEED`), each run's `train.png`, and
/// (when the runs finished, with their `config.json` and `policy.model`)
/// `summary.md`.
pub fn replot(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut runs = Vec::new();
    let mut grid = Vec::new();
    let mut written = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(dir)?.collect::<std::io::Result<_>>()?;
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let name = entry.file_name().to_string_lossy().to_string();
        let parts: Vec<&str> = name.split("__").collect();
        let algo = parts.get(1).and_then(|a| <Algo as clap::ValueEnum>::from_str(a, true).ok());
        let seed = parts.get(2).and_then(|s| s.parse::<u64>().ok());
        if let (Some(algo), true) = (algo, entry.path().join("metrics.csv").is_file()) {
            runs.push((algo, plot::run_png(&entry.path())?));
            written.push(entry.path().join("train.png"));
            if let Some(seed) = seed.filter(|_| entry.path().join("policy.model").is_file()) {
                grid.push((algo, seed, entry.path()));
            }
        }
    }
    anyhow::ensure!(!runs.is_empty(), "{}: no TRACK__ALGO__SEED run folders with a metrics.csv", dir.display());
    plot::figure2(&runs, dir)?;
    written.extend([dir.join("reward.png"), dir.join("loss.png")]);
    // The order `compare` uses: by algorithm as listed in `Algo`, then seed.
    grid.sort_by_key(|(algo, seed, _)| (*algo as u8, *seed));
    if let Some((_, _, first)) = grid.first() {
        let base = crate::train::read_run_config(first)?;
        let summaries = grid.iter().map(|(algo, seed, run)| summarize(*algo, *seed, run, &base.track)).collect::<Result<Vec<_>>>()?;
        std::fs::write(dir.join("summary.md"), summary_markdown(&base, &summaries))?;
        written.push(dir.join("summary.md"));
    }
    Ok(written)
}
