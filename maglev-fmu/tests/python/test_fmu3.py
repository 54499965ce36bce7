"""The FMI 3.0 FMUs (plant and closed loop) through FMPy, against their FMI 2.0 twins.

Both versions run the same model: FMI 3 must give what FMI 2 gives (bit for bit where the same
integration runs, the FMU's own in Co-Simulation), its directional derivatives must be FMI 2's,
and its adjoint derivatives their transpose.
"""

import os
import pathlib
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[3]
MAGLEV = os.environ.get("MAGLEV", str(ROOT / "target" / "release" / "maglev"))
SCENARIO = ROOT / "scenarios" / "straight-ride.json"
VOLTAGES = [f"voltage.magnet_{corner}" for corner in
            ("front_left", "front_right", "rear_left", "rear_right")]


def export(tmp_path_factory, *options):
    out = tmp_path_factory.mktemp("fmu") / "model.fmu"
    done = subprocess.run(
        [MAGLEV, "fmu", str(SCENARIO), "--out", str(out), *options],
        capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def plant2(tmp_path_factory):
    return export(tmp_path_factory, "--fmi", "2")


@pytest.fixture(scope="module")
def plant3(tmp_path_factory):
    return export(tmp_path_factory, "--fmi", "3")


@pytest.fixture(scope="module")
def closed3(tmp_path_factory):
    return export(tmp_path_factory, "--fmi", "3", "--model", "closed-loop")


def test_both_fmi3_fmus_are_valid(plant3, closed3):
    for fmu in (plant3, closed3):
        assert validate_fmu(str(fmu)) == []
    description = read_model_description(str(plant3))
    assert description.fmiVersion == "3.0"
    # (FMPy reads FMI 3's plural attribute into no field: the XML itself.)
    with zipfile.ZipFile(plant3) as archive:
        xml = archive.read("modelDescription.xml").decode()
    assert xml.count('providesDirectionalDerivatives="true"') == 2
    assert description.modelExchange.providesAdjointDerivatives
    assert len(description.eventIndicators) == 8
    assert len(description.derivatives) == 16
    assert read_model_description(str(closed3)).modelExchange is None


def lift_off(fmu, fmi_type):
    names = VOLTAGES + ["thrust"]
    values = [100.0] * 4 + [0.0]
    signal = np.array([(0.0, *values), (1.0, *values)],
                      dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    return simulate_fmu(str(fmu), fmi_type=fmi_type, stop_time=0.3, input=signal,
                        output=["air_gap.magnet_front_left", "z"], output_interval=1e-3,
                        relative_tolerance=1e-8)


def test_fmi3_runs_what_fmi2_runs(plant2, plant3):
    cs2, cs3 = lift_off(plant2, "CoSimulation"), lift_off(plant3, "CoSimulation")
    # The FMU's own RK4 and event location: the same numbers in both versions.
    assert np.array_equal(cs2["z"], cs3["z"])
    me3 = lift_off(plant3, "ModelExchange")
    assert 1.0e-3 < me3["air_gap.magnet_front_left"][-1] < 1.5e-3
    assert abs(me3["air_gap.magnet_front_left"][-1] - cs3["air_gap.magnet_front_left"][-1]) < 2e-6


def test_fmi3_derivatives_are_fmi2s_and_the_adjoint_is_their_transpose(plant2, plant3, tmp_path):
    d2 = read_model_description(str(plant2))
    d3 = read_model_description(str(plant3))
    u2, u3 = extract(str(plant2), str(tmp_path / "2")), extract(str(plant3), str(tmp_path / "3"))
    m2 = FMU2Model(guid=d2.guid, unzipDirectory=u2, modelIdentifier="maglev", instanceName="a")
    m3 = FMU3Model(guid=d3.guid, unzipDirectory=u3, modelIdentifier="maglev", instanceName="b")
    r2 = {v.name: v.valueReference for v in d2.modelVariables}
    r3 = {v.name: v.valueReference for v in d3.modelVariables}
    # Lift the vehicle off its stops a little, with currents, in both (start values).
    lifted = [r"z", "z'", "current_linkage.magnet_front_left"], [-1.4e-3, 0.01, 80.0]
    m2.instantiate()
    m2.setupExperiment(startTime=0.0)
    m2.enterInitializationMode()
    m2.setReal([r2[n] for n in lifted[0]], lifted[1])
    m2.exitInitializationMode()
    m3.instantiate()
    m3.enterInitializationMode(startTime=0.0)
    m3.setFloat64([r3[n] for n in lifted[0]], lifted[1])
    m3.exitInitializationMode()
    unknowns = [u.variable.name for u in d3.derivatives] + [u.variable.name for u in d3.outputs]
    knowns = [v.name for v in d3.modelVariables
              if v.causality == "input" or v.name in {"z", "beta", "z'", "gamma'"}]
    for known in knowns:
        j2 = m2.getDirectionalDerivative([r2[u] for u in unknowns], [r2[known]], [1.0])
        j3 = m3.getDirectionalDerivative([r3[u] for u in unknowns], [r3[known]], [1.0])
        assert np.allclose(j2, j3, rtol=0, atol=0), known
    seed = np.linspace(-1.0, 1.0, len(unknowns))
    # (FMPy sizes the sensitivity by the unknowns unless told: it has one value per known.)
    adjoint = m3.getAdjointDerivative([r3[u] for u in unknowns], [r3[k] for k in knowns], seed,
                                      nSensitivity=len(knowns))
    columns = np.array([m3.getDirectionalDerivative([r3[u] for u in unknowns], [r3[k]], [1.0])
                        for k in knowns])
    assert np.allclose(adjoint, columns @ seed, rtol=1e-12, atol=1e-12)
    for m in (m2, m3):
        m.terminate()
        m.freeInstance()


def test_an_fmi3_saved_state_replays_the_same_steps(plant3, tmp_path):
    d3 = read_model_description(str(plant3))
    unzipped = extract(str(plant3), str(tmp_path))
    slave = FMU3Slave(guid=d3.guid, unzipDirectory=unzipped, modelIdentifier="maglev",
                      instanceName="s")
    slave.instantiate()
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    r = {v.name: v.valueReference for v in d3.modelVariables}
    slave.setFloat64([r[v] for v in VOLTAGES], [100.0] * 4)
    t, h = 0.0, 2e-3
    for _ in range(10):
        slave.doStep(t, h)
        t += h
    saved = slave.getFMUState()
    serialised = slave.serializeFMUState(saved)
    watched = [r["air_gap.magnet_front_left"], r["z"], r["time"]]
    first = []
    for k in range(20):
        slave.doStep(t + k * h, h)
        first.append(slave.getFloat64(watched))
    for restored in (saved, slave.deserializeFMUState(serialised)):
        slave.setFMUState(restored)
        again = []
        for k in range(20):
            slave.doStep(t + k * h, h)
            again.append(slave.getFloat64(watched))
        assert again == first
    slave.terminate()
    slave.freeInstance()


def test_the_fmi3_closed_loop_is_the_fmi2_closed_loop(closed3, tmp_path_factory):
    closed2 = export(tmp_path_factory, "--fmi", "2", "--model", "closed-loop")
    watched = ["z", "air_gap.magnet_front_left", "current_linkage.magnet_rear_right", "speed"]
    runs = [simulate_fmu(str(f), fmi_type="CoSimulation", stop_time=3.0, output_interval=1e-3,
                         output=watched) for f in (closed2, closed3)]
    for name in watched:
        assert np.array_equal(runs[0][name], runs[1][name]), name
