"""Every shipped scenario exports, in both versions and as both models, to an FMU that
`fmpy.validate_fmu` finds nothing wrong with and that runs: the rigid conveyor on the straight
ride and levitating in the bend, and the sprung conveyor, a tree of bodies (24 states); on
flexible rails both, the plant with the spans' modes among its states (it refuses rail
joints, saying so); a line of vehicles is refused by both models."""

import json
import os
import pathlib
import subprocess

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[3]
MAGLEV = os.environ.get("MAGLEV", str(ROOT / "target" / "release" / "maglev"))
SCENARIOS = sorted((ROOT / "scenarios").glob("*.json"))


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda p: p.stem)
@pytest.mark.parametrize("fmi", ["2", "3"])
@pytest.mark.parametrize("model", ["plant", "closed-loop"])
def test_every_scenario_exports_a_valid_fmu_that_runs(scenario, fmi, model, tmp_path):
    out = tmp_path / "model.fmu"
    done = subprocess.run(
        [MAGLEV, "fmu", str(scenario), "--out", str(out), "--fmi", fmi, "--model", model],
        capture_output=True, text=True,
    )
    content = json.loads(scenario.read_text())
    if "vehicles" in content:
        # A line of vehicles is not one vehicle's model: refused, naming the field.
        assert done.returncode != 0
        assert scenario.name in done.stderr and "field `vehicles`" in done.stderr, done.stderr
        return
    guideway = content.get("guideway", {})
    if model == "plant" and "joints" in guideway.get("irregularity", {}):
        # The plant FMU refuses rail joints, naming the file and the field.
        assert done.returncode != 0
        assert scenario.name in done.stderr and "guideway.irregularity.joints" in done.stderr, done.stderr
        return
    assert done.returncode == 0, done.stderr
    assert validate_fmu(str(out)) == []
    description = read_model_description(str(out))
    step = float(description.defaultExperiment.stepSize)
    kinds = ["CoSimulation"] + (["ModelExchange"] if model == "plant" else [])
    for kind in kinds:
        result = simulate_fmu(str(out), fmi_type=kind, stop_time=50 * step,
                              output_interval=5 * step)
        gaps = [n for n in result.dtype.names if n.startswith("air_gap.")]
        assert len(gaps) >= 4
        # Between the stops (1.5 and 4 mm, pressed in a little): at rest on the lower ones or
        # levitating, as the scenario starts.
        assert all(1.0e-3 < result[g][-1] < 4.5e-3 for g in gaps), (kind, result[-1])
