#!/usr/bin/env python3
"""Where one car's lap gains on another's, from a TORCS race's telemetry.

    SCR_TELEMETRY_CARS=cars.txt torcs/race --track g-track-2 --opponents berniw,inferno \\
        --grid back --model models/generalist.model
    scripts/lap_compare.py cars.txt [--lead berniw] [--car scr] [--sector 100] [--svg speed.svg]

The SCR robot writes every car's distance, speed and commands per tick
(torcs/scr/scr.cpp, `SCR_TELEMETRY_CARS`). This takes each of the two cars'
fastest complete lap, puts them side by side along the track and prints, per
sector of --sector metres, each one's time, the difference and what each
did there (lowest and highest speed, how long on the brakes, the throttle):
the sectors that cost the most say whether a lap is lost under braking, in
the corners or on the straights. --svg draws both speeds and the running
difference along the lap.
"""
import argparse
import bisect
import sys


def read(path):
    names, rows = {}, {}
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                _, index, module, *name = line.split()
                names[int(index)] = (module, " ".join(name))
                continue
            t, j, laps, dist, speed, pos, accel, brake, gear, rpm = line.split()
            rows.setdefault(int(j), []).append(
                (float(t), int(laps), float(dist), float(speed), float(pos), float(accel), float(brake), int(gear)))
    return names, rows


def fastest_lap(ticks):
    """The ticks of the car's fastest complete lap, and its time."""
    starts = {}
    for i, tick in enumerate(ticks):
        starts.setdefault(tick[1], i)
    best = None
    for lap in sorted(starts):
        if lap < 1 or lap + 1 not in starts:
            continue
        begin, end = starts[lap], starts[lap + 1]
        time = ticks[end][0] - ticks[begin][0]
        if best is None or time < best[1]:
            best = (ticks[begin:end + 1], time)
    return best


def along(lap, length):
    """Distance along the lap from its start line (monotonic), per tick."""
    out, last, turns = [], None, 0.0
    for tick in lap:
        d = tick[2]
        if last is not None and d < last - length / 2:
            turns += length
        out.append(d + turns)
        last = d
    # The first tick sits just before the line: the lap starts at 0.
    first = out[0]
    if first > length / 2:
        out = [d - length for d in out]
    return out


def time_at(dists, times, d):
    i = min(max(bisect.bisect_left(dists, d), 1), len(dists) - 1)
    d0, d1 = dists[i - 1], dists[i]
    w = 0.0 if d1 == d0 else (d - d0) / (d1 - d0)
    return times[i - 1] + w * (times[i] - times[i - 1])


def sector_stats(lap, dists, lo, hi):
    inside = [t for t, d in zip(lap, dists) if lo <= d < hi]
    if not inside:
        return None
    kmh = [t[3] * 3.6 for t in inside]
    dt = 0.02
    return min(kmh), max(kmh), sum(dt for t in inside if t[6] > 0.05), sum(t[5] for t in inside) / len(inside)


def pick(names, rows, who):
    for j, (module, name) in names.items():
        if who in (module, name) and j in rows:
            return j
    sys.exit(f"lap_compare: no car {who!r} in the file (cars: {', '.join(m for m, _ in names.values())})")


def svg(path, length, lead, car, lead_name, car_name):
    w, h, pad = 900, 420, 40
    top = max(max(s for _, s in lead), max(s for _, s in car)) * 1.05
    x = lambda d: pad + (w - 2 * pad) * d / length
    y = lambda v: h - pad - (h - 2 * pad) * v / top

    def line(points, colour):
        return (f'<polyline fill="none" stroke="{colour}" stroke-width="1.2" points="'
                + " ".join(f"{x(d):.1f},{y(v):.1f}" for d, v in points) + '"/>')

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
             f'<rect width="{w}" height="{h}" fill="white"/>',
             line(lead, "#1f77b4"), line(car, "#d62728"),
             f'<text x="{pad}" y="20" fill="#1f77b4">{lead_name}</text>',
             f'<text x="{pad + 200}" y="20" fill="#d62728">{car_name}</text>',
             f'<text x="{w / 2}" y="{h - 8}" text-anchor="middle">distance from the start, m (lap {length:.0f} m)</text>',
             f'<text x="12" y="{h / 2}" transform="rotate(-90 12 {h / 2})" text-anchor="middle">speed, km/h</text>']
    for v in range(0, int(top), 50):
        parts.append(f'<line x1="{pad}" x2="{w - pad}" y1="{y(v):.1f}" y2="{y(v):.1f}" stroke="#ddd"/>'
                     f'<text x="{pad - 4}" y="{y(v) + 4:.1f}" text-anchor="end">{v}</text>')
    parts.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", help="SCR_TELEMETRY_CARS file of one race")
    p.add_argument("--lead", default="berniw", help="the faster car's module or driver name (default berniw)")
    p.add_argument("--car", default="scr", help="the car to compare with it (default scr)")
    p.add_argument("--sector", type=float, default=100.0, help="sector length, m (default 100)")
    p.add_argument("--top", type=int, default=8, help="also list the N sectors that cost the most (default 8)")
    p.add_argument("--svg", help="write both speeds along the lap to this SVG file")
    a = p.parse_args()
    names, rows = read(a.file)
    laps = {}
    for who in (a.lead, a.car):
        found = fastest_lap(rows[pick(names, rows, who)])
        if found is None:
            sys.exit(f"lap_compare: {who} has no complete lap in {a.file}")
        laps[who] = found
    # The track's length: the largest distance from the start seen.
    length = max(t[2] for who in laps for t in laps[who][0])
    dists = {who: along(laps[who][0], length) for who in laps}
    times = {who: [t[0] - laps[who][0][0][0] for t in laps[who][0]] for who in laps}
    print(f"{a.lead}: {laps[a.lead][1]:.3f} s; {a.car}: {laps[a.car][1]:.3f} s "
          f"({100 * (laps[a.car][1] - laps[a.lead][1]) / laps[a.lead][1]:+.1f} %); lap {length:.0f} m\n")
    print(f"| sector, m | {a.lead}, s | {a.car}, s | lost, s | running, s | {a.lead} km/h min-max, brake s, throttle "
          f"| {a.car} km/h min-max, brake s, throttle |")
    print("|---|---|---|---|---|---|---|")
    rows_out, running, lo = [], 0.0, 0.0
    while lo < length:
        hi = min(lo + a.sector, length)
        span = {who: time_at(dists[who], times[who], min(hi, dists[who][-1])) - time_at(dists[who], times[who], max(lo, 0.0))
                for who in laps}
        lost = span[a.car] - span[a.lead]
        running += lost
        stats = {who: sector_stats(laps[who][0], dists[who], lo, hi) for who in laps}
        text = {who: "-" if s is None else f"{s[0]:.0f}-{s[1]:.0f}, {s[2]:.2f}, {s[3]:.2f}" for who, s in stats.items()}
        rows_out.append((lo, hi, lost))
        print(f"| {lo:.0f}-{hi:.0f} | {span[a.lead]:.2f} | {span[a.car]:.2f} | {lost:+.2f} | {running:+.2f} | "
              f"{text[a.lead]} | {text[a.car]} |")
        lo = hi
    worst = sorted(rows_out, key=lambda r: -r[2])[:a.top]
    print(f"\nThe {len(worst)} sectors that cost {a.car} the most: "
          + ", ".join(f"{lo:.0f}-{hi:.0f} m ({lost:+.2f} s)" for lo, hi, lost in worst)
          + f"; together {sum(r[2] for r in worst):+.2f} of {running:+.2f} s.")
    if a.svg:
        speed = {who: [(d, t[3] * 3.6) for d, t in zip(dists[who], laps[who][0])] for who in laps}
        svg(a.svg, length, speed[a.lead], speed[a.car], a.lead, a.car)


if __name__ == "__main__":
    main()
