#!/bin/sh
# bench-ab-graph.sh --before DIR --after DIR [--graph main|chain] [--rounds N]
#                   [--seconds S] [--rate HZ]
#
# Both builds' node graphs at once, each on its own ROS domain, inside the private
# loopback-only network namespace (launch-scripts/netns-run); prints each node's CPU,
# after over before, and peak RSS, per round and as medians (launch-scripts/
# bench-ab-graph.py says how). For changes of 5-10 %, which runs one after the other
# (bench-ab.sh) cannot see on a shared machine. Each DIR is a `target/release` with
# ratbot-gait, ratbot-spine, ratbot-mock, ratbot-record and ratbot-bench; see bench-ab.sh
# for building an earlier commit next to this one. Run it once with the same DIR twice
# to see the noise.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
exec "$here/netns-run" python3 "$here/bench-ab-graph.py" "$@"
