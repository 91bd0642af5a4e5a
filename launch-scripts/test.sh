#!/bin/sh
# Runs every test of the project: builds all binaries once (the multi-process tests start
# them), then `cargo test --workspace`, then the checks against independent
# implementations (Cyclone DDS, the ROBOTIS Dynamixel SDK, the MCAP/rosbags readers) and
# the patched rustdds's own library tests, all
# inside a private loopback-only network namespace (launch-scripts/netns-run) so DDS
# discovery never leaves the machine. Extra arguments go to `cargo test` (e.g.
# `-p ratbot-core`). The Python packages of those checks (tests/interop/requirements.txt)
# are installed first when missing: outside the namespace, which has no network.
set -eu
cd "$(dirname "$0")/.."
if ! python3 -c "import cyclonedds, dynamixel_sdk, mcap, mcap_ros2, rosbags, yaml" 2>/dev/null; then
  echo "test.sh: installing the Python packages of the interoperability checks"
  python3 -m pip install -q -r tests/interop/requirements.txt || {
    echo "test.sh: cannot install tests/interop/requirements.txt (python3 -m pip failed); the interop checks need it" >&2
    exit 1
  }
fi
# A clean build and test run takes about 5 GB under target/; a full disk shows up as a
# linker crash ("Bus error"), so say it before.
target_fs=${CARGO_TARGET_DIR:-target}
[ -d "$target_fs" ] || target_fs=.
free_kb=$(df -Pk "$target_fs" | awk 'NR == 2 { print $4 }')
if [ "${free_kb:-0}" -lt 6000000 ]; then
  echo "test.sh: warning: only $((free_kb / 1024)) MB free under $target_fs; a clean build and test run needs about 5 GB" >&2
fi
# The namespace has no network: download every crate the build and tests need first
# (the patched rustdds's own tests have their own lock file).
cargo fetch --locked
cargo fetch --locked --manifest-path third_party/rustdds/Cargo.toml
# The MuJoCo twin: its library (launch-scripts/fetch-mujoco.sh, from the mujoco==3.17.0
# wheel) and the cargo features that build the twin with it.
launch-scripts/fetch-mujoco.sh
RATBOT_TWIN_FEATURES=$(cat launch-scripts/mujoco-features)
export RATBOT_TWIN_FEATURES
exec launch-scripts/netns-run sh -c '
  set -eu
  launch-scripts/build.sh --debug --mujoco
  cargo test --workspace --locked --no-fail-fast --features "$RATBOT_TWIN_FEATURES" "$@"
  for check in tests/interop/run.sh tests/interop/two_hosts_cyclone.sh tests/interop/two_hosts_cyclone_intruder.sh nodes/ratbot-servo-emulator/tests/vendor_sdk/run.sh tests/interop/check_bags.sh; do
    if [ -x "$check" ]; then
      echo "== $check"
      "$check"
    fi
  done
  # The patched rustdds (third_party/PATCHES.md) passes its own library tests, with the
  # security feature we build it with; its own target dir, its own lock file.
  echo "== third_party/rustdds: cargo test --lib --features security"
  CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-target}/rustdds-tests CARGO_PROFILE_DEV_DEBUG=line-tables-only \
    cargo test --locked --offline --manifest-path third_party/rustdds/Cargo.toml --lib --features security
' test.sh "$@"
