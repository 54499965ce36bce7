"""`maglev.run` of the straight ride against the `maglev` binary (BENCHMARKS.md, "Python:
batches and runs"), alternating, in one session.

    python benchmarks/python/run.py [--rounds 7] [--maglev target/release/maglev]

The binary writes timeseries.csv, summary.json and no figures (a copy of the scenario with
"figures": "none"); the Python call keeps the rows as NumPy columns and makes the summary.
Wall time of each, best and median of the rounds.
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import tempfile
import time

import maglev

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--maglev", default=str(ROOT / "target/release/maglev"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scenario = json.loads((ROOT / "scenarios/straight-ride.json").read_text())
        scenario["figures"] = "none"
        for key in ("geometry",):
            scenario[key] = str((ROOT / "scenarios" / scenario[key]).resolve())
        scenario["magnet"]["table"] = str((ROOT / "scenarios" / scenario["magnet"]["table"]).resolve())
        path = pathlib.Path(tmp) / "ride.json"
        path.write_text(json.dumps(scenario))
        loaded = maglev.Scenario.load(path)
        binary, python = [], []
        for i in range(args.rounds):
            start = time.perf_counter()
            subprocess.run([args.maglev, "run", str(path), "--out", f"{tmp}/out", "--quiet"], check=True)
            binary.append(time.perf_counter() - start)
            start = time.perf_counter()
            run = maglev.run(loaded)
            python.append(time.perf_counter() - start)
            assert run.ok
    for label, times in (("maglev run (binary)", binary), ("maglev.run (Python)", python)):
        print(f"{label:22} best {min(times) * 1e3:7.1f} ms, median {statistics.median(times) * 1e3:7.1f} ms")
    print(f"ratio Python / binary: best {min(python) / min(binary):.2f}, median {statistics.median(python) / statistics.median(binary):.2f}")


if __name__ == "__main__":
    main()
