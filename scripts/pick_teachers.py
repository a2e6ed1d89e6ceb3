#!/usr/bin/env python3
"""Picks a distillation teacher per training track from a tour of candidates.

    scripts/sim_tour.py --models-from runs/cands --out runs/cands-tour.md
    scripts/pick_teachers.py --tour runs/cands-tour.md --models-from runs/cands \\
                             --fallback models/generalist.model --out runs/teachers

For each track of the tour (sim_tour.py's Markdown: 3 laps alone in the
simulator, * marks a drive that is not clean), the candidate with the
fastest clean best lap becomes TEACHERS/TRACK.model, the file that
`trainer train --teachers TEACHERS` reads for that track; a track nobody
drives cleanly gets --fallback. With --plans (`sim plan --tracks ...
--json`'s output: a planner's learned drives), the planner is a
candidate too: where its drive is clean and faster, TEACHERS/TRACK.plan
(its settings) teaches instead. Only the tracks toured are used, so with
sim_tour.py's default (the generalist's training tracks) no held-out
track ever chooses a teacher. Prints the pick per track.
"""

import argparse
import json
import os
import shutil
import sys


def cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def picks(tour):
    """{track: (candidate name, best lap) or None} from the tour's table."""
    lines = [l for l in tour.splitlines() if l.startswith("| ")]
    header = next((cells(l) for l in lines if cells(l)[0] == "policy"), None)
    if header is None:
        sys.exit("pick_teachers.py: no `| policy |` table in the tour (sim_tour.py's Markdown)")
    tracks = header[3:]
    best = {t: None for t in tracks}
    for line in lines:
        row = cells(line)
        if row[0] == "policy" or set(row[0]) <= set("-"):
            continue
        name = row[0].split("/")[-1]
        for track, lap in zip(tracks, row[3:]):
            if lap.endswith("*") or lap == "no lap":
                continue
            if best[track] is None or float(lap) < best[track][1]:
                best[track] = (name, float(lap))
    return best


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tour", required=True, help="sim_tour.py's Markdown of the candidates")
    p.add_argument("--models-from", required=True, help="the folder of the toured candidates' model files")
    p.add_argument("--fallback", required=True, help="the teacher of a track nobody drives cleanly")
    p.add_argument("--out", required=True, help="the teachers' folder to write (TRACK.model or TRACK.plan)")
    p.add_argument("--plans", help="`sim plan --json`'s output: the planner as a candidate")
    a = p.parse_args()
    if not os.path.isfile(a.fallback):
        sys.exit(f"pick_teachers.py: --fallback {a.fallback!r}: no such file")
    with open(a.tour) as f:
        best = picks(f.read())
    plans, settings = {}, None
    if a.plans:
        with open(a.plans) as f:
            planned = json.load(f)
        settings = planned["settings"]
        plans = {row["track"]: row["best_lap"] for row in planned["tracks"] if row["clean"]}
    os.makedirs(a.out, exist_ok=True)
    for track, pick in best.items():
        model, plan = os.path.join(a.out, f"{track}.model"), os.path.join(a.out, f"{track}.plan")
        for stale in (model, plan):
            if os.path.exists(stale):
                os.remove(stale)
        if track in plans and (pick is None or plans[track] < pick[1]):
            with open(plan, "w") as f:
                json.dump(settings, f)
            print(f"{track:>12}  the planner ({plans[track]:.2f} s" + (f", {pick[0]} {pick[1]:.2f} s)" if pick else ")"))
            continue
        source = a.fallback if pick is None else os.path.join(a.models_from, pick[0] + ".model")
        if not os.path.isfile(source):
            sys.exit(f"pick_teachers.py: {source}: the tour names a candidate that --models-from lacks")
        shutil.copyfile(source, model)
        print(f"{track:>12}  " + (f"{pick[0]} ({pick[1]:.2f} s)" if pick else f"none clean: {a.fallback}"))


if __name__ == "__main__":
    main()
