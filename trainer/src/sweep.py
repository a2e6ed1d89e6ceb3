"""The Ray Tune driver of `trainer sweep` (embedded in the trainer binary,
written next to the sweep and run with the project's Python).

One Tune trial is one `trainer train` process with the trial's options; its
run folder is `run/` inside the trial's folder under the sweep's storage
path. Every episode row the trainer appends to `metrics.csv` is reported to
Tune as it is written, so Tune's schedulers (ASHA) can stop poor trials. A
restored sweep starts unfinished trials again with `--resume`: the trainer
continues from its checkpoint exactly, and the trial reports its rows from
the first again, each once (Tune restarts a trial that has no Tune
checkpoint with an empty history).

Usage: python driver.py SPEC.json (written by `trainer sweep`).
"""

import ctypes
import json
import math
import os
import signal
import subprocess
import sys
import time

import ray
from ray import tune

SPEC = json.load(open(sys.argv[1]))
METRICS = [
    "return", "critic_loss", "actor_loss", "orth_residual", "grad_loss",
    "length", "distance", "laps", "lap_time", "ticks", "wall_s", "q_estimate", "mc_return",
]


def end_with_parent():
    """The trainer dies with the Tune worker that started it (a trial that
    ASHA stops, or a sweep killed outright, leaves no training behind)."""
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def metrics_rows(path):
    """The complete rows of metrics.csv (a row being written has no newline yet)."""
    try:
        with open(path, newline="") as f:
            text = f.read()
    except FileNotFoundError:
        return []
    lines = text.split("\n")[:-1]
    if not lines:
        return []
    header = lines[0].split(",")
    return [dict(zip(header, line.split(","))) for line in lines[1:]]


def as_metrics(row):
    m = {"env_steps": int(row["step"]), "episode": int(row["episode"])}
    for key in METRICS:
        value = row.get(key, "")
        m[key] = float(value) if value else math.nan
    return m


def trial_args(config):
    """The `trainer train` options of one trial: the sweep's own, then the
    trial's (later options win)."""
    args = list(SPEC["base_args"])
    for key in sorted(config):
        value = config[key]
        if isinstance(value, bool):
            if value:
                args.append(f"--{key}")
        else:
            args += [f"--{key}", str(value)]
    return args


def trial(config):
    folder = os.path.join(SPEC["storage"], SPEC["name"], os.path.basename(tune.get_context().get_trial_dir()))
    run = os.path.join(folder, "run")
    os.makedirs(run, exist_ok=True)
    cmd = [SPEC["trainer"], "--threads", "1", *SPEC["global_args"], "train", "--quiet", "--resume", "--out", run, *trial_args(config)]
    with open(os.path.join(run, "trainer.log"), "ab") as log:
        # From the binary's folder (not Tune's working folder), so the model
        # file's provenance names the trainer's git revision.
        proc = subprocess.Popen(cmd, stdout=log, stderr=log, preexec_fn=end_with_parent, cwd=os.path.dirname(SPEC["trainer"]))
    sent = 0
    try:
        while True:
            done = proc.poll() is not None
            rows = metrics_rows(os.path.join(run, "metrics.csv"))
            # After a resume the trainer cuts metrics.csv back to its
            # checkpoint and writes the same rows again (exactly): rows
            # already sent are not sent twice.
            for row in rows[sent:]:
                tune.report(as_metrics(row))
            sent = max(sent, len(rows))
            if done:
                break
            time.sleep(0.2)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if proc.returncode != 0:
        with open(os.path.join(run, "trainer.log"), "rb") as f:
            tail = f.read()[-2000:].decode(errors="replace")
        raise RuntimeError(f"trainer failed ({proc.returncode}): {' '.join(cmd)}\n{tail}")


def space(value):
    """A sweep file's search space: {"uniform": [lo, hi]}, {"loguniform":
    [lo, hi]}, {"randint": [lo, hi]}, {"choice": [...]}."""
    (kind, arg), = value.items()
    return {"uniform": lambda: tune.uniform(*arg), "loguniform": lambda: tune.loguniform(*arg),
            "randint": lambda: tune.randint(*arg), "choice": lambda: tune.choice(arg)}[kind]()


def trial_name(t):
    c = t.config
    return f"{c.get('algo', 'algo')}__{c.get('track', 'track')}__seed{c.get('seed', 0)}__{t.trial_id}"


def main():
    if SPEC["address"]:
        ray.init(address=SPEC["address"], log_to_driver=False)
    else:
        ray.init(address="local", num_cpus=SPEC["num_cpus"], include_dashboard=False, log_to_driver=False)
    resources = {"cpu": SPEC["cpus_per_trial"], "gpu": SPEC["gpus_per_trial"]}
    trainable = tune.with_resources(trial, resources)
    path = os.path.join(SPEC["storage"], SPEC["name"])
    if SPEC["resume"] and tune.Tuner.can_restore(path):
        tuner = tune.Tuner.restore(path, trainable, resume_unfinished=True, resume_errored=True)
    else:
        param_space = {k: tune.grid_search(v) for k, v in SPEC["grid"].items()}
        param_space.update({k: space(v) for k, v in SPEC["spaces"].items()})
        scheduler = None
        if SPEC["scheduler"] == "asha":
            scheduler = tune.schedulers.ASHAScheduler(
                time_attr="env_steps", metric=SPEC["metric"], mode=SPEC["mode"],
                max_t=SPEC["max_steps"], grace_period=SPEC["grace_steps"], reduction_factor=2,
                # A trial that reaches the end finishes (exports its model).
                stop_last_trials=False)
        tuner = tune.Tuner(
            trainable,
            param_space=param_space,
            tune_config=tune.TuneConfig(num_samples=SPEC["samples"], scheduler=scheduler, trial_dirname_creator=trial_name),
            run_config=tune.RunConfig(name=SPEC["name"], storage_path=SPEC["storage"], verbose=1,
                                      failure_config=tune.FailureConfig(max_failures=0)),
        )
    results = tuner.fit()
    errors = [r.error for r in results if r.error]
    print(f"sweep: {len(results)} trials, {len(errors)} failed", flush=True)
    for e in errors:
        print(f"sweep: {e}", file=sys.stderr)
    sys.exit(1 if errors else 0)


if __name__ == "__main__":
    main()
