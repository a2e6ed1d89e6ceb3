#!/usr/bin/env python3
"""Ranks policies by the generalist's selection rule, in the simulator.

    scripts/sim_tour.py --model generalist=models/generalist.model \\
                        --models-from runs/NAME/snapshots [--tracks A,B,C]

Every model drives 3 laps of every track alone in the embedded simulator
(`trainer eval`, the bot's brake floor). The rule (docs/RESULTS.md
section 12): clean on the most tracks first (no tick with |trackPos| > 1,
no damage, all laps done), then the least sum of the best laps over the
tracks; a model clean on every track is the pick. The default tracks are
the generalist's 14 training tracks: the held-out ones are never used to
choose (README, "Racing against TORCS's robots").

With --torcs (race_table.py's Markdown of the same models in TORCS, by
name: `--runs 1 --grid front --opponents none --no-sim`), it also counts
the drives where the simulator says what TORCS does, clean or not: how far
the rule can trust the simulator (docs/RESULTS.md section 17).

Markdown goes to stdout (and --out), progress to stderr.
"""

import argparse
import json
import subprocess
import sys

from policy_files import TRAINER, build, named_models

TRAINING_TRACKS = ("g-track-2,g-track-3,e-track-1,e-track-2,e-track-3,e-track-6,eroad,ruudskogen,"
                   "brondehach,alpine-2,street-1,wheel-1,wheel-2,ole-road-1")
LAPS = 3


def tour(model, tracks, brake_floor, env):
    cmd = [TRAINER, "eval", "--model", model, "--tracks", ",".join(tracks), "--laps", str(LAPS),
           "--max-ticks", "40000", "--json"]
    if brake_floor is not None:
        cmd += ["--brake-floor", str(brake_floor)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
    return [row["result"] for row in json.loads(out)]


def clean(r):
    return r["off_track_ticks"] == 0 and r["damage"] == 0 and r["laps"] == LAPS


def torcs_clean(paths):
    """{(policy, track): clean} from race_table.py's Markdown tables."""
    found = {}
    for path in paths:
        with open(path) as f:
            for line in f:
                cells = [c.strip() for c in line.strip().strip("|").split("|")]
                # | track | policy | TORCS best lap | spread | clean in TORCS | ...
                if len(cells) > 4 and cells[4] in ("yes", "no"):
                    found[(cells[1], cells[0])] = cells[4] == "yes"
    return found


def agreement(rows, tracks, torcs):
    """Markdown lines: per model, the drives where the simulator's clean or
    not is TORCS's, and the tracks where it is not."""
    lines = ["", "Clean in the simulator against clean in TORCS (+: clean in the simulator only, -: in TORCS only):",
             "", "| policy | clean in the simulator | clean in TORCS | agree | differ |", "|---|---|---|---|---|"]
    agree = total = 0
    for name, _, _, results in sorted(rows):
        # race_table.py names a --models-from file by its stem, this script by folder/stem.
        raced = name if any(n == name for n, _ in torcs) else name.split("/")[-1]
        pairs = [(t, clean(r), torcs[(raced, t)]) for t, r in zip(tracks, results) if (raced, t) in torcs]
        if not pairs:
            continue
        same = sum(sim == real for _, sim, real in pairs)
        differ = " ".join(t + ("+" if sim else "-") for t, sim, real in pairs if sim != real)
        lines.append(f"| {name} | {sum(sim for _, sim, _ in pairs)} | {sum(real for _, _, real in pairs)} | "
                     f"{same} of {len(pairs)} | {differ} |")
        agree += same
        total += len(pairs)
    lines += ["", f"The simulator agrees with TORCS on {agree} of {total} drives."]
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", action="append", default=[], metavar="NAME=FILE", help="a model (repeatable)")
    p.add_argument("--models-from", action="append", default=[], metavar="DIR",
                   help="also every DIR/*.model, named DIR's last folder/FILE (repeatable)")
    p.add_argument("--tracks", default=TRAINING_TRACKS, help="comma-separated tracks (default: the 14 training tracks)")
    p.add_argument("--brake-floor", type=float, help="trainer eval's --brake-floor (default: the bot's)")
    p.add_argument("--torcs", action="append", default=[], metavar="MD",
                   help="race_table.py's Markdown of these models in TORCS: also count where the simulator agrees (repeatable)")
    p.add_argument("--out", help="also write the Markdown here")
    a = p.parse_args()
    torcs = torcs_clean(a.torcs)
    models = named_models("sim_tour", a.model, a.models_from, tag_folders=True)
    tracks = a.tracks.split(",")
    env = build(["trainer"])

    rows = []
    for i, (name, path) in enumerate(models):
        print(f"sim_tour: {i + 1}/{len(models)} {name}", file=sys.stderr)
        results = tour(path, tracks, a.brake_floor, env)
        n_clean = sum(clean(r) for r in results)
        total = sum(r["best_lap"] for r in results if clean(r))
        rows.append((name, n_clean, total, results))
    rows.sort(key=lambda row: (-row[1], row[2]))

    def cell(r):
        if r["best_lap"] is None:
            return "no lap"
        t = f"{r['best_lap']:.2f}"
        return t if clean(r) else f"{t}*"

    lines = [
        f"The simulator, alone, {LAPS} laps per track"
        + (f", --brake-floor {a.brake_floor}" if a.brake_floor is not None else "")
        + ": best lap, s (* not clean: off the track, damage or laps left). Ranked by clean tracks,"
        " then the summed best laps of the clean ones.",
        "",
        "| policy | clean of " + str(len(tracks)) + " | summed best laps (clean) | " + " | ".join(tracks) + " |",
        "|---|---|---|" + "---|" * len(tracks),
    ]
    for name, n_clean, total, results in rows:
        lines.append(f"| {name} | {n_clean} | {total:.2f} | " + " | ".join(cell(r) for r in results) + " |")
    if rows and rows[0][1] == len(tracks):
        lines += ["", f"The pick: {rows[0][0]} (clean on all {len(tracks)}, {rows[0][2]:.2f} s)."]
    else:
        lines += ["", "No policy is clean on every track."]
    if torcs:
        lines += agreement(rows, tracks, torcs)
    md = "\n".join(lines) + "\n"
    sys.stdout.write(md)
    if a.out:
        with open(a.out, "w") as f:
            f.write(md)


if __name__ == "__main__":
    main()
