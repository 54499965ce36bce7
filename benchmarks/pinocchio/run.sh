#!/usr/bin/env bash
# Peer benchmark against Pinocchio's C++ API (outside CI; BENCHMARKS.md, "Derivatives").
#
#   benchmarks/pinocchio/run.sh [bench.cpp options, e.g. --runs 9 --seconds 0.5]
#   benchmarks/pinocchio/run.sh --with-ours   # then ours, in the same session
#
# Installs Pinocchio 4.1.0 (the `pin` package of the Python registry, which ships
# libpinocchio_default.so and the C++ headers, with Boost's) and Eigen's headers
# (`cmeel-eigen`) into a virtual environment under target/pinocchio (once), compiles bench.cpp
# with g++ -O2 against them (about 90 s: Pinocchio is templates) and runs it. No Python code is
# timed: pip only installs the files.
#
# Environment: PIN_VERSION (default 4.1.0), PIN_CACHE (default target/pinocchio under the
# repository), CXX (default g++).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
version="${PIN_VERSION:-4.1.0}"
cache="${PIN_CACHE:-$root/target/pinocchio}"
cxx="${CXX:-g++}"
with_ours=0
args=()
for a in "$@"; do
  if [ "$a" = "--with-ours" ]; then with_ours=1; else args+=("$a"); fi
done

venv="$cache/venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet "pin==$version" cmeel-eigen >&2
fi
prefix="$("$venv/bin/python" -c 'import cmeel, sys; print(cmeel.__path__[0] + ".prefix")' 2>/dev/null \
  || ls -d "$venv"/lib/python3*/site-packages/cmeel.prefix)"
if [ ! -f "$prefix/include/pinocchio/algorithm/aba-derivatives.hpp" ]; then
  echo "run.sh: no Pinocchio headers under $prefix/include" >&2
  exit 1
fi

bin="$cache/bench"
if [ ! -x "$bin" ] || [ "$here/bench.cpp" -nt "$bin" ]; then
  # Pinocchio's joint variant has more types than Boost.MPL's preprocessed lists allow.
  "$cxx" -O2 -std=c++17 -DNDEBUG -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS \
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -I"$prefix/include" -I"$prefix/include/eigen3" -o "$bin" "$here/bench.cpp" \
    -L"$prefix/lib" -lpinocchio_default -Wl,-rpath,"$prefix/lib"
fi

echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //'), $(nproc) cores"
echo "load:$(uptime | sed 's/.*load average//')"
echo "compiler: $("$cxx" --version | head -1), -O2; Pinocchio $version"
"$bin" "${args[@]}"
if [ "$with_ours" = 1 ]; then
  echo
  echo "ours (criterion; per 64 states):"
  (cd "$root" && cargo bench -p maglev-dynamics --bench derivatives -- --warm-up-time 1 \
    --measurement-time 3 2>/dev/null | grep -E '^derivatives/|time:' | grep -v change)
fi
