"""The closed-loop FMU (FMI 2.0 Co-Simulation) of the straight ride against `maglev run`.

The FMU runs the whole scenario (controllers, timeline, drive) on the same run door as the
command, paused at every communication point: where the points are the recorded rows' times,
its outputs are the rows of `maglev run`'s timeseries.csv.
"""

import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[3]
MAGLEV = os.environ.get("MAGLEV", str(ROOT / "target" / "release" / "maglev"))
SCENARIO = ROOT / "scenarios" / "straight-ride.json"


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    out = tmp_path_factory.mktemp("closed") / "closed-loop.fmu"
    done = subprocess.run(
        [MAGLEV, "fmu", str(SCENARIO), "--out", str(out), "--model", "closed-loop"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="session")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    done = subprocess.run(
        [MAGLEV, "run", str(SCENARIO), "--out", str(out), "--quiet"], capture_output=True, text=True
    )
    assert done.returncode in (0, 3), done.stderr
    with open(out / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    return {name: values[:, i] for i, name in enumerate(header)}


def test_the_closed_loop_fmu_is_valid_and_co_simulation_only(fmu):
    assert validate_fmu(str(fmu)) == []
    description = read_model_description(str(fmu))
    assert description.modelExchange is None
    assert description.coSimulation is not None
    assert description.coSimulation.canSerializeFMUstate
    assert not description.coSimulation.providesDirectionalDerivative
    names = {v.name for v in description.modelVariables}
    assert {"air_gap.magnet_front_left", "current_linkage.magnet_rear_right", "x", "speed"} <= names
    # The timeline's numbers are parameters too.
    assert "/timeline/1/mass" in names


def test_the_closed_loop_fmu_reproduces_maglev_run(fmu, recorded):
    description = read_model_description(str(fmu))
    step = 1.0 / 1000.0  # the scenario's output rate: the recorded rows' times
    watched = ["x", "z", "speed", "air_gap.magnet_front_left", "air_gap.magnet_rear_right",
               "current_linkage.magnet_front_left", "voltage.magnet_rear_left"]
    result = simulate_fmu(
        str(fmu), fmi_type="CoSimulation", stop_time=5.0, output_interval=step, output=watched
    )
    times = recorded["time"]
    assert len(result["time"]) == len(times)
    assert np.max(np.abs(result["time"] - times)) < 1e-9
    for name in watched:
        ours, theirs = result[name], recorded[name]
        scale = max(np.max(np.abs(theirs)), 1e-12)
        assert np.max(np.abs(ours - theirs)) <= 1e-9 * scale, name
    # The ride really levitates and moves (so the comparison is not of two resting vehicles).
    assert np.max(recorded["speed"]) > 0.9
    assert abs(recorded["air_gap.magnet_front_left"][2500] - 2.5e-3) < 2e-4


def test_a_step_that_is_not_a_multiple_of_the_sample_is_refused(fmu):
    with pytest.raises(Exception, match="status"):
        simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=0.01, output_interval=3e-4)


def test_a_heavier_load_changes_the_ride(fmu, recorded):
    result = simulate_fmu(
        str(fmu), fmi_type="CoSimulation", stop_time=2.0, output_interval=1e-3,
        start_values={"/timeline/1/mass": 40.0}, output=["current_linkage.magnet_front_left"],
    )
    # More load, more current to hold the set point once it is on (after 1.5 s).
    loaded = result["current_linkage.magnet_front_left"][-1]
    stock = recorded["current_linkage.magnet_front_left"][2000]
    assert loaded > stock + 1.0


def test_a_saved_closed_loop_state_replays_the_same_steps(fmu, tmp_path):
    """The closed loop's state is where its run has got to; restoring replays the run to it
    (deterministic, its noise seeded), so the steps after it are the same bit for bit."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    description = read_model_description(str(fmu))
    assert description.coSimulation.canGetAndSetFMUstate
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), str(tmp_path)),
                      modelIdentifier="maglev", instanceName="replay")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    r = {v.name: v.valueReference for v in description.modelVariables}
    watched = [r["z"], r["air_gap.magnet_front_left"], r["current_linkage.magnet_rear_right"]]
    t, h = 0.0, 1e-3
    while t < 1.2 - 1e-9:  # levitating, before the load comes on at 1.5 s
        slave.doStep(t, h)
        t += h
    saved = slave.getFMUstate()
    serialised = slave.serializeFMUstate(saved)
    first = []
    for k in range(400):  # through the load's arrival
        slave.doStep(t + k * h, h)
        first.append(slave.getReal(watched))
    for restored in (saved, slave.deSerializeFMUstate(serialised)):
        slave.setFMUstate(restored)
        again = []
        for k in range(400):
            slave.doStep(t + k * h, h)
            again.append(slave.getReal(watched))
        assert again == first
    slave.freeFMUstate(saved)
    slave.terminate()
    slave.freeInstance()
