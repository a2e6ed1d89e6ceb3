#!/usr/bin/env python3
"""Races learned policies against TORCS's robots and prints the table.

    scripts/race_table.py --model specialist=models/g-track-1.model \\
                          --model generalist=models/generalist.model \\
                          [--tracks g-track-1,e-track-4,forza] [--runs 3] [--grid back]

For every track: each model drives `--runs` races of 3 laps in real TORCS
(`torcs/race`, with berniw and inferno in car1-trb1), and 3 laps in the
embedded simulator (`trainer eval`, alone). A TORCS race's lap times move by
a few tenths from run to run (the robot answers in real time), so the table
gives each model's best lap over the runs and their spread (worst best lap
minus best). Clean: every tick of every run with |trackPos| <= 1 and no
damage. The robots' best laps are their best over every race on the track.

Markdown goes to stdout (and --out), progress to stderr. Needs `make setup
torcs`; the script builds bot and trainer (release).
"""

import argparse
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BOT = os.path.join(ROOT, "target", "release", "bot")
TRAINER = os.path.join(ROOT, "target", "release", "trainer")
ROBOTS = ["berniw", "inferno"]


def torcs_race(track, model, grid, port):
    cmd = [os.path.join(ROOT, "torcs", "race"), "--track", track, "--laps", "3", "--opponents", ",".join(ROBOTS),
           "--grid", grid, "--bot", BOT, "--port", str(port), "--json"]
    if model:
        cmd += ["--model", model]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def sim_laps(track, model):
    cmd = [TRAINER, "eval", "--model", model, "--tracks", track, "--laps", "3", "--max-ticks", "40000", "--json"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    r = json.loads(out)[0]["result"]
    return r


def fmt(t):
    return "-" if t is None else f"{t:.3f}"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", action="append", default=[], metavar="NAME=FILE", help="a model to race (repeatable)")
    p.add_argument("--tracks", default="g-track-1,e-track-4,forza", help="comma-separated torcs-data tracks")
    p.add_argument("--runs", type=int, default=3, help="TORCS races per model and track (default 3)")
    p.add_argument("--grid", choices=["front", "back"], default="back", help="where the SCR car starts (default back)")
    p.add_argument("--port", type=int, default=3601, help="UDP port of the SCR car")
    p.add_argument("--out", help="also write the Markdown here")
    a = p.parse_args()
    models = []
    for spec in a.model:
        name, _, path = spec.partition("=")
        if not path or not os.path.exists(path):
            sys.exit(f"race_table: --model {spec!r}: give NAME=FILE of an existing model file")
        models.append((name, path))
    if not models:
        sys.exit("race_table: give at least one --model NAME=FILE")
    # The trainer links libtorch from the project's .venv (`make setup`), as the Makefile builds it.
    venv = os.path.join(ROOT, ".venv")
    env = dict(os.environ, VIRTUAL_ENV=venv, LIBTORCH_USE_PYTORCH="1",
               PATH=os.path.join(venv, "bin") + os.pathsep + os.environ.get("PATH", ""))
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "bot", "-p", "trainer"], check=True, cwd=ROOT, env=env)

    lines = [
        f"TORCS 1.3.7 (SCR car on the {a.grid} of the grid, berniw and inferno in car1-trb1, 3 laps; "
        f"{a.runs} races per model) and the embedded simulator (alone, 3 laps): best lap, s.",
        "",
        "| track | berniw | inferno | policy | TORCS best lap | spread | clean in TORCS | simulator best lap | simulator - TORCS |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for track in a.tracks.split(","):
        robots = {r: None for r in ROBOTS}
        rows = []
        for name, path in models:
            bests, clean = [], True
            for run in range(a.runs):
                print(f"race_table: {track}, {name}, race {run + 1} of {a.runs}", file=sys.stderr)
                race = torcs_race(track, path, a.grid, a.port)
                for r in race["results"]:
                    if r["module"] in robots and r["best_lap_s"] > 0:
                        best = robots[r["module"]]
                        robots[r["module"]] = r["best_lap_s"] if best is None else min(best, r["best_lap_s"])
                # Laps and best lap from TORCS's results: the race can end
                # (***shutdown***) before the bot sees its last lap's time.
                # TORCS's damage is the car's final one, so it covers the bot's.
                ours = next((r for r in race["results"] if r["module"] == "scr"), None)
                finished = ours is not None and ours["laps"] >= 3 and ours["best_lap_s"] > 0
                bests.append(ours["best_lap_s"] if finished else None)
                clean &= finished and ours["damage"] == 0 and race["bots"][0]["max_abs_track_pos"] <= 1.0
            sim = sim_laps(track, path)
            sim_best = min(sim["lap_times"]) if len(sim["lap_times"]) >= 3 else None
            done = [b for b in bests if b is not None]
            best = min(done) if len(done) == len(bests) else None
            spread = max(done) - min(done) if best is not None else None
            gap = f"{100 * (sim_best - best) / best:+.2f} %" if best and sim_best else "-"
            sim_clean = sim["off_track_ticks"] == 0 and sim["damage"] == 0
            rows.append((name, best, spread, clean, sim_best, sim_clean, gap))
        for name, best, spread, clean, sim_best, sim_clean, gap in rows:
            sim_text = fmt(sim_best) + ("" if sim_clean else " (off the track)")
            lines.append(f"| {track} | {fmt(robots['berniw'])} | {fmt(robots['inferno'])} | {name} | {fmt(best)} | "
                         f"{fmt(spread)} | {'yes' if clean else 'no'} | {sim_text} | {gap} |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
