"""The plant FMU under a controller of one's own: the levitation controller of Fig. 7 written
here in Python from `maglev design --json` (gains, sample, filters, limits), stepping the
plant FMU's Co-Simulation at the controller's sample, lifts the vehicle as `maglev run` does.

The scenario is the straight ride up to just before its load comes on (the plant FMU has no
timeline), without sensor noise (the run's noise is its own random sequence).
"""

import csv
import json
import math
import os
import pathlib
import subprocess

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[3]
MAGLEV = os.environ.get("MAGLEV", str(ROOT / "target" / "release" / "maglev"))


class Controller:
    """One head's sampled controller (maglev-plant's `LevitationController`, zero-power off):
    DT1 velocity estimate, state feedback with integral element, amplifier limits with
    anti-windup, P-T1 set-point filter, the voltage applied one sample after it is computed."""

    def __init__(self, design):
        g, c = design["gains"], design["controller"]
        self.k_s, self.k_r, self.k_w = g["k_s"], g["k_r"], g["k_w"]
        self.integral_time, self.feed_forward = g["integral_time"], g["feed_forward"]
        self.turns, self.resistance = design["plant"]["turns"], design["plant"]["resistance"]
        self.c = c
        self.ts = 1.0 / c["sample_frequency"]
        self.a = math.exp(-self.ts / c["derivative_time"])
        self.b = math.exp(-self.ts / c["filter_time"])
        self.on, self.previous, self.velocity, self.integral = False, None, 0.0, 0.0
        self.set_point = self.filtered = c["set_point"]
        self.computed = 0.0

    def switch_on(self, gap):
        self.on, self.integral = True, 0.0
        self.filtered = self.c["gap_sensor_gain"] * gap + self.c["gap_sensor_offset"]

    def sample(self, gap, theta):
        applied, c, ts = self.computed, self.c, self.ts
        d = c["gap_sensor_gain"] * gap + c["gap_sensor_offset"]
        if self.previous is None:
            self.velocity = 0.0
        else:
            self.velocity = self.a * self.velocity + (1 - self.a) * (d - self.previous) / ts
        self.previous = d
        u = 0.0
        if self.on:
            u_star = (self.feed_forward + self.k_w * self.filtered - self.k_s[0] * d
                      - self.k_s[1] * self.velocity - self.k_s[2] * theta + self.k_r * self.integral)
            i = theta / self.turns
            i_max, tc, u_max, L = (c["current_limit"], c["current_limit_time"], c["voltage_limit"],
                                   c["inductance"])
            hi = min(max(self.resistance * i + L * (i_max - i) / tc, -u_max), u_max)
            lo = min(max(self.resistance * i + L * (-i_max - i) / tc, -u_max), u_max)
            u = hi if u_star > hi else lo if u_star < lo else u_star
            dx = ts * (self.filtered - d) / self.integral_time
            pushes = self.k_r * dx
            winds_up = (u_star > hi and pushes > 0) or (u_star < lo and pushes < 0)
            if not (c["anti_windup"] and winds_up):
                self.integral += dx
            self.filtered = self.b * self.filtered + (1 - self.b) * self.set_point
        self.computed = u
        return applied


def test_a_python_controller_on_the_plant_fmu_lifts_the_vehicle_as_maglev_run_does(tmp_path):
    ride = json.loads((ROOT / "scenarios" / "straight-ride.json").read_text())
    ride["geometry"] = str(ROOT / "geometry" / "conveyor.json")
    ride["magnet"]["table"] = str(ROOT / "geometry" / "hybrid-magnet.json")
    ride["controller"].update({"gap_noise_rms": 0.0, "current_noise_rms": 0.0})
    ride["timeline"] = [e for e in ride["timeline"] if e["event"] == "levitation_on"]
    ride["duration"] = 1.45
    scenario = tmp_path / "lift-off.json"
    scenario.write_text(json.dumps(ride))
    for args in (["run", str(scenario), "--out", str(tmp_path / "run"), "--quiet"],
                 ["fmu", str(scenario), "--out", str(tmp_path / "plant.fmu")]):
        done = subprocess.run([MAGLEV, *args], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
    design = json.loads(subprocess.run([MAGLEV, "design", str(scenario), "--json"],
                                       capture_output=True, text=True, check=True).stdout)
    with open(tmp_path / "run" / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    run = {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}

    fmu = tmp_path / "plant.fmu"
    description = read_model_description(str(fmu))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), str(tmp_path / "x")),
                      modelIdentifier="maglev", instanceName="lift-off")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    r = {v.name: v.valueReference for v in description.modelVariables}
    heads = [n[len("voltage."):] for n in r if n.startswith("voltage.")]
    gaps = [r[f"air_gap.{h}"] for h in heads]
    thetas = [r[f"current_linkage.{h}"] for h in heads]
    voltages = [r[f"voltage.{h}"] for h in heads]
    controllers = [Controller(design) for _ in heads]
    ts = controllers[0].ts
    every = round(1.0 / (ride["output_rate"] * ts))
    on_at = round(1.0 / ts)
    recorded = []
    samples = round(ride["duration"] / ts)
    for k in range(samples):
        gap, theta = slave.getReal(gaps), slave.getReal(thetas)
        if k == on_at:
            for c, g in zip(controllers, gap):
                c.switch_on(g)
        slave.setReal(voltages, [c.sample(g, th) for c, g, th in zip(controllers, gap, theta)])
        if k % every == 0:
            recorded.append(gap)
        slave.doStep(k * ts, ts)
    slave.terminate()
    slave.freeInstance()
    ours = np.array(recorded)
    theirs = np.stack([run[f"air_gap.{h}"] for h in heads], axis=1)[: len(ours)]
    # The vehicle lifted from its stops (4 mm) to the set point (2.5 mm) in both.
    assert theirs[0, 0] > 3.9e-3 and abs(theirs[-1, 0] - 2.5e-3) < 1e-4
    # Same plant, same integration, the same controller's arithmetic: to rounding (1.4e-17 m
    # when written; the issue asked for 1 um).
    print(f"largest gap difference {np.max(np.abs(ours - theirs)):.3e} m")
    assert np.max(np.abs(ours - theirs)) < 1e-12
