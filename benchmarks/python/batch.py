"""Batched M, k and g from Python (BENCHMARKS.md, "Python: batches and runs"), against the
peers' Python APIs on the same vehicles, in one process.

    python benchmarks/python/batch.py [--seconds 0.2] [--runs 7]

Needs the `maglev` package (pip install ./python) and NumPy; MuJoCo (`mujoco`) and Pinocchio
(`pin`) are timed where they import. Per state, for N = 1, 100 and 10 000 states:

- maglev: one call `dynamics.equations(q, qd)` of all N states (M, k and g of paper eq. 2,
  the generated engine, arrays (N, n) in, (N, n, n) and (N, n) out);
- MuJoCo: for each state qpos and qvel set, then mj_kinematics, mj_comPos, mj_makeM
  (mj_crb before 4.0), mj_comVel, mj_passive, mj_rne (M, the bias forces with gravity, the
  joints' springs) and mj_fullM (M as a dense matrix, as ours is): MuJoCo's Python API has no
  batch of these;
- Pinocchio: for each state crba (M) and nonLinearEffects (C v + g), on the model built from
  the same MJCF file (pin.buildModelFromMJCF).

The vehicles are benchmarks/mujoco/conveyor.xml and sprung-conveyor.xml, the MJCF equivalents
of geometry/conveyor.json and sprung-conveyor.json (benchmarks/mujoco/check.sh). Best of
`runs` runs of about `seconds` each, ns per state.
"""

import argparse
import pathlib
import time

import numpy as np

import maglev

ROOT = pathlib.Path(__file__).resolve().parents[2]
SIZES = (1, 100, 10_000)


def best(call, seconds, runs):
    """Best time of one call [s] over `runs` runs of about `seconds`."""
    call()
    repeats = 1
    while True:
        start = time.perf_counter()
        for _ in range(repeats):
            call()
        elapsed = time.perf_counter() - start
        if elapsed > seconds / 4 or repeats > 1 << 20:
            break
        repeats *= 2
    repeats = max(1, int(repeats * seconds / max(elapsed, 1e-9)))
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        for _ in range(repeats):
            call()
        times.append((time.perf_counter() - start) / repeats)
    return min(times)


def states(n, count, seed):
    rng = np.random.default_rng(seed)
    q = np.concatenate([rng.uniform(-2, 2, (count, 3)), rng.uniform(-0.05, 0.05, (count, n - 3))], axis=1)
    return np.ascontiguousarray(q), rng.uniform(-1, 1, (count, n))


def ours(name, count, seconds, runs):
    dynamics = maglev.Geometry.builtin(name).dynamics()
    q, qd = states(dynamics.coordinate_count, count, 1)
    return best(lambda: dynamics.equations(q, qd), seconds, runs) / count


def mujoco_time(xml, count, seconds, runs):
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(2)
    qpos = np.zeros((count, model.nq))
    qpos[:, :3] = rng.uniform(-2, 2, (count, 3))
    half = rng.uniform(-0.025, 0.025, (count, 3))
    qpos[:, 3] = 1.0
    qpos[:, 4:7] = half
    qpos[:, 3:7] /= np.linalg.norm(qpos[:, 3:7], axis=1, keepdims=True)
    qpos[:, 7:] = rng.uniform(-0.05, 0.05, (count, model.nq - 7))
    qvel = rng.uniform(-1, 1, (count, model.nv))
    dense = np.zeros((model.nv, model.nv))
    # MuJoCo 4 makes M with mj_makeM and reads it from `d` in mj_fullM; 3.3 has mj_crb and qM.
    make_m = getattr(mujoco, "mj_makeM", None) or mujoco.mj_crb
    if hasattr(data, "qM"):
        def full_m():
            mujoco.mj_fullM(model, dense, data.qM)
    else:
        def full_m():
            mujoco.mj_fullM(model, data, dense)

    def call():
        for i in range(count):
            data.qpos[:] = qpos[i]
            data.qvel[:] = qvel[i]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            make_m(model, data)
            mujoco.mj_comVel(model, data)
            mujoco.mj_passive(model, data)
            mujoco.mj_rne(model, data, 0, data.qfrc_bias)
            full_m()

    return best(call, seconds, runs) / count, mujoco.__version__


def pinocchio_time(xml, count, seconds, runs):
    import pinocchio

    model = pinocchio.buildModelFromMJCF(str(xml))
    data = model.createData()
    qs = [pinocchio.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)) for _ in range(count)]
    vs = [np.random.default_rng(i).uniform(-1, 1, model.nv) for i in range(count)]

    def call():
        for q, v in zip(qs, vs):
            pinocchio.crba(model, data, q)
            pinocchio.nonLinearEffects(model, data, q, v)

    return best(call, seconds, runs) / count, pinocchio.__version__


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=0.2)
    parser.add_argument("--runs", type=int, default=7)
    args = parser.parse_args()
    vehicles = [("conveyor", ROOT / "benchmarks/mujoco/conveyor.xml"),
                ("sprung-conveyor", ROOT / "benchmarks/mujoco/sprung-conveyor.xml")]
    print("ns per state (best of runs):")
    for name, xml in vehicles:
        for count in SIZES:
            line = f"{name:16} N = {count:6}: maglev {ours(name, count, args.seconds, args.runs) * 1e9:9.1f}"
            for label, timer in (("MuJoCo", mujoco_time), ("Pinocchio", pinocchio_time)):
                try:
                    seconds, version = timer(xml, count, args.seconds, args.runs)
                    line += f"   {label} {version} {seconds * 1e9:9.1f}"
                except ImportError:
                    line += f"   {label}: not installed"
            print(line, flush=True)


if __name__ == "__main__":
    main()
