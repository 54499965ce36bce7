"""`maglev.run` against the command line's files, rows as they come, Ctrl-C, a failed run."""

import csv

import numpy as np
import pytest

import maglev
from conftest import ROOT

STRAIGHT = ROOT / "scenarios/straight-ride.json"


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in row] for row in rows[1:]])


def short_ride(duration=1.3):
    scenario = maglev.Scenario.load(STRAIGHT)
    scenario["/timeline"] = [{"time": 1.0, "event": "levitation_on"}]
    scenario["/duration"] = duration
    return scenario


def test_the_straight_ride_gives_exactly_the_columns_of_timeseries_csv(cli, tmp_path):
    out = tmp_path / "ride"
    cli("run", STRAIGHT, "--out", out, "--quiet")
    names, data = read_csv(out / "timeseries.csv")
    run = maglev.run(STRAIGHT)
    assert run.names == names
    assert run.data.shape == data.shape
    assert np.array_equal(run.data, data)  # shortest round-trip text: the same doubles
    assert run.status == "completed" and run.ok and run.violations == []
    assert run.units["air_gap.magnet_front_left"] == "m"
    assert run.units["time"] == "s"
    gap = run["air_gap.magnet_front_left"]
    assert gap[-1] == pytest.approx(0.0025, abs=20e-6)
    summary = maglev.run(STRAIGHT).summary
    import json

    with open(out / "summary.json") as f:
        written = json.load(f)
    assert summary["metrics"] == written["metrics"]
    assert summary["status"] == written["status"] and summary["engine"] == "generated"


def test_rows_come_in_pieces_that_make_the_whole_run():
    whole = maglev.run(short_ride())
    blocks = []
    pieces = maglev.run(short_ride(), on_rows=blocks.append, piece=0.05)
    assert len(blocks) > 10
    assert np.array_equal(np.concatenate(blocks), whole.data)
    assert np.array_equal(pieces.data, whole.data)
    stream = maglev.iter_rows(short_ride(), piece=0.2)
    streamed = np.concatenate(list(stream))
    assert np.array_equal(streamed, whole.data)
    assert stream.names == whole.names and stream.summary["status"] == "completed"


def test_ctrl_c_stops_the_run_cleanly_and_keeps_its_rows():
    whole = maglev.run(short_ride())

    def interrupt_at_half_a_second(block):
        if block[-1, 0] >= 0.5:
            raise KeyboardInterrupt

    with pytest.raises(maglev.RunInterrupted) as caught:
        maglev.run(short_ride(), on_rows=interrupt_at_half_a_second, piece=0.1)
    assert isinstance(caught.value, KeyboardInterrupt)
    run = caught.value.run
    assert run.status == "interrupted"
    assert run.summary["interrupted_at"] == pytest.approx(run["time"][-1], abs=1e-3)
    # Every row up to the interruption, and they are the whole run's rows; the last is taken
    # at the controller sample where the run stopped.
    assert 0.5 <= run["time"][-1] < 0.7
    assert np.array_equal(run.data[:-1], whole.data[: len(run) - 1])
    assert run["time"][-1] > run["time"][-2]


def test_a_run_in_which_the_vehicle_fails_says_so():
    scenario = short_ride(2.0)
    scenario["/timeline"] = [
        {"time": 1.0, "event": "levitation_on"},
        {"time": 1.5, "event": "load_on", "mass": 25.0, "position": [0.3, 0.0, 0.25]},
    ]
    scenario["/monitor"] = {"max_tilt": 1e-5}
    run = maglev.run(scenario)
    assert run.status == "stopped" and not run.ok
    assert run.stopped["time"] > 1.5
    assert run.violations[-1]["kind"] == "diverged"
    assert run["time"][-1] <= run.stopped["time"] + 1e-9


def test_a_scenario_is_read_and_changed_by_json_pointer():
    scenario = maglev.Scenario.load(STRAIGHT)
    assert scenario["/timeline/1/mass"] == 25.0
    scenario["/timeline/1/mass"] = 40.0
    assert scenario["/timeline/1/mass"] == 40.0
    assert scenario.to_dict()["timeline"][1]["mass"] == 40.0
    scenario["/stops/upper_gap"] = 0.001  # an object the file leaves out is made
    assert scenario["/stops"] == {"upper_gap": 0.001}
    with pytest.raises(KeyError):
        scenario["/magnet/force_scale"]
    copy = scenario.copy()
    copy["/duration"] = 4.5
    assert scenario.duration == 5.0 and copy.duration == 4.5
    with pytest.raises(maglev.InputError) as bad:
        scenario["/controller/set_point"] = 0.01
    assert bad.value.field == "controller.set_point" and "between the stops" in bad.value.reason
    assert scenario["/controller/set_point"] == 0.0025  # left as it was


CHILD = r"""
import sys
import maglev

scenario = maglev.Scenario.load(sys.argv[1])
scenario["/duration"] = 30.0
scenario["/figures"] = "none"
announced = []

def started(block):
    if not announced:
        announced.append(True)
        print("started", flush=True)

try:
    maglev.run(scenario, on_rows=started, piece=0.05)
    print("completed")
except maglev.RunInterrupted as e:
    run = e.run
    print("interrupted", len(run), run.status, run["time"][-1], run.summary["interrupted_at"])
"""


def test_a_real_sigint_stops_a_long_run_and_keeps_its_rows():
    import signal
    import subprocess
    import sys

    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(STRAIGHT)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert child.stdout.readline().strip() == "started"
        child.send_signal(signal.SIGINT)
        out, _ = child.communicate(timeout=60)
    finally:
        child.kill()
    words = out.split()
    assert words[0] == "interrupted", out
    rows, status, last, at = int(words[1]), words[2], float(words[3]), float(words[4])
    assert status == "interrupted" and rows > 1
    assert last == at and last < 29.0  # stopped long before the end, its last row kept
