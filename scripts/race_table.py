#!/usr/bin/env python3
"""Races learned policies against TORCS's robots and prints the table.

    scripts/race_table.py --model specialist=models/g-track-1.model \\
                          --model generalist=models/generalist.model \\
                          [--tracks g-track-1,e-track-4,forza] [--runs 3] [--grid back]
    scripts/race_table.py --models-from runs/NAME/snapshots --tracks g-track-1 \\
                          --runs 1 --grid front --opponents none --no-sim

For every track: each model drives `--runs` races of 3 laps in real TORCS
(`torcs/race`, with berniw and inferno in car1-trb1, or --opponents), and 3
laps in the embedded simulator (`trainer eval`, alone; not with --no-sim).
The second form chooses among a run's snapshots (`trainer train
--snapshots`): each is raced in TORCS, and the fastest clean one is named
at the end.

A TORCS race's lap times move by a few tenths from run to run (the robot
answers in real time), so the table gives each model's best lap over the
runs and their spread (worst best lap minus best). Clean: every tick of
every run with |trackPos| <= 1 and no damage (max |trackPos| is the worst
tick of all runs). The robots' best laps are their best over every race on
the track (with --opponents none their columns are empty).

Markdown goes to stdout (and --out), progress to stderr. Needs `make setup
torcs`; the script builds bot and trainer (release).
"""

import argparse
import json
import os
import subprocess
import sys

from policy_files import ROOT, TRAINER, build, named_models

BOT = os.path.join(ROOT, "target", "release", "bot")
ROBOTS = ["berniw", "inferno"]


def torcs_race(track, model, grid, port, opponents, traffic_guard, brake_floor):
    cmd = [os.path.join(ROOT, "torcs", "race"), "--track", track, "--laps", "3", "--grid", grid,
           "--bot", BOT, "--port", str(port), "--json"]
    if not traffic_guard:
        cmd += ["--no-traffic-guard"]
    if brake_floor is not None:
        cmd += ["--brake-floor", str(brake_floor)]
    if opponents:
        cmd += ["--opponents", ",".join(opponents)]
    if model:
        cmd += ["--model", model]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        # A race that did not end cleanly (say, the bot gave up on a silent
        # server) counts as not finished, and the table goes on.
        print(f"race_table: {track}: torcs/race failed: {run.stderr.strip()[-300:]}", file=sys.stderr)
        return None
    return json.loads(run.stdout)


def sim_laps(track, model, brake_floor):
    cmd = [TRAINER, "eval", "--model", model, "--tracks", track, "--laps", "3", "--max-ticks", "40000", "--json"]
    if brake_floor is not None:
        cmd += ["--brake-floor", str(brake_floor)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    r = json.loads(out)[0]["result"]
    return r


def fmt(t):
    return "-" if t is None else f"{t:.3f}"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", action="append", default=[], metavar="NAME=FILE", help="a model to race (repeatable)")
    p.add_argument("--models-from", metavar="DIR", help="also race every DIR/*.model, named by its file name")
    p.add_argument("--opponents", default=",".join(ROBOTS),
                   help="comma-separated TORCS robots, or none (default berniw,inferno); the table has a column for each\n"
                        "and the policy's lap against the first")
    p.add_argument("--no-sim", action="store_true", help="TORCS only: no simulator laps")
    p.add_argument("--no-traffic-guard", action="store_true",
                   help="the bot sends the policy's action unchanged near other cars")
    p.add_argument("--brake-floor", type=float,
                   help="the bot's (and the simulator's) --brake-floor: a policy's brake under it counts as none (0: off)")
    p.add_argument("--tracks", default="g-track-1,e-track-4,forza", help="comma-separated torcs-data tracks")
    p.add_argument("--runs", type=int, default=3, help="TORCS races per model and track (default 3)")
    p.add_argument("--grid", choices=["front", "back"], default="back", help="where the SCR car starts (default back)")
    p.add_argument("--port", type=int, default=3601, help="UDP port of the SCR car")
    p.add_argument("--out", help="also write the Markdown here")
    a = p.parse_args()
    models = named_models("race_table", a.model, [a.models_from] if a.models_from else [], tag_folders=False)
    opponents = [] if a.opponents == "none" else a.opponents.split(",")
    build(["bot", "trainer"])

    lines = [
        f"TORCS 1.3.7 (SCR car on the {a.grid} of the grid, {' and '.join(opponents) or 'no robots'} in car1-trb1, "
        f"3 laps; {a.runs} races per model" + (", bot --no-traffic-guard" if a.no_traffic_guard else "")
        + (f", --brake-floor {a.brake_floor}" if a.brake_floor is not None else "") + ")"
        + ("" if a.no_sim else " and the embedded simulator (alone, 3 laps)") + ": best lap, s.",
        "",
        "| track | " + "".join(f"{r} | " for r in opponents) + "policy | TORCS best lap | "
        + (f"against {opponents[0]} | " if opponents else "")
        + "spread | clean in TORCS | damage | max \\|trackPos\\| | simulator best lap | simulator - TORCS |",
        "|---|" + "---|" * (len(opponents) + 8 + bool(opponents)),
    ]
    fastest_clean = {}
    tour = {name: [0, 0.0] for name, _ in models}  # per model: clean tracks, their best laps' sum
    for track in a.tracks.split(","):
        robots = {r: None for r in opponents}
        rows = []
        for name, path in models:
            bests, clean, worst_pos, damage = [], True, 0.0, 0
            for run in range(a.runs):
                print(f"race_table: {track}, {name}, race {run + 1} of {a.runs}", file=sys.stderr)
                race = torcs_race(track, path, a.grid, a.port, opponents, not a.no_traffic_guard, a.brake_floor)
                if race is None:
                    bests.append(None)
                    clean = False
                    continue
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
                worst_pos = max(worst_pos, race["bots"][0]["max_abs_track_pos"])
                damage = max(damage, ours["damage"] if ours else 0)
                clean &= finished and ours["damage"] == 0 and race["bots"][0]["max_abs_track_pos"] <= 1.0
            done = [b for b in bests if b is not None]
            best = min(done) if len(done) == len(bests) else None
            spread = max(done) - min(done) if best is not None else None
            if clean and best is not None:
                if track not in fastest_clean or best < fastest_clean[track][1]:
                    fastest_clean[track] = (name, best)
                tour[name][0] += 1
                tour[name][1] += best
            if a.no_sim:
                rows.append((name, best, spread, clean, damage, worst_pos, "-", "-"))
                continue
            sim = sim_laps(track, path, a.brake_floor)
            sim_best = min(sim["lap_times"]) if len(sim["lap_times"]) >= 3 else None
            gap = f"{100 * (sim_best - best) / best:+.2f} %" if best and sim_best else "-"
            sim_clean = sim["off_track_ticks"] == 0 and sim["damage"] == 0
            rows.append((name, best, spread, clean, damage, worst_pos, fmt(sim_best) + ("" if sim_clean else " (off the track)"), gap))
        # The first robot's best lap over the track's races is the yardstick.
        lead = robots[opponents[0]] if opponents else None
        for name, best, spread, clean, damage, worst_pos, sim_text, gap in rows:
            against = f"{100 * (best - lead) / lead:+.1f} % | " if best and lead else ("- | " if opponents else "")
            lines.append(f"| {track} | " + "".join(f"{fmt(robots[r])} | " for r in opponents) + f"{name} | {fmt(best)} | "
                         f"{against}{fmt(spread)} | {'yes' if clean else 'no'} | {damage:.0f} | {worst_pos:.2f} | {sim_text} | {gap} |")
    if len(models) > 1:
        lines.append("")
        for track in a.tracks.split(","):
            name, best = fastest_clean.get(track, (None, None))
            lines.append(f"Fastest clean on {track}: " + (f"{name}, {best:.3f} s" if name else "none"))
    tracks = a.tracks.split(",")
    if len(models) > 1 and len(tracks) > 1:
        # A policy for a set of tracks: clean on most of them, then the least time.
        ranked = sorted(tour.items(), key=lambda kv: (-kv[1][0], kv[1][1]))
        lines += ["", f"| policy | clean on (of {len(tracks)}) | their best laps, s |", "|---|---|---|"]
        lines += [f"| {name} | {n} | {total:.3f} |" for name, (n, total) in ranked]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
