#!/usr/bin/env python3
"""Medians and paired ratios of a bench-ab.sh output directory.

usage: bench-ab.py DIR [KEY,KEY,...]
DIR holds before-N.txt and after-N.txt, each the last line of one `ratbot-bench run`
(key=value pairs). Rounds where either build has no line are left out, and said so.
"""
import re
import statistics
import sys
from pathlib import Path

DEFAULT_KEYS = [
    "cpu_us_per_msg", "ddsperf_cpu_us_per_msg", "ddsperf_cpu_drift", "cpu_ratio",
    "rtt_p50_us", "rtt_p99_us", "rtt_p50_ratio", "rtt_p99_ratio",
    "listener_cpu_us_per_msg", "listener_cpu_ratio", "listener_rtt_p50_us",
    "listener_rtt_p99_us", "listener_rtt_p50_ratio", "listener_rtt_p99_ratio",
    "inline_cpu_us_per_msg", "inline_cpu_ratio", "inline_rtt_p50_us",
    "inline_rtt_p99_us", "inline_rtt_p50_ratio", "inline_rtt_p99_ratio",
    "cpu_pct_gait_200hz", "cpu_pct_gait_500hz", "cpu_pct_spine_200hz",
    "cpu_pct_consumer_200hz", "chain_p99_us_200hz", "chain_p99_us_500hz",
    "max_rss_mb", "lost", "load1_start",
]


def load(path):
    values = {}
    for token in path.read_text().split():
        key, sep, value = token.partition("=")
        if sep:
            try:
                values[key] = float(value)
            except ValueError:
                pass
    return values


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    out = Path(sys.argv[1])
    keys = sys.argv[2].split(",") if len(sys.argv) > 2 else DEFAULT_KEYS
    rounds = sorted(
        {int(m.group(1)) for p in out.glob("*-*.txt") if (m := re.match(r"\w+-(\d+)\.txt", p.name))}
    )
    pairs = []
    for n in rounds:
        before, after = (load(out / f"{b}-{n}.txt") if (out / f"{b}-{n}.txt").exists() else {}
                         for b in ("before", "after"))
        if before and after:
            pairs.append((before, after))
        else:
            print(f"round {n}: a build printed no result (see {out}/*-{n}.err), left out")
    if not pairs:
        sys.exit("no complete round")
    print(f"{'key':26} {'before':>10} {'after':>10} {'ratio':>6}  (medians of {len(pairs)} rounds; "
          "ratio = median of per-round after/before)")
    def med(values):
        return f"{statistics.median(values):10.2f}" if values else f"{'-':>10}"

    for key in keys:
        before = [b[key] for b, _ in pairs if key in b]
        after = [a[key] for _, a in pairs if key in a]
        ratios = [a[key] / b[key] for b, a in pairs if key in b and key in a and b[key]]
        ratio = f"{statistics.median(ratios):6.2f}" if ratios else "     -"
        print(f"{key:26} {med(before)} {med(after)} {ratio}")


if __name__ == "__main__":
    main()
