"""Bad inputs: clear exceptions that name the file or argument, the field and the reason;
never a crash."""

import json

import numpy as np
import pytest

import maglev
from conftest import ROOT

STRAIGHT = ROOT / "scenarios/straight-ride.json"


def test_a_missing_file_names_it(tmp_path):
    missing = tmp_path / "nowhere.json"
    for load in (maglev.Geometry.load, maglev.Scenario.load):
        with pytest.raises(maglev.InputError) as bad:
            load(missing)
        assert bad.value.file == str(missing) and str(missing) in str(bad.value)
    assert issubclass(maglev.InputError, ValueError)


def test_a_wrong_field_names_file_field_and_reason(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"geometry": str(ROOT / "geometry/conveyor.json"), "duration": -1}))
    with pytest.raises(maglev.InputError) as bad:
        maglev.Scenario.load(path)
    assert bad.value.field == "duration" and "positive" in bad.value.reason
    with pytest.raises(maglev.InputError) as bad:
        maglev.Scenario.from_dict({"geometry": str(ROOT / "geometry/conveyor.json"), "duration": 1, "magnet": {"model": "superconductor"}})
    assert bad.value.field.startswith("magnet")
    with pytest.raises(maglev.InputError) as bad:
        maglev.Geometry.from_dict({"name": "x", "mass": -3})
    assert bad.value.file == "<dict>"


def test_wrong_arrays_say_which_argument_and_which_shape():
    dynamics = maglev.Geometry.builtin("conveyor").dynamics()
    with pytest.raises(maglev.InputError, match=r"q: expected shape \(6,\) or \(N, 6\).*got \(3, 5\)"):
        dynamics.mass_matrix(np.zeros((3, 5)))
    with pytest.raises(maglev.InputError, match=r"got \(2, 3, 6\)"):
        dynamics.mass_matrix(np.zeros((2, 3, 6)))
    with pytest.raises(TypeError, match="float64.*int64"):
        dynamics.mass_matrix(np.zeros((4, 6), dtype=np.int64))
    with pytest.raises(maglev.InputError, match="C-contiguous"):
        dynamics.mass_matrix(np.zeros((6, 4)).T)
    with pytest.raises(maglev.InputError, match="qd: has shape"):
        dynamics.bias(np.zeros((4, 6)), np.zeros((3, 6)))
    with pytest.raises(maglev.InputError, match=r"element \[1, 2\] is NaN"):
        q = np.zeros((2, 6))
        q[1, 2] = np.nan
        dynamics.mass_matrix(q)
    with pytest.raises(maglev.InputError, match=r"forces.*\(12, 3\)"):
        dynamics.generalized_forces(np.zeros(6), forces=np.zeros((11, 3)))
    with pytest.raises(maglev.InputError, match="no point `nose`"):
        dynamics.generalized_forces(np.zeros(6), forces={"nose": [0, 0, 1]})
    with pytest.raises(maglev.InputError, match="load.mass"):
        dynamics.mass_matrix(np.zeros(6), load={"mass": -1, "position": [0, 0, 0]})
    with pytest.raises(TypeError):
        dynamics.mass_matrix("six numbers")
    # Lists are taken as numpy.asarray takes them.
    assert np.array_equal(dynamics.mass_matrix([0.0] * 6), dynamics.mass_matrix(np.zeros(6)))


def test_bad_choices_are_refused():
    geometry = maglev.Geometry.builtin("conveyor")
    with pytest.raises(maglev.InputError, match="unknown engine `fast`"):
        geometry.dynamics("fast")
    with pytest.raises(maglev.InputError, match="generated for the geometries"):
        maglev.Geometry.load(ROOT / "tests/reference-data/test-vehicle.json").dynamics("generated")
    with pytest.raises(maglev.InputError, match="no built-in geometry"):
        maglev.Geometry.builtin("hovercraft")
    scenario = maglev.Scenario.load(STRAIGHT)
    with pytest.raises(maglev.InputError, match="not a JSON pointer"):
        scenario["duration"]
    with pytest.raises(ValueError):
        scenario["/duration"] = float("nan")
    with pytest.raises(maglev.InputError, match="piece"):
        maglev.run(scenario, piece=0)


def test_numpy_values_and_nan_in_a_scenario_and_the_errors_parts():
    scenario = maglev.Scenario.load(STRAIGHT)
    scenario["/timeline/1/mass"] = np.float32(40.0)
    scenario["/timeline/1/position"] = np.array([0.0, 0.0, 0.2])
    assert scenario["/timeline/1/mass"] == 40.0 and scenario["/timeline/1/position"] == [0.0, 0.0, 0.2]
    with pytest.raises(maglev.InputError) as bad:
        scenario["/timeline/1/mass"] = float("nan")
    assert bad.value.field == "/timeline/1/mass" and "NaN" in bad.value.reason
    with pytest.raises(maglev.InputError) as bad:
        maglev.run(scenario, piece=0)
    assert bad.value.file == "piece"
    with pytest.raises(maglev.InputError) as bad:
        maglev.linearize(scenario, at=-1.0)
    assert bad.value.field == "at" and "--at" not in str(bad.value)


def test_a_run_too_large_to_keep_is_refused_before_it_is_computed():
    import time

    scenario = maglev.Scenario.load(STRAIGHT)
    scenario["/duration"] = 520.0
    scenario["/output_rate"] = 5000.0
    scenario["/timeline"] = []
    started = time.perf_counter()
    with pytest.raises(maglev.InputError) as bad:
        maglev.run(scenario, piece=1e9)
    assert bad.value.field == "duration" and "iter_rows" in bad.value.reason
    assert time.perf_counter() - started < 5.0


def test_a_run_and_a_plant_are_used_from_one_thread_at_a_time():
    import pickle
    import threading

    stream = maglev.iter_rows(STRAIGHT)
    blocks = []
    worker = threading.Thread(target=lambda: blocks.append(next(stream)))
    worker.start()
    worker.join()
    assert len(blocks) == 1 and blocks[0].shape[1] == len(stream.names)
    # A scenario pickles (multiprocessing, deepcopy) with its changes.
    scenario = maglev.Scenario.load(STRAIGHT)
    scenario["/timeline/1/mass"] = 30.0
    copy = pickle.loads(pickle.dumps(scenario))
    assert copy["/timeline/1/mass"] == 30.0 and copy.file == scenario.file

