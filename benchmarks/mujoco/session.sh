#!/usr/bin/env bash
# Both sides of the peer benchmark in one session, back to back (BENCHMARKS.md, "MuJoCo's C
# API: the peer"): MuJoCo (run.sh), our criterion groups for the sprung conveyor and the
# single-body conveyor, MuJoCo again; ROUNDS times (default 1). Prints the CPU and the load
# average between the steps, and our figures per state (criterion's estimate of the time per
# 64 states divided by 64, and the fastest of criterion's samples, to set beside MuJoCo's
# best run). The machine is shared: compare figures of one round only.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
cd "$root"
rounds="${ROUNDS:-1}"

ours() {
  python3 - "$root/target/criterion" "$@" <<'EOF'
import json, os, sys
base = sys.argv[1]
for group_id in sys.argv[2:]:
    group, bench_id = group_id.split("/")
    d = os.path.join(base, group, bench_id, "new")
    estimate = json.load(open(os.path.join(d, "estimates.json")))
    sample = json.load(open(os.path.join(d, "sample.json")))
    fastest = min(t / n for t, n in zip(sample["times"], sample["iters"]))
    # the slope estimate is what criterion prints as `time:` (per 64 states)
    key = "slope" if estimate.get("slope") else "mean"
    print(f"  {group_id:40s} {estimate[key]['point_estimate'] / 64:8.1f} ns per state "
          f"(criterion's {key}), fastest sample {fastest / 64:8.1f}")
EOF
}

echo "$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //'), $(nproc) cores"
for round in $(seq 1 "$rounds"); do
  echo "== round $round, $(date -u +%H:%M:%S) UTC, load:$(uptime | sed 's/.*load average//')"
  "$here/run.sh"
  echo "-- ours, load:$(uptime | sed 's/.*load average//')"
  cargo bench -q -p maglev-dynamics --bench multibody -- sprung_conveyor > /dev/null 2>&1
  ours multibody/sprung_conveyor_generated multibody/sprung_conveyor_recursive \
    multibody/sprung_conveyor_tape
  cargo bench -q -p maglev-dynamics --bench dynamics -- dynamics/ > /dev/null 2>&1
  ours dynamics/generated dynamics/hand_written dynamics/tape
  echo "-- MuJoCo again, load:$(uptime | sed 's/.*load average//')"
  "$here/run.sh"
  echo "== end of round $round, load:$(uptime | sed 's/.*load average//')"
done
