#!/usr/bin/env bash
# mock.sh: the simulated robot bring-up. Builds every binary once (launch-scripts/build.sh),
# starts the nodes of launch-scripts/mock.nodes: ratbot-gait + ratbot-spine + ratbot-mock
# and ratbot-record (every topic to LOG_DIR/mock.mcap), one log per node, and stops them all on Ctrl-C / SIGTERM, after
# --duration, or as soon as any one of them dies (saying which). While it runs,
# `ratbot-ctl status` prints one line every 5 s: stride frequency, controller, roll and
# pitch, messages recorded, and any node WARN/ERROR/STALE on /diagnostics or silent.
#
# usage: launch-scripts/mock.sh [options]
#   --stride-frequency HZ   gait stride frequency at start (default 1.3)
#   --controller NAME       non-spine | spine | balance-spine (default balance-spine)
#   --seed N                mock's random initial state / IMU noise seed (default 1)
#   --duration SECONDS      stop everything after this long, exit 0 (default: run until Ctrl-C)
#   --log-dir DIR           per-node logs DIR/<node>.log (default: log/mock-<date>-<time>)
#   --bin-dir DIR           take the binaries from DIR, build nothing
#   --debug                 build and run the debug binaries (default: release)
#   --status-every SECONDS  seconds between status lines (default 5; 0: no status line)
#   --host-network          run on the host's network instead of a private namespace
#   --no-record             do not start ratbot-record
#   --command-lease SECONDS gait stands when no /gait/command came for this long (opt-in)
#   --sim reduced|mujoco    the mock's body (default reduced); mujoco fetches MuJoCo's library
#                           (launch-scripts/fetch-mujoco.sh) and builds the mock with it
#   --gait-args "ARGS" / --spine-args "ARGS" / --mock-args "ARGS"   extra flags per node
#   --keystore DIR          DDS Security: every node loads its enclave of DIR (made by
#                           launch-scripts/make-keystore.sh; README, "robot and laptop")
#
# Network: by default everything runs inside launch-scripts/netns-run, a private network
# namespace with loopback only, so DDS discovery never leaves this machine and other
# people's ROS 2 graphs never see (or disturb) this one. The price is that ROS 2 tools
# outside the namespace cannot see it either: to watch it with `ros2 topic echo`, rviz or
# Foxglove, pass --host-network (and pick a ROS_DOMAIN_ID nobody else on the LAN uses).
#
# Exit status: 0 after --duration or Ctrl-C; 1 when a node died on its own; 2 on usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)

stride_frequency=1.3
controller=balance-spine
seed=1
duration=""
log_dir=""
bin_dir=""
profile=release
host_network=0
gait_args=""
spine_args=""
mock_args=""
record=1
sim=reduced
command_lease=""
status_every=5
keystore=""
orig_args=("$@")

die_usage() { echo "mock.sh: $1" >&2; echo "see the header of $0 for usage" >&2; exit 2; }
need() { [ "$#" -ge 2 ] || die_usage "$1 needs a value"; }

while [ "$#" -gt 0 ]; do
  case "$1" in
    --stride-frequency) need "$@"; stride_frequency=$2; shift 2 ;;
    --controller) need "$@"; controller=$2; shift 2 ;;
    --seed) need "$@"; seed=$2; shift 2 ;;
    --duration) need "$@"; duration=$2; shift 2 ;;
    --log-dir) need "$@"; log_dir=$2; shift 2 ;;
    --bin-dir) need "$@"; bin_dir=$2; shift 2 ;;
    --debug) profile=debug; shift ;;
    --release) profile=release; shift ;;
    --host-network) host_network=1; shift ;;
    --no-record) record=0; shift ;;
    --command-lease) need "$@"; command_lease=$2; shift 2 ;;
    --status-every) need "$@"; status_every=$2; shift 2 ;;
    --sim) need "$@"; sim=$2; shift 2 ;;
    --gait-args) need "$@"; gait_args=$2; shift 2 ;;
    --spine-args) need "$@"; spine_args=$2; shift 2 ;;
    --mock-args) need "$@"; mock_args=$2; shift 2 ;;
    --keystore) need "$@"; keystore=$2; shift 2 ;;
    -h|--help) sed -n '2,33p' "$0"; exit 0 ;;
    *) die_usage "unknown option $1" ;;
  esac
done
case "$sim" in reduced|mujoco) ;; *) die_usage "--sim wants reduced or mujoco, got $sim" ;; esac
if [ -n "$duration" ] && ! [[ "$duration" =~ ^[0-9]+([.][0-9]+)?$ ]]; then
  die_usage "--duration wants seconds, got $duration"
fi
[[ "$status_every" =~ ^[0-9]+([.][0-9]+)?$ ]] || die_usage "--status-every wants seconds, got $status_every"
if [ -n "$keystore" ]; then
  [ -d "$keystore/enclaves" ] || die_usage "--keystore $keystore has no enclaves/ (make one with launch-scripts/make-keystore.sh)"
  # SROS2's environment: each node loads enclaves/<its name>, or refuses to start.
  export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce
  ROS_SECURITY_KEYSTORE=$(cd "$keystore" && pwd)
  export ROS_SECURITY_KEYSTORE
fi

# Into the private namespace first (netns-run sets NETNS_RUN_INSIDE=1 there). It has no
# network, so the crates the build needs are downloaded before.
if [ "$host_network" = 0 ] && [ "${NETNS_RUN_INSIDE:-}" != 1 ]; then
  if [ -z "$bin_dir" ]; then
    (cd "$root" && cargo fetch --locked)
  fi
  if [ "$sim" = mujoco ] && [ -z "$bin_dir" ]; then "$here/fetch-mujoco.sh"; fi
  exec "$here/netns-run" bash "$0" "${orig_args[@]}"
fi

# shellcheck source=nodes.sh
. "$here/nodes.sh"
nodes_read "$here/mock.nodes"
# The nodes to start (their lines of mock.nodes): an optional node joins when its crate is
# in the workspace (and, with --bin-dir, built) and it is not switched off.
lines=()
nodes=()
for line in "${node_lines[@]}"; do
  node_head "$line" || exit 2
  if [ "$node_optional" = 1 ]; then
    [ "$node_bin" = ratbot-record ] && [ "$record" = 0 ] && continue
    [ -f "$root/nodes/$node_bin/Cargo.toml" ] || continue
    if [ -n "$bin_dir" ] && ! [ -x "$bin_dir/$node_bin" ]; then
      what=$node_bin
      [ "$node_bin" = ratbot-record ] && what="the recorder"
      echo "mock.sh: $bin_dir/$node_bin not built; running without $what" >&2
      continue
    fi
  fi
  lines+=("$line")
  nodes+=("$node_bin")
done

if [ -z "$bin_dir" ]; then
  target=${CARGO_TARGET_DIR:-$root/target}
  bin_dir=$target/$profile
  # The same build as the README's (launch-scripts/build.sh): after it, nothing compiles.
  build_args=()
  [ "$profile" = debug ] && build_args+=(--debug)
  [ "$sim" = mujoco ] && build_args+=(--mujoco)
  echo "mock.sh: launch-scripts/build.sh ${build_args[*]}" >&2
  "$here/build.sh" "${build_args[@]}"
fi
for n in "${nodes[@]}"; do
  [ -x "$bin_dir/$n" ] || { echo "mock.sh: $bin_dir/$n not found or not executable" >&2; exit 2; }
done
if [ "$status_every" != 0 ] && ! [ -x "$bin_dir/ratbot-ctl" ]; then
  echo "mock.sh: $bin_dir/ratbot-ctl not built; no status line" >&2
  status_every=0
fi

[ -n "$log_dir" ] || log_dir=$root/log/mock-$(date +%Y%m%d-%H%M%S)
mkdir -p "$log_dir"

declare -A pid_of=()   # node -> pid
declare -A node_of=()  # pid -> node

start() { # binary, VAR=VALUE words, --, args...
  local name=$1; shift
  local -a env=()
  while [ "$1" != -- ]; do env+=("$1"); shift; done
  shift
  env "${env[@]}" "$bin_dir/$name" "$@" >"$log_dir/$name.log" 2>&1 &
  pid_of[$name]=$!
  node_of[$!]=$name
  echo "mock.sh: started $name (pid $!), log $log_dir/$name.log" >&2
}

stopping=0
stop_all() {
  [ "$stopping" = 1 ] && return
  stopping=1
  local p
  # SIGTERM, not SIGINT: bash starts background jobs with SIGINT ignored. The nodes
  # shut down cleanly on either. Give them 5 s to close their DDS participants.
  for p in "${pid_of[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for _ in $(seq 50); do
    local alive=0
    for p in "${pid_of[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for p in "${pid_of[@]}"; do
    if kill -0 "$p" 2>/dev/null; then
      echo "mock.sh: ${node_of[$p]} (pid $p) did not stop on SIGTERM within 5 s; killing it" >&2
      kill -KILL "$p" 2>/dev/null || true
    fi
  done
  wait 2>/dev/null || true
}

interrupted=0
trap 'interrupted=1' INT TERM

# The variables mock.nodes refers to (besides the options').
lease_args=""
[ -n "$command_lease" ] && lease_args="--command-lease $command_lease"
sim_args=""
[ "$sim" = mujoco ] && sim_args="--sim mujoco"
expect=""
for line in "${lines[@]}"; do
  node_expand "$line" || exit 2
  start "$node_bin" "${node_env[@]}" -- "${node_args[@]}"
  [ "$node_name" = - ] || expect+=${expect:+,}$node_name
done

# The status line: its output on our stdout, its log apart. It is not a node of the graph:
# when it ends, the graph runs on.
status_pid=""
if [ "$status_every" != 0 ]; then
  "$bin_dir/ratbot-ctl" --name ratbot_status status --every "$status_every" --expect "$expect" \
    2>"$log_dir/ratbot-status.log" &
  status_pid=$!
  echo "mock.sh: status line every $status_every s (ratbot-ctl status, pid $status_pid)" >&2
fi

timer=""
if [ -n "$duration" ]; then
  sleep "$duration" &
  timer=$!
fi

status=0
while :; do
  finished=""
  set +e
  wait -n -p finished
  rc=$?
  set -e
  if [ "$interrupted" = 1 ]; then
    echo "mock.sh: interrupted; stopping all nodes" >&2
    break
  fi
  if [ -n "$timer" ] && [ "$finished" = "$timer" ]; then
    echo "mock.sh: --duration $duration s reached; stopping all nodes" >&2
    break
  fi
  if [ -n "$status_pid" ] && [ "$finished" = "$status_pid" ]; then
    echo "mock.sh: the status line (ratbot-ctl status) exited with status $rc; the nodes run on (log: $log_dir/ratbot-status.log)" >&2
    status_pid=""
    continue
  fi
  if [ -n "$finished" ] && [ -n "${node_of[$finished]:-}" ]; then
    name=${node_of[$finished]}
    echo "mock.sh: $name (pid $finished) exited with status $rc; stopping the others (log: $log_dir/$name.log)" >&2
    unset "pid_of[$name]"
    status=1
    break
  fi
  # wait -n returned without a child (a trapped signal): look again.
  [ -z "$finished" ] && [ "$interrupted" = 0 ] && continue
done
[ -n "$timer" ] && kill "$timer" 2>/dev/null || true
[ -n "$status_pid" ] && kill -TERM "$status_pid" 2>/dev/null || true
stop_all
echo "mock.sh: stopped; logs in $log_dir" >&2
exit "$status"
