#!/usr/bin/env bash
# Are the MJCF models the same vehicles as our geometry files? Compares M and g - k of
# MuJoCo (bench --check) with `maglev dynamics --engine reference` at one state where the two
# sets of coordinates coincide (identity orientation, angular velocity about z only: there
# the Cardan rates are the body's angular velocity and their map has zero time derivative;
# MuJoCo's free-joint translation is in world axes, ours too). Run benchmarks/mujoco/run.sh
# first (it builds target/mujoco/bench); MAGLEV names the maglev binary (default
# target/release/maglev, `cargo build --release -p maglev-cli`).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bench="${MUJOCO_CACHE:-$root/target/mujoco}/bench"
maglev="${MAGLEV:-$root/target/release/maglev}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

for model in sprung-conveyor conveyor; do
  "$bench" "$here/$model.xml" --check > "$tmp/mujoco.json"
  python3 - "$tmp/mujoco.json" "$tmp/state.json" <<'EOF'
import json, sys
m = json.load(open(sys.argv[1]))
json.dump({"Y": m["Y"], "Yd": m["Yd"], "g0": 9.81}, open(sys.argv[2], "w"))
EOF
  "$maglev" dynamics --geometry "$root/geometry/$model.json" --state "$tmp/state.json" \
    --engine reference > "$tmp/maglev.json"
  python3 - "$model" "$tmp/mujoco.json" "$tmp/maglev.json" <<'EOF'
import json, sys
name, mj, ours = sys.argv[1], json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
n = len(mj["Yd"])
dm = max(abs(mj["mass_matrix"][i][j] - ours["mass_matrix"][i][j])
         for i in range(n) for j in range(n))
g_minus_k = [g - k for g, k in zip(ours["generalized_forces"], ours["gyroscopic"])]
dg = max(abs(a - b) for a, b in zip(mj["g_minus_k"], g_minus_k))
scale_m = max(abs(x) for row in ours["mass_matrix"] for x in row)
scale_g = max(1.0, max(abs(x) for x in g_minus_k))
ok = dm <= 1e-9 * scale_m and dg <= 1e-9 * scale_g
print(f"{name}: {n} coordinates; max |M_mujoco - M_ours| = {dm:.3g} (largest entry {scale_m:.4g}), "
      f"max |(g - k)_mujoco - (g - k)_ours| = {dg:.3g} (largest {scale_g:.4g}): "
      + ("same" if ok else "DIFFERENT"))
sys.exit(0 if ok else 1)
EOF
done
