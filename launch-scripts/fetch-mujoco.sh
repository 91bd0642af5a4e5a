#!/bin/sh
# fetch-mujoco.sh: puts MuJoCo 3.17.0's shared library into third_party/mujoco/lib/ (ignored
# by git) for the MuJoCo twin (nodes/lib/ratbot-twin, cargo feature `mujoco`).
#
# The library comes from the official `mujoco==3.17.0` wheel on PyPI (`pip download`, no
# install): the wheel holds mujoco/libmujoco.so.3.17.0 (needs only libc/libm, glibc 2.27).
# We keep that file and add the unversioned `libmujoco.so` symlink that the mujoco-rs build
# script looks for. .cargo/config.toml points MUJOCO_DYNAMIC_LINK_DIR at this folder and
# the crates that link it put it in their rpath, so nothing else needs setting.
#
# usage: launch-scripts/fetch-mujoco.sh [--check]
#   --check   only say whether the library is there (exit 0) or not (exit 1)
# Needs python3 with pip and the network (PyPI); does nothing when the library is there.
set -eu
version=3.17.0
root=$(cd "$(dirname "$0")/.." && pwd)
lib=$root/third_party/mujoco/lib
have() { [ -f "$lib/libmujoco.so.$version" ] && [ -e "$lib/libmujoco.so" ]; }
if [ "${1:-}" = --check ]; then
  if have; then echo "fetch-mujoco.sh: $lib/libmujoco.so.$version present"; exit 0; fi
  echo "fetch-mujoco.sh: no MuJoCo library in $lib; run launch-scripts/fetch-mujoco.sh" >&2
  exit 1
fi
if have; then
  exit 0
fi
case "$(uname -m)" in
  x86_64|amd64) arch=x86_64 ;;
  aarch64|arm64) arch=aarch64 ;;
  *) echo "fetch-mujoco.sh: no mujoco $version wheel for $(uname -m)" >&2; exit 1 ;;
esac
command -v python3 >/dev/null || { echo "fetch-mujoco.sh: needs python3 (with pip)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "fetch-mujoco.sh: downloading the mujoco==$version wheel ($arch) from PyPI for libmujoco.so"
# The library inside does not depend on the Python version: ask for one fixed wheel (the
# cp311 manylinux_2_28 one) whatever python3 this machine has.
if ! python3 -m pip download --quiet --no-deps --only-binary=:all: \
  --platform "manylinux_2_28_$arch" --python-version 3.11 --implementation cp --abi cp311 \
  "mujoco==$version" -d "$tmp"; then
  echo "fetch-mujoco.sh: pip download mujoco==$version failed (network? pip missing: apt-get install python3-pip)" >&2
  exit 1
fi
mkdir -p "$lib"
python3 - "$tmp" "$lib" "$version" <<'PY'
import glob, os, sys, zipfile
tmp, lib, version = sys.argv[1:]
wheels = glob.glob(os.path.join(tmp, "mujoco-*.whl"))
if len(wheels) != 1:
    sys.exit(f"fetch-mujoco.sh: expected one wheel, found {wheels}")
name = f"mujoco/libmujoco.so.{version}"
with zipfile.ZipFile(wheels[0]) as z:
    data = z.read(name)
out = os.path.join(lib, f"libmujoco.so.{version}")
with open(out + ".part", "wb") as f:
    f.write(data)
os.chmod(out + ".part", 0o755)
os.replace(out + ".part", out)
PY
ln -sf "libmujoco.so.$version" "$lib/libmujoco.so"
echo "fetch-mujoco.sh: $lib/libmujoco.so.$version"
