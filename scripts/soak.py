#!/usr/bin/env python3
"""Long runs that tests are too short for; prints what the README reports.

  scripts/soak.py sim [--ticks 1000000]     sim serve + bot for that many ticks:
      resident memory of both at the start and the end, ticks/s every 5 s
      (the server's --progress-s), what the bot and the server dropped.
  scripts/soak.py torcs [--restarts 100]    torcs/race --serve with a client
      asking for a restart (meta 1) every 200 ticks: every restart answered;
      resident memory and open files of torcs-bin and of torcs/race after
      the first restart and after the last.

Uses target/debug/{sim,bot} and the restart_soak example (built first).
"""
import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def build(*args):
    subprocess.run(["cargo", "build", "-q", *args], cwd=ROOT, check=True)


def soak_sim(a):
    build("-p", "sim", "-p", "bot")
    port = str(a.port)
    server = subprocess.Popen([f"{ROOT}/target/debug/sim", "serve", "--track", a.track, "--laps", "1000000",
                               "--max-ticks", str(a.ticks), "--port", port, "--json", "--progress-s", "5"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    bot = subprocess.Popen([f"{ROOT}/target/debug/bot", "--server", f"127.0.0.1:{port}", "--json"],
                           stdout=subprocess.PIPE, text=True)
    rates, memory = [], []  # ticks/s every 5 s; (server, bot) resident KiB then
    for line in server.stderr:
        if line.startswith("tick "):
            rates.append(float(line.split(": ")[1].split()[0]))
            try:
                memory.append((rss_kib(server.pid), rss_kib(bot.pid)))
            except OSError:
                pass
    report = json.loads(server.stdout.read())
    server.wait()
    summary = json.loads(bot.communicate()[0])
    print(f"sim serve + bot, {a.track}: {report['ticks']} ticks in {report['wall_s']:.0f} s "
          f"({report['ticks_per_second']:.0f} ticks/s)")
    print(f"resident memory, KiB: server {memory[0][0]} -> {memory[-1][0]}, bot {memory[0][1]} -> {memory[-1][1]}")
    print(f"ticks/s every 5 s: min {min(rates):.0f}, median {sorted(rates)[len(rates) // 2]:.0f}, max {max(rates):.0f}; "
          f"first {rates[0]:.0f}, last {rates[-1]:.0f}")
    print(f"server timeouts {sum(c['timeouts'] for c in report['cars'])}, bot: stale dropped {summary['stale_dropped']}, "
          f"server timeouts seen {summary['server_timeouts']}, over budget {summary['over_budget']}, laps {summary['laps']}")


def torcs_bin(port):
    """The torcs-bin serving `port` (its race file names the private HOME)."""
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().split(b"\0")
            with open(f"/proc/{pid}/environ", "rb") as f:
                env = f.read().split(b"\0")
        except OSError:
            continue
        if cmd and cmd[0].endswith(b"torcs-bin") and f"SCR_BASE_PORT={port}".encode() in env:
            return int(pid)
    return None


def soak_torcs(a):
    build("-p", "tests", "--example", "restart_soak")
    race = subprocess.Popen([f"{ROOT}/torcs/race", "--serve", "--track", a.track, "--port", str(a.port)],
                            stdout=subprocess.DEVNULL)
    client = subprocess.Popen([f"{ROOT}/target/debug/examples/restart_soak", str(a.port), str(a.restarts), "200"],
                              stdout=subprocess.PIPE, text=True)
    first = last = None
    answered = 0
    try:
        for line in client.stdout:
            answered += 1
            pid = torcs_bin(a.port)
            sample = (rss_kib(pid), len(os.listdir(f"/proc/{pid}/fd")),
                      rss_kib(race.pid), len(os.listdir(f"/proc/{race.pid}/fd"))) if pid else None
            if answered == 1:
                first = (pid, sample)
            last = (pid, sample, line.strip())
        ok = client.wait() == 0
    finally:
        race.terminate()
        race.wait()
    print(f"torcs/race --serve, {a.track}: {answered} of {a.restarts} restarts answered ({'ok' if ok else 'FAILED'})")
    print(f"torcs-bin pid {first[0]} -> {last[0]}: resident memory {first[1][0]} -> {last[1][0]} KiB, "
          f"open files {first[1][1]} -> {last[1][1]}")
    print(f"torcs/race itself: resident memory {first[1][2]} -> {last[1][2]} KiB, open files {first[1][3]} -> {last[1][3]}")
    print(f"last: {last[2]}")
    return 0 if ok else 1


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="what", required=True)
    s = sub.add_parser("sim")
    s.add_argument("--ticks", type=int, default=1_000_000)
    s.add_argument("--track", default="g-track-1")
    s.add_argument("--port", type=int, default=3151)
    t = sub.add_parser("torcs")
    t.add_argument("--restarts", type=int, default=100)
    t.add_argument("--track", default="g-track-1")
    t.add_argument("--port", type=int, default=3161)
    a = p.parse_args()
    sys.exit(soak_sim(a) if a.what == "sim" else soak_torcs(a))


if __name__ == "__main__":
    main()
