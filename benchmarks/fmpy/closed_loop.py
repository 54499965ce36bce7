"""The closed-loop straight ride through FMPy's Co-Simulation loop against `maglev run`.

Run from the repository (after `cargo build --release -p maglev-cli -p maglev-fmu-abi`), with a
Python that has FMPy (maglev-fmu/tests/python/requirements.txt):

    python benchmarks/fmpy/closed_loop.py

Both sides run the 5 s straight ride; `maglev run` with `"figures": "none"` (it still writes
timeseries.csv and summary.json), FMPy stepping the FMU at the output rate (1 ms) and keeping
no outputs. Wall times, best of five, in one run.
"""

import json
import os
import pathlib
import subprocess
import tempfile
import time

from fmpy import extract, simulate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
MAGLEV = os.environ.get("MAGLEV", str(ROOT / "target" / "release" / "maglev"))


def best(f, repeat=5):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    ride = json.loads((ROOT / "scenarios" / "straight-ride.json").read_text())
    ride["geometry"] = str(ROOT / "geometry" / "conveyor.json")
    ride["magnet"]["table"] = str(ROOT / "geometry" / "hybrid-magnet.json")
    ride["figures"] = "none"
    scenario = tmp / "ride.json"
    scenario.write_text(json.dumps(ride))
    fmu = tmp / "ride.fmu"
    subprocess.run([MAGLEV, "fmu", str(scenario), "--out", str(fmu), "--model", "closed-loop"],
                   check=True, capture_output=True)
    run = best(lambda: subprocess.run([MAGLEV, "run", str(scenario), "--out", str(tmp / "out"),
                                       "--quiet"], check=True, capture_output=True))
    fmpy = best(lambda: simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=5.0,
                                     output_interval=1e-3, output=[]))
    # The same, with the archive extracted once beforehand (simulate_fmu unzips the 10 MB
    # binary on every call otherwise).
    unzipped = extract(str(fmu), str(tmp / "unzipped"))
    loop = best(lambda: simulate_fmu(unzipped, fmi_type="CoSimulation", stop_time=5.0,
                                     output_interval=1e-3, output=[]))
    print(f"maglev run (no figures):            {run * 1e3:.1f} ms")
    print(f"FMPy, closed-loop FMU:              {fmpy * 1e3:.1f} ms ({fmpy / run:.2f}x)")
    print(f"FMPy, closed-loop FMU, unzipped:    {loop * 1e3:.1f} ms ({loop / run:.2f}x)")
