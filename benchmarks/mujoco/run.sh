#!/usr/bin/env bash
# Peer benchmark against MuJoCo's C API (outside CI; BENCHMARKS.md, "MuJoCo's C API: the peer").
#
#   benchmarks/mujoco/run.sh [bench.c options, e.g. --runs 9 --seconds 0.5]
#
# Downloads the MuJoCo 3.3.0 wheel for CPython 3.11 on manylinux x86_64 with pip (into
# target/mujoco/, once), unpacks libmujoco.so and the C headers it ships under
# mujoco/include, compiles bench.c with gcc -O2 against them (rpath to the unpacked library),
# and runs it on the two models. No Python code is timed: pip only fetches the file.
#
# Environment: MUJOCO_VERSION (default 3.3.0), MUJOCO_CACHE (default target/mujoco under the
# repository), CC (default gcc).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
version="${MUJOCO_VERSION:-3.3.0}"
cache="${MUJOCO_CACHE:-$root/target/mujoco}"
cc="${CC:-gcc}"
unpacked="$cache/mujoco-$version"

mkdir -p "$cache"
if [ ! -f "$unpacked/mujoco/libmujoco.so.$version" ]; then
  wheel="$(ls "$cache"/mujoco-"$version"-cp311-*manylinux*x86_64*.whl 2>/dev/null | head -1 || true)"
  if [ -z "$wheel" ]; then
    python3 -m pip download "mujoco==$version" --no-deps --only-binary=:all: \
      --platform manylinux_2_17_x86_64 --python-version 3.11 -d "$cache" >&2
    wheel="$(ls "$cache"/mujoco-"$version"-cp311-*manylinux*x86_64*.whl | head -1)"
  fi
  rm -rf "$unpacked"
  mkdir -p "$unpacked"
  # a wheel is a zip file; unpack only the library and the headers
  python3 - "$wheel" "$unpacked" <<'EOF'
import sys, zipfile
wheel, out = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(wheel) as z:
    names = [n for n in z.namelist()
             if n.startswith("mujoco/include/") or n.startswith("mujoco/libmujoco.so")]
    z.extractall(out, names)
EOF
fi

lib="$unpacked/mujoco"
include="$lib/include"
if [ ! -f "$include/mujoco/mujoco.h" ]; then
  echo "run.sh: the wheel has no C headers under mujoco/include; bench.c needs them" >&2
  exit 1
fi
# the wheel has only the versioned file; give the linker the name it looks for
ln -sf "libmujoco.so.$version" "$lib/libmujoco.so"

bin="$cache/bench"
"$cc" -O2 -std=c11 -D_POSIX_C_SOURCE=199309L -Wall -Wextra -o "$bin" "$here/bench.c" \
  -I"$include" -L"$lib" -lmujoco -Wl,-rpath,"$lib" -lm

echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //'), $(nproc) cores"
echo "load:$(uptime | sed 's/.*load average//')"
echo "compiler: $("$cc" --version | head -1), -O2"
for model in sprung-conveyor conveyor; do
  echo
  "$bin" "$here/$model.xml" "$@"
done
