//! `trainer sweep` on a local Ray: a grid finishes with its summary and
//! plots, ASHA stops poor trials early, and a sweep killed mid-run and
//! restored completes every trial exactly once. Skipped (with a note) when
//! the project's Python has no Ray, unless OPGD_REQUIRE_RAY is set (`make
//! test`). The sweeps run one at a time: each starts a Ray of its own.

mod common;

use std::{
    collections::BTreeSet,
    path::Path,
    process::{Command, Stdio},
    sync::Mutex,
    time::{Duration, Instant},
};

use common::ScratchPath;

static ONE_RAY_AT_A_TIME: Mutex<()> = Mutex::new(());

fn ray_available() -> bool {
    let ok = Command::new(trainer::sweep::python()).args(["-c", "import ray.tune"]).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
    if !ok {
        assert!(std::env::var_os("OPGD_REQUIRE_RAY").is_none(), "OPGD_REQUIRE_RAY is set but {} cannot import ray.tune (make setup)", trainer::sweep::python().display());
        eprintln!("skipped: no Ray in {} (make setup installs it)", trainer::sweep::python().display());
    }
    ok
}

/// The right to start a sweep (one Ray at a time), or None without Ray.
fn one_ray() -> Option<std::sync::MutexGuard<'static, ()>> {
    let guard = ONE_RAY_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    ray_available().then_some(guard)
}

fn sweep_dir(name: &str) -> ScratchPath {
    ScratchPath::new("trainer-sweep", name)
}

/// A sweep of tiny runs on opgd-oval: `steps` steps, small networks, one
/// CPU per trial, two at a time.
fn sweep(out: &Path, steps: u64, extra: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_trainer"));
    cmd.args(["--cpu", "sweep", "--track", "opgd-oval", "--hidden", "32,32", "--max-episode-ticks", "400", "--learning-starts", "50", "--eval-every", "0"]);
    cmd.args(["--steps", &steps.to_string(), "--num-cpus", "2", "--out"]).arg(out).args(extra);
    cmd.stdout(Stdio::null()).stderr(Stdio::null());
    cmd
}

/// Episode numbers of a CSV with an `episode` column.
fn episodes(path: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let col = lines.next().unwrap().split(',').position(|c| c == "episode").expect("an episode column");
    lines.map(|l| l.split(',').nth(col).unwrap().parse::<f64>().unwrap() as u64).collect()
}

fn trials(out: &Path) -> Vec<trainer::sweep::Trial> {
    trainer::sweep::trials(out).unwrap()
}

#[test]
fn a_two_by_two_sweep_writes_the_summary_and_figure_2() {
    let Some(_ray) = one_ray() else { return };
    let out = sweep_dir("grid");
    let started = Instant::now();
    assert!(sweep(&out, 200, &["--algos", "opgd,ddpg", "--seeds", "2"]).status().unwrap().success());
    eprintln!("2 x 2 sweep: {:.1} s", started.elapsed().as_secs_f64());
    let all = trials(&out);
    assert_eq!(all.len(), 4);
    assert!(all.iter().all(|t| t.finished), "every trial ran to its policy.model");
    let grid: BTreeSet<(String, u64)> = all.iter().map(|t| (format!("{:?}", t.config.algo), t.config.seed)).collect();
    assert_eq!(grid.len(), 4, "{grid:?}");
    // Every row the trainer wrote reached Tune, once.
    for t in &all {
        assert_eq!(episodes(&t.dir.join("metrics.csv")), episodes(&t.dir.parent().unwrap().join("progress.csv")), "{}", t.dir.display());
        assert_eq!(t.config.agent.hidden, vec![32, 32], "the shared options reach every trial");
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| OPGD | 2 |") && summary.contains("| DDPG | 2 |"), "{summary}");
    for png in ["reward.png", "loss.png"] {
        assert!(std::fs::metadata(out.join(png)).unwrap().len() > 1000, "{png}");
    }
}

#[test]
fn asha_stops_poor_trials_early() {
    let Some(_ray) = one_ray() else { return };
    let out = sweep_dir("asha");
    std::fs::create_dir_all(&out).unwrap();
    // Half the trials cut every episode at 20 ticks and ASHA compares
    // episode lengths, so those are the poor ones whatever the learning
    // does: every episode starts from the grid (no random starts) and no
    // car leaves the track within 20 ticks of a standing start. 4,000 steps
    // take seconds, long enough for Tune's stop to reach a trial cut at a
    // rung of 100 or 200 steps (a whole run of 400 steps took 0.4 s on CI,
    // over before the stop arrived).
    let file = sweep_dir("asha.toml");
    std::fs::write(&file, "[grid]\nmax_episode_ticks = [400, 20]\nseed = [0, 1, 2]\n").unwrap();
    let args = ["--algos", "ddpg", "--file", file.to_str().unwrap(), "--random-starts", "0", "--scheduler", "asha", "--metric", "length", "--grace-steps", "100"];
    let steps = 4000;
    assert!(sweep(&out, steps, &args).status().unwrap().success());
    let all = trials(&out);
    assert_eq!(all.len(), 6);
    let short = |t: &&trainer::sweep::Trial| t.config.max_episode_ticks == 20;
    // The step of a trial's last reported row.
    let last_step = |t: &trainer::sweep::Trial| -> u64 {
        let rows = std::fs::read_to_string(t.dir.join("metrics.csv")).unwrap();
        rows.lines().last().unwrap().split(',').next().unwrap().parse().unwrap_or(0)
    };
    // The first trial at a rung has nothing to be compared with, so the
    // first short-episode trial may run on (and be cut at a later rung);
    // the later ones meet a longer trial's length at the first rungs and
    // are cut there. The first long trial leads the others to every rung,
    // so it meets only short lengths and runs to the end.
    let cut_early = all.iter().filter(short).filter(|t| !t.finished && last_step(t) <= steps / 4).count();
    assert!(cut_early >= 2, "ASHA cut {cut_early} of the 3 short-episode trials within the first quarter of the run");
    assert!(all.iter().any(|t| !short(&t) && t.finished), "no long-episode trial ran to its policy.model");
    for t in all.iter().filter(|t| !t.finished) {
        assert!(last_step(t) >= 100, "{}: a stopped trial reached a rung (100 steps at the least) before it was stopped", t.dir.display());
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("stopped early by the scheduler"), "{summary}");
}

#[test]
fn a_sweep_killed_mid_run_and_restored_completes_every_trial_once() {
    let Some(_ray) = one_ray() else { return };
    let out = sweep_dir("restore");
    let steps = 1500;
    let args = ["--algos", "ddpg", "--seeds", "3", "--checkpoint-every", "100"];
    let mut first = sweep(&out, steps, &args);
    std::os::unix::process::CommandExt::process_group(&mut first, 0);
    let mut child = first.spawn().unwrap();
    // Kill the whole sweep (trainer, Ray, every trial) once a trial is well
    // into its run.
    let deadline = Instant::now() + Duration::from_secs(240);
    let into_run = || trials(&out).iter().any(|t| std::fs::read_to_string(t.dir.join("metrics.csv")).is_ok_and(|m| m.lines().count() > 4));
    while !(out.join(trainer::sweep::EXPERIMENT).is_dir() && into_run()) {
        assert!(Instant::now() < deadline, "no trial got going");
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended before it was killed");
        std::thread::sleep(Duration::from_millis(200));
    }
    // SAFETY: a plain signal to the process group the child leads.
    unsafe { libc::kill(-(child.id() as i32), libc::SIGKILL) };
    child.wait().unwrap();
    assert!(trials(&out).iter().any(|t| !t.finished), "the kill left trials unfinished");

    assert!(sweep(&out, steps, &[&args[..], &["--resume"]].concat()).status().unwrap().success(), "the restored sweep failed");
    let all = trials(&out);
    assert_eq!(all.len(), 3);
    for t in &all {
        assert!(t.finished, "{} did not finish", t.dir.display());
        let rows = episodes(&t.dir.join("metrics.csv"));
        assert_eq!(rows, (0..rows.len() as u64).collect::<Vec<_>>(), "metrics.csv of {}: every episode once", t.dir.display());
        let reported = episodes(&t.dir.parent().unwrap().join("progress.csv"));
        assert_eq!(reported, rows, "Tune has every row of {} once", t.dir.display());
    }
    // The restored trials continued exactly: the same as one uninterrupted run.
    let whole = sweep_dir("restore-whole");
    let config = serde_json::to_vec(&all[0].config).unwrap();
    std::fs::create_dir_all(&whole).unwrap();
    std::fs::write(whole.join("run.json"), config).unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["--cpu", "train-config", "--config"])
        .arg(whole.join("run.json"))
        .arg("--out")
        .arg(whole.join("run"))
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(std::fs::read(whole.join("run/policy.model")).unwrap(), std::fs::read(all[0].dir.join("policy.model")).unwrap());
}
