#!/bin/sh
# tests/interop/two_hosts_cyclone_intruder.sh [BIN_DIR]
#
# A stock ROS 2 laptop without credentials against the secured robot: ratbot-gait on the
# `robot` host (launch-scripts/lab-net, --dds-interfaces lab0), a Cyclone DDS peer on the
# `laptop` host (two_hosts_cyclone_intruder.py: reads /gait/state, publishes a 2.5 Hz
# /gait/command at 5 Hz, as `ros2 topic echo` and `ros2 topic pub -r 5` do).
#   1. Control, the robot open: the peer receives /gait/state and its command takes.
#   2. The robot secured (a keystore from launch-scripts/make-keystore.sh, the gait with
#      its own enclave, Enforce): the peer receives nothing, its writer matches no reader,
#      and the gait stays at 1.3 Hz (read on the robot by a secured ratbot-ctl echo).
# Domain: `two_hosts_cyclone_intruder` of launch-scripts/test-domains.
# Exit: 0 pass, 1 fail, 2 setup problem, 77 skipped (no two hosts here; says why).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
if [ "${NETNS_RUN_INSIDE:-}" != 1 ]; then
  exec "$repo/launch-scripts/netns-run" timeout -k 5 240 "$0" "$@"
fi
bin=${1:-${RATBOT_BIN_DIR:-${CARGO_TARGET_DIR:-$repo/target}/debug}}
py=${RATBOT_INTEROP_PYTHON:-python3}
L=$repo/launch-scripts/lab-net
for b in ratbot-gait ratbot-ctl; do
  [ -x "$bin/$b" ] || { echo "two_hosts_cyclone_intruder: $bin/$b not built" >&2; exit 2; }
done
command -v openssl >/dev/null || { echo "two_hosts_cyclone_intruder: SKIPPED (no openssl for the keystore)"; exit 0; }
rc=0; "$L" check || rc=$?
if [ "$rc" = 77 ]; then echo "two_hosts_cyclone_intruder: SKIPPED (no two test hosts here)"; exit 0; fi
[ "$rc" = 0 ] || exit 2
export RATBOT_LAB_DIR
RATBOT_LAB_DIR=$(mktemp -d -u /tmp/ratbot-lab-intruder-XXXXXX)
work=$(mktemp -d)
"$L" up >/dev/null
gait=""
trap '[ -z "$gait" ] || kill "$gait" 2>/dev/null; "$L" down; rm -rf "$work"' EXIT
ROS_DOMAIN_ID=$(awk '$1 == "two_hosts_cyclone_intruder" { print $2 }' "$repo/launch-scripts/test-domains")
export ROS_DOMAIN_ID
export CYCLONEDDS_URI='<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lab0"/></Interfaces></General></Domain></CycloneDDS>'
fail() { echo "FAIL two_hosts_cyclone_intruder: $*" >&2; exit 1; }
field() { echo "$2" | tr ' ' '\n' | awk -F= -v k="$1" '$1 == k { print $2 }'; }
# The gait's stride frequency, read on the robot (one /gait/state), with the environment given.
frequency() {
  env "$@" "$L" exec robot "$bin/ratbot-ctl" --dds-interfaces lab0 echo /gait/state --count 1 \
    2>"$work/echo.log" | sed -n 's/.*"stride_frequency":\([0-9.]*\).*/\1/p' | head -n 1
}

# 1. Control: the open robot.
"$L" exec robot "$bin/ratbot-gait" --stride-frequency 1.3 --dds-interfaces lab0 >"$work/gait-open.log" 2>&1 &
gait=$!
open=$("$L" exec laptop "$py" "$here/two_hosts_cyclone_intruder.py" "$ROS_DOMAIN_ID" 12 2>"$work/peer.log") ||
  fail "the Cyclone peer failed: $(cat "$work/peer.log")"
f=$(frequency)
echo "two_hosts_cyclone_intruder: open robot: peer $open; gait at ${f:-?} Hz"
[ "$(field received "$open")" -gt 100 ] || fail "control: the peer received no /gait/state from the open robot"
[ "$(field matched_readers "$open")" -ge 1 ] || fail "control: the peer's /gait/command matched no reader"
case "$f" in 2.5*) ;; *) fail "control: the peer's 2.5 Hz command did not take (gait at ${f:-?} Hz): $(cat "$work/echo.log")" ;; esac
kill "$gait"; wait "$gait" 2>/dev/null || true; gait=""

# 2. The secured robot.
"$repo/launch-scripts/make-keystore.sh" --enclave /ratbot_gait:controller --enclave /ratbot_ctl:operator \
  "$work/keystore" >/dev/null
sec="ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE=$work/keystore"
# shellcheck disable=SC2086
env $sec "$L" exec robot "$bin/ratbot-gait" --stride-frequency 1.3 --dds-interfaces lab0 >"$work/gait-secured.log" 2>&1 &
gait=$!
secured=$("$L" exec laptop "$py" "$here/two_hosts_cyclone_intruder.py" "$ROS_DOMAIN_ID" 15 2>"$work/peer.log") ||
  fail "the Cyclone peer failed: $(cat "$work/peer.log")"
# shellcheck disable=SC2086
f=$(frequency $sec)
kill -0 "$gait" 2>/dev/null || fail "the secured gait died: $(cat "$work/gait-secured.log")"
echo "two_hosts_cyclone_intruder: secured robot: peer $secured; gait at ${f:-?} Hz (read with the enclave /ratbot_ctl)"
[ "$(field received "$secured")" = 0 ] || fail "the peer without credentials received /gait/state"
[ "$(field matched_readers "$secured")" = 0 ] || fail "the peer's /gait/command matched a reader of the secured robot"
[ "${f:-}" = 1.3 ] || fail "the secured gait is at ${f:-?} Hz, not 1.3 (moved by the peer, or no secured reading: $(cat "$work/echo.log"))"
echo "two_hosts_cyclone_intruder: 1 passed, 0 failed"
