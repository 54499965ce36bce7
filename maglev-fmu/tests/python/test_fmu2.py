"""The plant FMU (FMI 2.0) as an importer sees it, through FMPy.

The FMU is exported once per session by the `maglev` binary named in MAGLEV (default: the
workspace's target/release/maglev) from scenarios/straight-ride.json: the conveyor resting on
its lower stops. The checks are independent of our own numbers where they can be: FMPy
validates the model description against the standard's schema, FMPy's CVode integrates the
Model Exchange interface, the directional derivatives are compared with central differences of
the derivatives the FMU reports, and the stops' equilibrium is checked against the weight.
"""

import ctypes
import json
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[3]
MAGLEV = os.environ.get("MAGLEV", str(ROOT / "target" / "release" / "maglev"))
SCENARIO = ROOT / "scenarios" / "straight-ride.json"
GRAVITY = 9.81


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmu") / "plant.fmu"
    done = subprocess.run(
        [MAGLEV, "fmu", str(SCENARIO), "--out", str(out)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert "FMI 2.0" in done.stdout
    return out


@pytest.fixture(scope="session")
def description(fmu):
    # validate=True checks the XML against the FMI 2.0 schema and the standard's rules that
    # FMPy knows (units defined, derivatives of states, model structure indices).
    return read_model_description(str(fmu), validate=True)


@pytest.fixture(scope="session")
def unzipped(fmu, tmp_path_factory):
    return extract(str(fmu), str(tmp_path_factory.mktemp("unzipped")))


def refs(description):
    return {v.name: v.valueReference for v in description.modelVariables}


def make(description, unzipped, kind=FMU2Model, name="plant", messages=None):
    instance = kind(
        guid=description.guid,
        unzipDirectory=unzipped,
        modelIdentifier=description.modelExchange.modelIdentifier,
        instanceName=name,
    )
    callbacks = None
    if messages is not None:
        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        def logger(env, instance_name, status, category, message):
            messages.append((status, message.decode()))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = ctypes.cast(None, type(callbacks.allocateMemory))
        callbacks.freeMemory = ctypes.cast(None, type(callbacks.freeMemory))
        instance._keep = (logger, callbacks)
    instance.instantiate(callbacks=callbacks)
    return instance


def initialised(description, unzipped, kind=FMU2Model, parameters=None, name="plant"):
    instance = make(description, unzipped, kind, name)
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    r = refs(description)
    for key, value in (parameters or {}).items():
        instance.setReal([r[key]], [value])
    instance.exitInitializationMode()
    if kind is FMU2Model:
        instance.newDiscreteStates()
        instance.enterContinuousTimeMode()
    return instance


def states_of(instance, n):
    x = (ctypes.c_double * n)()
    instance.getContinuousStates(x, n)
    return np.array(x)


def derivatives_at(instance, x):
    n = len(x)
    instance.setContinuousStates((ctypes.c_double * n)(*x), n)
    dx = (ctypes.c_double * n)()
    instance.getDerivatives(dx, n)
    return np.array(dx)


def test_the_model_description_is_valid_and_complete(fmu, description):
    # FMPy's whole check of an FMU: schema, names, model structure, start values, units.
    assert validate_fmu(str(fmu)) == []
    assert description.fmiVersion == "2.0"
    assert description.modelExchange.providesDirectionalDerivative
    assert description.coSimulation.providesDirectionalDerivative
    assert description.modelExchange.canGetAndSetFMUstate
    assert description.coSimulation.canSerializeFMUstate
    names = [v.name for v in description.modelVariables]
    heads = [n[len("voltage."):] for n in names if n.startswith("voltage.")]
    assert len(heads) == 4
    for head in heads:
        for prefix in ("air_gap.", "lateral_offset.", "current.", "current_linkage."):
            assert prefix + head in names
    # Y, Yd and the four current linkages; two event indicators per head.
    assert len(description.derivatives) == 16
    assert description.numberOfEventIndicators == 8
    for name in ("thrust", "load_force.z", "speed", "position.x", "attitude.gamma", "load.mass"):
        assert name in names
    # Y' = Yd: each derivative of a coordinate depends on its rate alone.
    der_x = next(u for u in description.derivatives if u.variable.name == "der(x)")
    assert [v.name for v in der_x.dependencies] == ["x'"]
    # An air gap depends on the pose, not on the rates or the voltages.
    gap = next(u for u in description.outputs if u.variable.name.startswith("air_gap."))
    depends = {v.name for v in gap.dependencies}
    assert {"z", "alpha", "beta"} <= depends
    assert not any(n.endswith("'") or n.startswith("voltage.") for n in depends)


def test_at_rest_on_the_stops_the_stop_forces_carry_the_weight(description, unzipped):
    """At the start every head presses into its lower stop; with the voltages of the start
    (zero) the vehicle is nearly in equilibrium (the scenario's start takes the magnets' force
    at the stop's gap, not at the slightly larger gap of the pressed stop): the accelerations
    are a small fraction of g, the rates zero."""
    instance = initialised(description, unzipped)
    n = len(description.derivatives)
    x = states_of(instance, n)
    dx = derivatives_at(instance, x)
    assert np.all(dx[:6] == 0.0), dx
    assert np.all(np.abs(dx[6:12]) < 0.02 * GRAVITY), dx
    r = refs(description)
    gaps = instance.getReal([r[n] for n in refs(description) if n.startswith("air_gap.")])
    assert all(abs(g - 4.0e-3) < 1e-4 for g in gaps), gaps
    instance.terminate()
    instance.freeInstance()


def test_directional_derivatives_match_central_differences(description, unzipped):
    instance = initialised(description, unzipped)
    r = refs(description)
    n = len(description.derivatives)
    x0 = states_of(instance, n)
    # Off the stops' contact states' edges: a little lifted, moving, with currents.
    x0[2] += 1e-4
    x0[6:12] += [0.1, -0.05, 0.02, 0.01, -0.02, 0.03]
    x0[12:] += 50.0
    states = [v.name for v in description.modelVariables if v.valueReference < n]
    derivatives = [u.variable.valueReference for u in description.derivatives]
    outputs = [u.variable.valueReference for u in description.outputs]
    voltages = [r[s] for s in r if s.startswith("voltage.")]
    instance.setContinuousStates((ctypes.c_double * n)(*x0), n)
    for j, name in enumerate(states):
        exact = instance.getDirectionalDerivative(derivatives + outputs, [r[name]], [1.0])
        h = 1e-6 * max(abs(x0[j]), 1.0) if j >= 3 else 1e-7
        up, down = x0.copy(), x0.copy()
        up[j] += h
        down[j] -= h
        rates = (derivatives_at(instance, up) - derivatives_at(instance, down)) / (2 * h)
        instance.setContinuousStates((ctypes.c_double * n)(*up), n)
        out_up = np.array(instance.getReal(outputs))
        instance.setContinuousStates((ctypes.c_double * n)(*down), n)
        out_down = np.array(instance.getReal(outputs))
        instance.setContinuousStates((ctypes.c_double * n)(*x0), n)
        differences = np.concatenate([rates, (out_up - out_down) / (2 * h)])
        scale = np.maximum(np.abs(differences), 1.0)
        wrong = np.flatnonzero(np.abs(np.array(exact) - differences) > 1e-5 * scale)
        unknown_names = [description.modelVariables[k].name for k in derivatives + outputs]
        assert len(wrong) == 0, [
            (f"d {unknown_names[k]} / d {name}", exact[k], differences[k]) for k in wrong
        ]
    loads = [r[f"load_force.{axis}"] for axis in "xyz"]
    for vr in voltages + [r["thrust"]] + loads:
        exact = np.array(instance.getDirectionalDerivative(derivatives, [vr], [1.0]))
        (u,) = instance.getReal([vr])
        instance.setReal([vr], [u + 1.0])
        up = derivatives_at(instance, x0)
        instance.setReal([vr], [u - 1.0])
        down = derivatives_at(instance, x0)
        instance.setReal([vr], [u])
        # x' is affine in the voltages and the thrust.
        assert np.allclose(exact, (up - down) / 2.0, rtol=1e-9, atol=1e-12)
    instance.terminate()
    instance.freeInstance()


def lift_off(description, fmu, fmi_type, **options):
    """A voltage step on every coil: the vehicle leaves its lower stops and is pulled up to the
    upper ones, two state events per head."""
    volts = 100.0
    names = [v.name for v in description.modelVariables if v.name.startswith("voltage.")]
    names.append("thrust")
    values = [volts] * (len(names) - 1) + [0.0]
    signal = np.array([(0.0, *values), (1.0, *values)],
                      dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    return simulate_fmu(
        str(fmu),
        fmi_type=fmi_type,
        stop_time=0.3,
        input=signal,
        output=["air_gap.magnet_front_left", "air_gap.magnet_rear_right", "current.magnet_front_left", "z"],
        output_interval=1e-3,
        **options,
    )


def test_model_exchange_and_co_simulation_lift_the_vehicle_to_the_upper_stops(description, fmu):
    me = lift_off(description, fmu, "ModelExchange", relative_tolerance=1e-8)
    cs = lift_off(description, fmu, "CoSimulation")
    for result in (me, cs):
        assert result["air_gap.magnet_front_left"][0] > 3.9e-3
        # Pulled up onto the upper stops (1.5 mm), pressing into them.
        assert 1.0e-3 < result["air_gap.magnet_front_left"][-1] < 1.5e-3
        assert result["current.magnet_front_left"][-1] > 1.0
    # CVode with event location against the FMU's own RK4 with bisection.
    assert abs(me["air_gap.magnet_front_left"][-1] - cs["air_gap.magnet_front_left"][-1]) < 2e-6
    # (Model Exchange has a row more at each event.)
    me_z = np.interp(cs["time"], me["time"], me["z"])
    assert np.max(np.abs(me_z - cs["z"])) < 2e-5


def test_a_saved_state_replays_the_same_steps(description, unzipped):
    slave = initialised(description, unzipped, kind=FMU2Slave)
    r = refs(description)
    voltages = [r[s] for s in r if s.startswith("voltage.")]
    slave.setReal(voltages, [100.0] * len(voltages))
    watched = [r["air_gap.magnet_front_left"], r["z"], r["current.magnet_front_left"]]
    t, h = 0.0, 2e-3
    for _ in range(10):
        slave.doStep(t, h)
        t += h
    saved = slave.getFMUstate()
    serialised = slave.serializeFMUstate(saved)
    first = []
    for k in range(20):
        slave.doStep(t + k * h, h)
        first.append(slave.getReal(watched))
    for restored in (saved, slave.deSerializeFMUstate(serialised)):
        slave.setFMUstate(restored)
        again = []
        for k in range(20):
            slave.doStep(t + k * h, h)
            again.append(slave.getReal(watched))
        assert again == first
    slave.freeFMUstate(saved)
    slave.terminate()
    slave.freeInstance()


def test_two_instances_with_different_loads_in_one_process(description, unzipped):
    light = initialised(description, unzipped, kind=FMU2Slave, name="light")
    heavy = initialised(description, unzipped, kind=FMU2Slave, name="heavy",
                        parameters={"load.mass": 40.0})
    r = refs(description)
    gap = r["air_gap.magnet_front_left"]
    for instance in (light, heavy):
        t = 0.0
        for _ in range(50):
            instance.doStep(t, 2e-3)
            t += 2e-3
    (light_gap,) = light.getReal([gap])
    (heavy_gap,) = heavy.getReal([gap])
    # Both rest on the lower stops; the heavier one presses further in: by about the extra
    # weight over the four stops' stiffness.
    stiffness = 2e7
    expected = 40.0 * GRAVITY / (4 * stiffness)
    assert heavy_gap - light_gap == pytest.approx(expected, rel=0.1)
    for instance in (light, heavy):
        instance.terminate()
        instance.freeInstance()


def test_a_bad_parameter_is_refused_with_its_name(description, unzipped):
    messages = []
    instance = make(description, unzipped, messages=messages)
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    r = refs(description)
    instance.setReal([r["load.mass"]], [-1.0])
    with pytest.raises(Exception):
        instance.exitInitializationMode()
    assert any("load.mass" in m for _, m in messages), messages
    instance.freeInstance()


def test_a_wrong_guid_is_refused(description, unzipped):
    other = FMU2Model(
        guid="{00000000-0000-0000-0000-000000000000}",
        unzipDirectory=unzipped,
        modelIdentifier=description.modelExchange.modelIdentifier,
        instanceName="wrong",
    )
    with pytest.raises(Exception):
        other.instantiate()


def test_directional_derivatives_are_maglev_linearizes_matrices(description, unzipped):
    """At `maglev linearize`'s operating point of the straight ride (1.2 s: levitating, no load
    yet, no drive), the FMU's directional derivatives are its A, B and C."""
    done = subprocess.run([MAGLEV, "linearize", str(SCENARIO), "--at", "1.2", "--json"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    lin = json.loads(done.stdout)
    r = refs(description)
    instance = make(description, unzipped)
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    instance.setReal([r[s] for s in lin["states"]], lin["operating_point"])
    voltages = [r[i] for i in lin["inputs"]]
    instance.setReal(voltages, lin["operating_voltages"])
    instance.exitInitializationMode()
    instance.newDiscreteStates()
    instance.enterContinuousTimeMode()
    derivatives = [r[f"der({s})"] for s in lin["states"]]
    gaps = [r[o] for o in lin["outputs"]]
    a, b, c = (np.array(lin[k]) for k in ("a", "b", "c"))
    for j, state in enumerate(lin["states"]):
        column = instance.getDirectionalDerivative(derivatives + gaps, [r[state]], [1.0])
        expected = np.concatenate([a[:, j], c[:, j]])
        assert np.allclose(column, expected, rtol=1e-9, atol=1e-9 * np.abs(a).max()), state
    for j, vr in enumerate(voltages):
        column = instance.getDirectionalDerivative(derivatives, [vr], [1.0])
        assert np.allclose(column, b[:, j], rtol=1e-9, atol=1e-12), j
    instance.terminate()
    instance.freeInstance()


def test_foreign_pointers_get_an_error_status_not_a_crash(description, unzipped):
    """A null, forged or freed instance or state pointer is refused with fmi2Error (the
    binary follows only pointers it made and has not freed)."""
    library = ctypes.CDLL(str(pathlib.Path(unzipped) / "binaries" / "linux64" / "maglev.so"))
    library.fmi2GetReal.restype = ctypes.c_int
    library.fmi2SetFMUstate.restype = ctypes.c_int
    vr = (ctypes.c_uint * 1)(0)
    out = (ctypes.c_double * 1)()
    for forged in (None, 0xDEADBEEF, 8):
        assert library.fmi2GetReal(ctypes.c_void_p(forged), vr, ctypes.c_size_t(1), out) == 3
        library.fmi2FreeInstance(ctypes.c_void_p(forged))  # ignored, no crash
    instance = initialised(description, unzipped)
    component = ctypes.c_void_p(instance.component)
    assert library.fmi2SetFMUstate(component, ctypes.c_void_p(0xDEADBEEF)) == 3
    saved = instance.getFMUstate()
    instance.freeFMUstate(saved)
    # A freed state is no state: refused, not read.
    assert library.fmi2SetFMUstate(component, ctypes.c_void_p(saved.value)) == 3
    instance.freeInstance()
    # A freed instance is no instance either.
    assert library.fmi2GetReal(component, vr, ctypes.c_size_t(1), out) == 3
