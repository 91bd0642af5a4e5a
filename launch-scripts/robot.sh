#!/usr/bin/env bash
# robot.sh: bring-up on the real robot. Starts the nodes of launch-scripts/robot.nodes:
# ratbot-gait + ratbot-spine + ratbot-servo-bridge + ratbot-record (every topic to LOG_DIR/robot.mcap) (+ ratbot-imu when
# configured, + ratbot-viz when built: the robot for viewers on /robot_description and /tf), one log per node, and stops them all on Ctrl-C / SIGTERM or as soon as any one dies (saying which).
# The servo bridge is stopped LAST, so torque goes off only after the controllers are gone.
# While it runs, `ratbot-ctl status` (when built) prints one line every 5 s: stride
# frequency, controller, roll and pitch, messages recorded, and any node WARN/ERROR/STALE
# on /diagnostics or silent.
#
# usage: launch-scripts/robot.sh --servo-map FILE [options]
#   --servo-map FILE      servo map for ratbot-servo-bridge (required)
#   --imu-config FILE     config for ratbot-imu (skipped when absent or no binary)
#   --bin-dir DIR         binaries (default: target/release, or ~/.local/bin if installed)
#   --build               first build them with launch-scripts/build.sh (the README's and
#                         mock.sh's build; into target/release, which is then used)
#   --status-every SECONDS  seconds between status lines (default 5; 0: no status line)
#   --log-dir DIR         per-node logs (default: log/robot-<date>-<time>)
#   --gait-args "ARGS" / --spine-args "ARGS" / --bridge-args "ARGS" / --imu-args "ARGS"
#   --no-record           do not start ratbot-record
#   --command-lease SECONDS  gait stands when no /gait/command came for this long (opt-in;
#                         keep it alive from the laptop: README, "robot and laptop")
#   --rt-priority N       run bridge, IMU, gait and spine under SCHED_FIFO priority N (1..98;
#                         default 0 = normal scheduling; needs root, CAP_SYS_NICE or rtprio)
#   --keystore DIR        DDS Security: every node loads its enclave of DIR (made by
#                         launch-scripts/make-keystore.sh; README, "robot and laptop")
#
# Network: the host's (the robot is a ROS 2 graph on the lab network); set ROS_DOMAIN_ID.
# Exit status: 0 after Ctrl-C/SIGTERM; 1 when a node died on its own; 2 on usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
servo_map="" imu_config="" bin_dir="" log_dir=""
gait_args="" spine_args="" bridge_args="" imu_args=""
rt_priority=0
record=1
command_lease=""
build=0
status_every=5
keystore=""
usage() { sed -n '2,28p' "$0" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --servo-map) servo_map=$2; shift 2 ;;
    --imu-config) imu_config=$2; shift 2 ;;
    --bin-dir) bin_dir=$2; shift 2 ;;
    --log-dir) log_dir=$2; shift 2 ;;
    --gait-args) gait_args=$2; shift 2 ;;
    --spine-args) spine_args=$2; shift 2 ;;
    --bridge-args) bridge_args=$2; shift 2 ;;
    --imu-args) imu_args=$2; shift 2 ;;
    --rt-priority) rt_priority=$2; shift 2 ;;
    --no-record) record=0; shift ;;
    --command-lease) command_lease=$2; shift 2 ;;
    --build) build=1; shift ;;
    --status-every) status_every=$2; shift 2 ;;
    --keystore) keystore=$2; shift 2 ;;
    -h|--help) usage ;;
    *) echo "robot.sh: unknown option $1" >&2; usage ;;
  esac
done
[ -n "$servo_map" ] || { echo "robot.sh: --servo-map is required" >&2; usage; }
[ -r "$servo_map" ] || { echo "robot.sh: cannot read servo map $servo_map" >&2; exit 2; }
[[ "$status_every" =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "robot.sh: --status-every wants seconds, got $status_every" >&2; exit 2; }
if [ -n "$keystore" ]; then
  [ -d "$keystore/enclaves" ] || { echo "robot.sh: --keystore $keystore has no enclaves/ (make one with launch-scripts/make-keystore.sh)" >&2; exit 2; }
  # SROS2's environment: each node loads enclaves/<its name>, or refuses to start.
  export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce
  ROS_SECURITY_KEYSTORE=$(cd "$keystore" && pwd)
  export ROS_SECURITY_KEYSTORE
fi
if [ "$build" = 1 ]; then
  [ -z "$bin_dir" ] || { echo "robot.sh: --build and --bin-dir exclude each other" >&2; exit 2; }
  "$here/build.sh"
  bin_dir=${CARGO_TARGET_DIR:-$root/target}/release
fi
if [ -z "$bin_dir" ]; then
  if [ -x "$root/target/release/ratbot-servo-bridge" ]; then bin_dir="$root/target/release"
  else bin_dir="$HOME/.local/bin"; fi
fi
log_dir=${log_dir:-"$root/log/robot-$(date +%Y%m%d-%H%M%S)"}
mkdir -p "$log_dir"

pids=() names=()
start() { # binary, VAR=VALUE words, --, args... (RATBOT_RT_PRIORITY from our environment
  # unless a VAR=VALUE word sets it)
  local name=$1; shift
  local -a env=()
  while [ "$1" != -- ]; do env+=("$1"); shift; done
  shift
  local exe="$bin_dir/$name"
  env "${env[@]}" "$exe" "$@" >"$log_dir/$name.log" 2>&1 &
  pids+=($!) names+=("$name")
  echo "robot.sh: started $name (pid $!), log $log_dir/$name.log"
}
stop_all() {
  # Controllers first (reverse start order puts the bridge last: it was started first).
  local i
  for ((i=${#pids[@]}-1; i>=0; i--)); do
    kill -TERM "${pids[$i]}" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "${pids[$i]}" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "${pids[$i]}" 2>/dev/null || true
  done
}
trap 'stop_all; exit 0' INT TERM

# shellcheck source=nodes.sh
. "$here/nodes.sh"
nodes_read "$here/robot.nodes"
for line in "${node_lines[@]}"; do
  node_head "$line" || exit 2
  [ "$node_optional" = 1 ] || [ -x "$bin_dir/$node_bin" ] || { echo "robot.sh: $bin_dir/$node_bin missing (launch-scripts/build.sh, or --build, or --bin-dir)" >&2; exit 2; }
done
# The control path gets the real-time priority; robot.nodes sets 0 for the others.
export RATBOT_RT_PRIORITY=$rt_priority
# The variables robot.nodes refers to (besides the options').
lease_args=""
[ -n "$command_lease" ] && lease_args="--command-lease $command_lease"
# The status line's --expect: the required nodes, then the optional ones started.
expect_required="" expect_optional=""
for line in "${node_lines[@]}"; do
  node_expand "$line" || exit 2
  if [ "$node_optional" = 1 ]; then
    case "$node_bin" in
      ratbot-record) [ "$record" = 1 ] || continue ;;
      ratbot-imu) [ -n "$imu_config" ] || continue ;;
    esac
    if ! [ -x "$bin_dir/$node_bin" ]; then
      [ "$node_bin" = ratbot-record ] && echo "robot.sh: $bin_dir/ratbot-record missing; running WITHOUT a recording" >&2
      continue
    fi
    [ "$node_name" = - ] || expect_optional+=,$node_name
  else
    [ "$node_name" = - ] || expect_required+=${expect_required:+,}$node_name
  fi
  start "$node_bin" "${node_env[@]}" -- "${node_args[@]}"
done

# The status line: its output on our stdout, its log apart. Not a node of the graph: when
# it ends, the robot runs on.
status_pid=""
if [ "$status_every" != 0 ] && [ -x "$bin_dir/ratbot-ctl" ]; then
  expect=$expect_required$expect_optional
  RATBOT_RT_PRIORITY=0 "$bin_dir/ratbot-ctl" --name ratbot_status status --every "$status_every" \
    --expect "$expect" 2>"$log_dir/ratbot-status.log" &
  status_pid=$!
  echo "robot.sh: status line every $status_every s (ratbot-ctl status, pid $status_pid)"
fi
stop_status() { [ -z "$status_pid" ] || kill -TERM "$status_pid" 2>/dev/null || true; }
trap 'stop_status; stop_all; exit 0' INT TERM

while :; do
  for i in "${!pids[@]}"; do
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then
      rc=0; wait "${pids[$i]}" || rc=$?
      echo "robot.sh: ${names[$i]} exited ($rc); stopping the rest. Last log lines:" >&2
      tail -n 20 "$log_dir/${names[$i]}.log" >&2 || true
      unset 'pids[i]'
      stop_status; stop_all; exit 1
    fi
  done
  sleep 0.5
done
