//! `trainer sweep`: a grid (and search spaces) of `trainer train` runs on Ray
//! Tune, locally or on a Ray cluster, summarised like `trainer compare`.
//!
//! The Rust side owns what the runs mean: the grid from the command line or
//! a sweep file, the trainer's options for each trial, and the summary and
//! Figure 2 read back from the trials' run folders (the same code as
//! `compare`). The Python side ([`DRIVER`], run with the project's `.venv`)
//! owns only the scheduling: Tune trials, reporting, ASHA, restore.

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
    process::Command,
};

use anyhow::{bail, ensure, Context, Result};
use serde::Serialize;
use serde_json::Value;

use crate::{
    compare::{self, RunSummary},
    train::{Algo, TrainConfig},
};

/// The Ray Tune driver, written into the sweep folder at run time.
pub const DRIVER: &str = include_str!("sweep.py");

/// The experiment's folder name under the storage path.
pub const EXPERIMENT: &str = "sweep";

/// A sweep file's content: `[grid]` lists every value of an option (a Tune
/// grid search); `[space]` draws an option from a distribution each sample.
/// Keys are `trainer train` option names (`algo`, `seed`, `track`,
/// `lr-actor`, ...).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepFile {
    /// Option -> every value to try.
    pub grid: BTreeMap<String, Vec<Value>>,
    /// Option -> `{uniform = [lo, hi]}`, `{loguniform = [lo, hi]}`,
    /// `{randint = [lo, hi]}` or `{choice = [...]}`.
    pub space: BTreeMap<String, Value>,
}

/// Reads a sweep file, TOML or JSON (by its extension).
pub fn read_sweep_file(path: &Path) -> Result<SweepFile> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read the sweep file {}", path.display()))?;
    let value: Value = if path.extension().is_some_and(|e| e == "json") {
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?
    } else {
        toml::from_str(&text).with_context(|| format!("{}: not TOML", path.display()))?
    };
    let Value::Object(top) = value else { bail!("{}: a table with [grid] and/or [space] expected", path.display()) };
    let mut file = SweepFile::default();
    for (section, content) in top {
        let Value::Object(entries) = content else { bail!("{}: [{section}] is not a table", path.display()) };
        for (key, v) in entries {
            ensure!(key.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'), "{}: `{key}` is not an option name", path.display());
            let key = key.replace('_', "-");
            match section.as_str() {
                "grid" => {
                    let Value::Array(values) = v else { bail!("{}: grid.{key} must be a list of values", path.display()) };
                    ensure!(!values.is_empty(), "{}: grid.{key} is empty", path.display());
                    file.grid.insert(key, values);
                }
                "space" => {
                    let ok = matches!(&v, Value::Object(o) if o.len() == 1
                        && o.iter().all(|(k, a)| ["uniform", "loguniform", "randint", "choice"].contains(&k.as_str()) && a.is_array()));
                    ensure!(ok, "{}: space.{key} must be one of {{uniform|loguniform|randint = [lo, hi]}}, {{choice = [...]}}", path.display());
                    file.space.insert(key, v);
                }
                other => bail!("{}: unknown section [{other}] (expected [grid] or [space])", path.display()),
            }
        }
    }
    Ok(file)
}

/// What the driver needs (written as `OUT/.sweep/spec.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Spec {
    /// The trainer binary every trial runs.
    pub trainer: PathBuf,
    /// Options before the subcommand (`--cpu`).
    pub global_args: Vec<String>,
    /// `trainer train` options shared by every trial.
    pub base_args: Vec<String>,
    /// Grid axes (option -> values).
    pub grid: BTreeMap<String, Vec<Value>>,
    /// Search spaces (option -> distribution).
    pub spaces: BTreeMap<String, Value>,
    /// Samples of the grid (random search over `spaces`).
    pub samples: usize,
    /// `fifo` or `asha`.
    pub scheduler: String,
    /// The metric ASHA compares (a `metrics.csv` column) and its direction.
    pub metric: String,
    /// `max` or `min`.
    pub mode: String,
    /// Steps of every trial (ASHA's max_t) and before ASHA may stop one.
    pub max_steps: u64,
    /// Steps a trial runs before ASHA may stop it.
    pub grace_steps: u64,
    /// Ray cluster address (`auto`, `ray://...`); none: a local Ray.
    pub address: Option<String>,
    /// CPUs of the local Ray.
    pub num_cpus: usize,
    /// Resources per trial.
    pub cpus_per_trial: f64,
    /// GPUs per trial (fractions share a GPU).
    pub gpus_per_trial: f64,
    /// Tune's storage path (absolute): trials land in `STORAGE/sweep/`.
    pub storage: PathBuf,
    /// Experiment name.
    pub name: String,
    /// Restore an interrupted sweep.
    pub resume: bool,
}

/// The Python that runs the driver: `$OPGD_PYTHON`, else the project's
/// `.venv` (next to the workspace this binary was built from), else
/// `python3` from PATH.
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("OPGD_PYTHON") {
        return p.into();
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    if venv.exists() {
        return venv;
    }
    "python3".into()
}

/// Runs the sweep: the driver under Ray Tune, then the summary.
pub fn run(spec: &Spec) -> Result<Vec<RunSummary>> {
    let meta = spec.storage.join(".sweep");
    std::fs::create_dir_all(&meta).with_context(|| format!("cannot create {}", meta.display()))?;
    let (driver, spec_path) = (meta.join("driver.py"), meta.join("spec.json"));
    std::fs::write(&driver, DRIVER)?;
    std::fs::write(&spec_path, serde_json::to_vec_pretty(spec)?)?;
    let py = python();
    let status = Command::new(&py)
        .arg(&driver)
        .arg(&spec_path)
        .status()
        .with_context(|| format!("cannot run {} (make setup installs Ray into .venv; or set OPGD_PYTHON)", py.display()))?;
    ensure!(status.success(), "sweep: the Ray Tune driver failed ({status}); trials' logs: {}/{EXPERIMENT}/*/run/trainer.log", spec.storage.display());
    finish(&spec.storage)
}

/// A trial's run folder read back: algorithm, seed, track, folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Trial {
    /// Its config as the trainer wrote it.
    pub config: TrainConfig,
    /// The run folder.
    pub dir: PathBuf,
    /// Ran to the end (has its `policy.model`); not stopped early.
    pub finished: bool,
}

/// Every trial's run folder under `storage/sweep/`, in name order.
pub fn trials(storage: &Path) -> Result<Vec<Trial>> {
    let root = storage.join(EXPERIMENT);
    let mut found = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(&root).with_context(|| format!("no sweep at {}", root.display()))?.collect::<std::io::Result<_>>()?;
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let dir = entry.path().join("run");
        let Ok(text) = std::fs::read_to_string(dir.join("config.json")) else { continue };
        let config: TrainConfig = serde_json::from_str(&text).with_context(|| format!("{}: bad config.json", dir.display()))?;
        let finished = dir.join("policy.model").is_file();
        found.push(Trial { config, dir, finished });
    }
    Ok(found)
}

/// Writes `summary.md` and Figure 2 for a sweep: per track (in a folder of
/// its own when there are several), the finished trials grouped by
/// algorithm, as `compare` does.
pub fn finish(storage: &Path) -> Result<Vec<RunSummary>> {
    let all = trials(storage)?;
    ensure!(!all.is_empty(), "{}: the sweep has no trial run folders", storage.display());
    let mut tracks: Vec<String> = all.iter().map(|t| t.config.track.clone()).collect();
    tracks.sort();
    tracks.dedup();
    let mut summaries = Vec::new();
    let mut md = String::new();
    for track in &tracks {
        let mut here: Vec<&Trial> = all.iter().filter(|t| &t.config.track == track).collect();
        // The order `compare` uses: by algorithm as listed in `Algo`, then seed.
        here.sort_by_key(|t| (t.config.algo as u8, t.config.seed));
        let out = if tracks.len() == 1 { storage.to_path_buf() } else { storage.join(track) };
        std::fs::create_dir_all(&out)?;
        let finished: Vec<(Algo, u64, PathBuf)> = here.iter().filter(|t| t.finished).map(|t| (t.config.algo, t.config.seed, t.dir.clone())).collect();
        let curves: Vec<(Algo, PathBuf)> = here.iter().map(|t| (t.config.algo, t.dir.clone())).collect();
        let base = &here[0].config;
        let (runs, text) = compare::summarize_runs(base, &finished, &curves, &out)?;
        md += &text;
        let stopped = here.len() - finished.len();
        if stopped > 0 {
            md += &format!("\n{stopped} of {} trials on {track} stopped early by the scheduler: in the curves, not in the tables.\n", here.len());
        }
        md += "\n";
        summaries.extend(runs);
    }
    std::fs::write(storage.join("summary.md"), &md)?;
    Ok(summaries)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("sweep-test-{}-{name}", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_toml_sweep_file_names_grid_and_spaces() {
        let p = file("a.toml", "[grid]\nalgo = [\"opgd\", \"ddpg\"]\nseed = [0, 1]\n[space]\nlr_actor = { loguniform = [1e-5, 1e-3] }\n");
        let f = read_sweep_file(&p).unwrap();
        assert_eq!(f.grid["algo"], vec![Value::from("opgd"), Value::from("ddpg")]);
        assert_eq!(f.grid["seed"].len(), 2);
        assert!(f.space["lr-actor"]["loguniform"].is_array());
        let j = file("a.json", r#"{"grid": {"track": ["opgd-oval"]}}"#);
        assert_eq!(read_sweep_file(&j).unwrap().grid["track"], vec![Value::from("opgd-oval")]);
    }

    #[test]
    fn bad_sweep_files_say_what_is_wrong() {
        for (text, says) in [
            ("[grid]\nseed = 3\n", "must be a list"),
            ("[grid]\nseed = []\n", "is empty"),
            ("[space]\nlr = { normal = [0, 1] }\n", "must be one of"),
            ("[gird]\nseed = [1]\n", "unknown section"),
            ("seed = [1]\n", "is not a table"),
            ("[grid\n", "not TOML"),
        ] {
            let err = format!("{:#}", read_sweep_file(&file("bad.toml", text)).unwrap_err());
            assert!(err.contains(says), "{text:?}: {err}");
        }
    }
}
