#!/bin/sh
# bench-ab.sh --before DIR --after DIR [--rounds N] [--out DIR] [ratbot-bench run flags]
#
# Same-run A/B of two builds of the node runtime. Each DIR holds release ratbot-bench,
# ratbot-gait and ratbot-spine (a `target/release`). Every round runs `ratbot-bench run
# --repeats 1` (default `--duration 5`) of each build inside launch-scripts/netns-run,
# swapping which goes first every round, so neither build always runs on the warmer
# machine. Then prints, per key, both builds' medians and the median of the per-round
# ratios after/before (launch-scripts/bench-ab.py). Each run's line stays in --out.
#
# A build of an earlier commit, next to this checkout's:
#   git worktree add /tmp/before REV
#   (cd /tmp/before && CARGO_TARGET_DIR=/tmp/before-target cargo build --release \
#      -p ratbot-bench -p ratbot-gait -p ratbot-spine)
#   cargo build --release -p ratbot-bench -p ratbot-gait -p ratbot-spine
#   launch-scripts/bench-ab.sh --before /tmp/before-target/release --after target/release \
#      --rounds 6 --qos reliable
set -eu
here=$(cd "$(dirname "$0")" && pwd)
before="" after="" rounds=6 out=""
while [ "$#" -gt 0 ]; do
  case "$1" in
    --before) before=$2; shift 2 ;;
    --after) after=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) break ;;
  esac
done
if [ -z "$before" ] || [ -z "$after" ]; then
  echo "usage: $0 --before DIR --after DIR [--rounds N] [--out DIR] [ratbot-bench run flags]" >&2
  exit 2
fi
for dir in "$before" "$after"; do
  for bin in ratbot-bench ratbot-gait ratbot-spine; do
    [ -x "$dir/$bin" ] || { echo "bench-ab.sh: no $dir/$bin (build it first, see above)" >&2; exit 2; }
  done
done
duration="--duration 5"
for a in "$@"; do case "$a" in --duration|--duration=*|--quick) duration="" ;; esac; done
[ -n "$out" ] || out=$(mktemp -d /tmp/ratbot-ab.XXXXXX)
mkdir -p "$out"
echo "bench-ab: $rounds rounds, lines in $out; load before: $(cat /proc/loadavg)"
i=1
while [ "$i" -le "$rounds" ]; do
  if [ $((i % 2)) -eq 1 ]; then order="before after"; else order="after before"; fi
  for build in $order; do
    if [ "$build" = before ]; then dir=$before; else dir=$after; fi
    # shellcheck disable=SC2086
    "$here/netns-run" "$dir/ratbot-bench" run --repeats 1 $duration "$@" 2>"$out/$build-$i.err" \
      | tail -n 1 >"$out/$build-$i.txt"
  done
  echo "round $i of $rounds done, load $(cut -d' ' -f1 /proc/loadavg)"
  i=$((i + 1))
done
python3 "$here/bench-ab.py" "$out"
