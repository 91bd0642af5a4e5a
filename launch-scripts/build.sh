#!/bin/sh
# build.sh: the one build of every binary that mock.sh and robot.sh run (and ratbot-ctl,
# ratbot-record, ...). mock.sh and robot.sh --build call exactly this, so after it they
# compile nothing: cargo reuses artifacts only when the package selection and the features
# are the same (a subset of packages unifies features differently and rebuilds).
#
# usage: launch-scripts/build.sh [--debug] [--mujoco]
#   --debug    the dev profile, target/debug (default: --release, target/release)
#   --mujoco   with the MuJoCo twin (needs launch-scripts/fetch-mujoco.sh first): the
#              features in launch-scripts/mujoco-features, which test.sh tests with
# It runs: cargo build --locked --workspace --bins [--release] [--features "..."]
set -eu
cd "$(dirname "$0")/.."
profile=--release
features=""
for a in "$@"; do
  case "$a" in
    --debug) profile="" ;;
    --release) profile=--release ;;
    --mujoco) features=$(cat launch-scripts/mujoco-features) ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "build.sh: unknown option $a (see the header of $0)" >&2; exit 2 ;;
  esac
done
if [ -n "$features" ]; then
  exec cargo build --locked --workspace --bins $profile --features "$features"
fi
exec cargo build --locked --workspace --bins $profile
