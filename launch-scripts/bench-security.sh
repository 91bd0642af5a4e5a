#!/bin/sh
# bench-security.sh: round-trip latency and CPU of a 500 Hz /imu/data-sized ping/pong
# through the node runtime with DDS Security off and on, alternating, in one run.
#
# Runs `ratbot-bench pong` and `ratbot-bench ping` inside launch-scripts/netns-run, the
# secured rounds with a keystore made by make-keystore.sh (enclaves /bench_ping and
# /bench_pong, the nodes' own names) and ROS_SECURITY_ENABLE=true, STRATEGY=Enforce.
# Build it first (launch-scripts/build.sh; DDS Security is in every build).
# One line per round: security=off|on, ratbot-bench ping's rtt percentiles, sent/lost,
# and pong_cpu_s, the CPU seconds the pong process used while pinged.
#
# usage: launch-scripts/bench-security.sh [--bin-dir DIR] [--rounds N] [--duration S] [--qos best-effort|reliable]
#   (default: target/release, 2 rounds, 10 s, best-effort)
set -eu
cd "$(dirname "$0")/.."
bin_dir=target/release
rounds=2
duration=10
qos=best-effort
while [ "$#" -gt 0 ]; do
  case "$1" in
    --bin-dir) bin_dir=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --qos) qos=$2; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "bench-security.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -x "$bin_dir/ratbot-bench" ] || { echo "bench-security.sh: no $bin_dir/ratbot-bench (see the header)" >&2; exit 1; }
if [ "${NETNS_RUN_INSIDE:-}" != 1 ]; then
  exec launch-scripts/netns-run "$0" --bin-dir "$bin_dir" --rounds "$rounds" --duration "$duration" --qos "$qos"
fi
ks=$(mktemp -d)
trap 'rm -rf "$ks"' EXIT
launch-scripts/make-keystore.sh --enclave /bench_ping:operator --enclave /bench_pong:operator "$ks" >/dev/null
export ROS_DOMAIN_ID=225 RUST_LOG=error,rustdds=off
hz=$(getconf CLK_TCK)
cpu_ticks() { awk '{ print $14 + $15 }' "/proc/$1/stat"; }
echo "load before: $(cat /proc/loadavg)"
round=1
while [ "$round" -le "$rounds" ]; do
  for mode in off on; do
    if [ "$mode" = on ]; then
      export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE="$ks"
    else
      unset ROS_SECURITY_ENABLE ROS_SECURITY_STRATEGY ROS_SECURITY_KEYSTORE
    fi
    "$bin_dir/ratbot-bench" pong --qos "$qos" >/dev/null 2>&1 &
    pong=$!
    sleep 1
    c0=$(cpu_ticks "$pong")
    out=$("$bin_dir/ratbot-bench" ping --qos "$qos" --rate 500 --warmup 3 --duration "$duration" 2>/dev/null) || out="ping failed"
    c1=$(cpu_ticks "$pong")
    kill -INT "$pong"; wait "$pong" || true
    echo "round=$round security=$mode $out pong_cpu_s=$(echo "scale=2; ($c1 - $c0) / $hz" | bc)"
  done
  round=$((round + 1))
done
