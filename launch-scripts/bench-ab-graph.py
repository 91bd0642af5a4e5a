#!/usr/bin/env python3
"""Both builds' node graphs at once: CPU and peak RSS of each node, after over before.

usage: bench-ab-graph.py --before DIR --after DIR [--graph main|chain] [--rounds N]
                         [--seconds S] [--warmup S] [--rate HZ] [--domains A,B]

Run it inside a private network namespace (launch-scripts/bench-ab-graph.sh does).
Each round starts the graph of both builds, each on its own ROS domain, lets them run
--warmup seconds, then reads every node's process CPU clock (threads that ended
included) over --seconds. Both builds share the machine's state over the same
seconds, so a change of 5-10 % shows, where runs one after the other
(bench-ab.sh) spread by 20-30 % on a shared VM. Which build starts first alternates.

Graphs (binaries from each DIR, a `target/release`):
  main   ratbot-gait, ratbot-spine, ratbot-mock --seed 1, ratbot-record --all: the main
         job's graph (launch-scripts/main.sh) without the viewer
  chain  ratbot-spine, ratbot-gait --rate HZ, ratbot-bench chain --rate HZ: the chain
         pass of ratbot-bench run

Prints a line per round and, per node, the median and range of the per-round ratios
and the ratio of the sums, and each build's median peak RSS (VmHWM at the end of the
measured seconds). The same build on both sides (an A/A run) shows the noise.
"""
import argparse
import ctypes
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

LIBC = ctypes.CDLL(None, use_errno=True)


def cpu_seconds(pid):
    """The process CPU clock of `pid` (all its threads, those that ended included)."""
    clock = ctypes.c_int()
    if LIBC.clock_getcpuclockid(pid, ctypes.byref(clock)) != 0:
        return None
    try:
        return time.clock_gettime(clock.value)
    except OSError:
        return None


def peak_rss_mb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def graph_commands(graph, bin_dir, rate, bag_dir):
    b = lambda name: os.path.join(bin_dir, name)  # noqa: E731
    if graph == "main":
        return [
            ("gait", [b("ratbot-gait"), "--stride-frequency", "1.3"]),
            ("spine", [b("ratbot-spine")]),
            ("mock", [b("ratbot-mock"), "--seed", "1"]),
            ("record", [b("ratbot-record"), "--output", os.path.join(bag_dir, "run.mcap"),
                        "--all"]),
        ]
    return [
        ("spine", [b("ratbot-spine")]),
        ("gait", [b("ratbot-gait"), "--rate", str(rate), "--stride-frequency", "1.3"]),
        ("consumer", [b("ratbot-bench"), "chain", "--rate", str(rate), "--warmup", "1",
                      "--max-duration", "600"]),
    ]


def start(commands, domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    return [(name, subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL))
            for name, cmd in commands]


def stop(procs):
    for _, p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for _, p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def measure(procs, seconds):
    """CPU seconds and peak RSS (MB) of each process over `seconds`, or an error naming
    a dead node."""
    first = {name: cpu_seconds(p.pid) for name, p in procs}
    time.sleep(seconds)
    out, rss = {}, {}
    for name, p in procs:
        last = cpu_seconds(p.pid)
        rss[name] = peak_rss_mb(p.pid)
        if p.poll() is not None or first[name] is None or last is None:
            return None, None, f"{name} exited (status {p.returncode}) or its CPU clock is unreadable"
        out[name] = last - first[name]
    return out, rss, None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--before", required=True)
    ap.add_argument("--after", required=True)
    ap.add_argument("--graph", choices=["main", "chain"], default="main")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--warmup", type=float, default=4.0)
    ap.add_argument("--rate", type=int, default=200, help="chain graph's rate (Hz)")
    ap.add_argument("--domains", default="123,124", help="ROS domains of before,after")
    a = ap.parse_args()
    domains = [int(d) for d in a.domains.split(",")]
    if len(domains) != 2 or domains[0] == domains[1]:
        sys.exit("bench-ab-graph: --domains takes two different ids, e.g. 123,124")
    for d in (a.before, a.after):
        for name, cmd in graph_commands(a.graph, d, a.rate, "/nonexistent"):
            if not os.access(cmd[0], os.X_OK):
                sys.exit(f"bench-ab-graph: no {cmd[0]} (build the release binaries first)")

    print(f"bench-ab-graph: graph {a.graph}, {a.rounds} rounds of {a.seconds:g} s, "
          f"load before: {open('/proc/loadavg').read().strip()}", flush=True)
    ratios, sums = {}, {"before": {}, "after": {}}
    peaks = {"before": {}, "after": {}}
    for i in range(1, a.rounds + 1):
        order = ["before", "after"] if i % 2 else ["after", "before"]
        with tempfile.TemporaryDirectory() as bags:
            procs = {}
            try:
                for build in order:
                    dir_ = a.before if build == "before" else a.after
                    bag_dir = os.path.join(bags, build)
                    os.mkdir(bag_dir)
                    procs[build] = start(graph_commands(a.graph, dir_, a.rate, bag_dir),
                                         domains[0] if build == "before" else domains[1])
                time.sleep(a.warmup)
                tagged = [(f"{b}:{n}", p) for b in ("before", "after") for n, p in procs[b]]
                cpu, rss, err = measure(tagged, a.seconds)
            finally:
                for build in procs:
                    stop(procs[build])
        if err:
            print(f"round {i}: left out, {err}", flush=True)
            continue
        parts = []
        for name, _ in graph_commands(a.graph, "", a.rate, ""):
            b, f = cpu[f"before:{name}"], cpu[f"after:{name}"]
            sums["before"][name] = sums["before"].get(name, 0.0) + b
            sums["after"][name] = sums["after"].get(name, 0.0) + f
            for build in ("before", "after"):
                if rss[f"{build}:{name}"] is not None:
                    peaks[build].setdefault(name, []).append(rss[f"{build}:{name}"])
            if b > 0:
                ratios.setdefault(name, []).append(f / b)
                parts.append(f"{name} {b * 1e3:.0f} -> {f * 1e3:.0f} ms ({f / b:.2f})")
        print(f"round {i} (load {open('/proc/loadavg').read().split()[0]}): "
              + "  ".join(parts), flush=True)

    if not ratios:
        sys.exit("bench-ab-graph: no round completed")
    print("node      median  range        sum ratio   (after/before CPU, "
          f"{len(next(iter(ratios.values())))} rounds)   peak RSS MB before -> after")
    for name, rs in ratios.items():
        total = sums["after"][name] / sums["before"][name]
        mb = [statistics.median(peaks[b][name]) if peaks[b].get(name) else float("nan")
              for b in ("before", "after")]
        print(f"{name:<9} {statistics.median(rs):6.2f}  {min(rs):.2f}-{max(rs):.2f}  "
              f"{total:9.2f}   {mb[0]:.1f} -> {mb[1]:.1f}")


if __name__ == "__main__":
    main()
