"""The dynamics from Python against values computed outside the project
(tests/reference-data: an independent Newton-Euler code and SymPy for the rigid test vehicle,
MuJoCo for the two-body tree), on every engine, one state and batches."""

import numpy as np
import pytest

import maglev
from conftest import ROOT, load_json

CASES = {
    "test-vehicle": ROOT / "tests/reference-data/test-vehicle-cases.json",
    "two-body": ROOT / "tests/reference-data/two-body-cases.json",
}


def close(actual, expected, what):
    """Relative to max(1, the largest expected entry), 1e-9 (the reference data's README)."""
    expected = np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(expected))) if expected.size else 1.0)
    error = float(np.max(np.abs(np.asarray(actual) - expected))) / scale
    assert error <= 1e-9, f"{what}: relative error {error:.3e}"


@pytest.mark.parametrize("vehicle", sorted(CASES))
@pytest.mark.parametrize("engine", ["tape", "compiled", "recursive"])
def test_every_engine_agrees_with_the_reference_data(vehicle, engine):
    cases = load_json(CASES[vehicle])
    geometry = maglev.Geometry.load(CASES[vehicle].parent / cases["geometry"])
    dynamics = geometry.dynamics(engine)
    assert dynamics.engine == ("reference" if engine == "recursive" else engine)
    names = dynamics.point_names
    for i, case in enumerate(cases["cases"]):
        state, expected = case["state"], case["expected"]
        q, qd = np.array(state["Y"]), np.array(state["Yd"])
        forces = state.get("forces")
        m, k, g = dynamics.equations(q, qd, forces=forces, load=state.get("load"), g0=state["g0"])
        close(m, expected["mass_matrix"], f"{vehicle} case {i} M")
        close(k, expected["gyroscopic"], f"{vehicle} case {i} k")
        close(g, expected["generalized_forces"], f"{vehicle} case {i} g")
        positions, velocities = dynamics.point_kinematics(q, qd)
        for p, name in enumerate(names):
            close(positions[p], expected["points"][name]["position"], f"case {i} {name} position")
            close(velocities[p], expected["points"][name]["velocity"], f"case {i} {name} velocity")
        # The same forces as an array (P, 3), in the order of the points.
        if forces:
            array = np.array([forces.get(name, [0.0, 0.0, 0.0]) for name in names])
            g_array = dynamics.generalized_forces(q, qd, forces=array, load=state.get("load"), g0=state["g0"])
            assert np.array_equal(g_array, g)


def random_states(n, count, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.4, 0.4, (count, n))
    qd = rng.uniform(-1.0, 1.0, (count, n))
    return q, qd


@pytest.mark.parametrize("name", maglev.BUILTIN_GEOMETRIES)
@pytest.mark.parametrize("engine", ["generated", "tape", "recursive"])
def test_a_batch_equals_its_single_calls_bit_for_bit(name, engine):
    dynamics = maglev.Geometry.builtin(name).dynamics(engine)
    n = dynamics.coordinate_count
    points = len(dynamics.point_names)
    q, qd = random_states(n, 37, seed=n)  # not a multiple of any lane width
    forces = np.random.default_rng(5).normal(0, 100, (37, points, 3))
    m, k, g = dynamics.equations(q, qd, forces=forces)
    assert m.shape == (37, n, n) and k.shape == (37, n) and g.shape == (37, n)
    positions, velocities = dynamics.point_kinematics(q, qd)
    assert positions.shape == (37, points, 3)
    for i in range(37):
        mi, ki, gi = dynamics.equations(q[i], qd[i], forces=forces[i])
        assert np.array_equal(m[i], mi) and np.array_equal(k[i], ki) and np.array_equal(g[i], gi)
        assert np.array_equal(dynamics.mass_matrix(q[i]), mi)
        assert np.array_equal(dynamics.bias(q[i], qd[i]), ki)
        p, v = dynamics.point_kinematics(q[i], qd[i])
        assert np.array_equal(p, positions[i]) and np.array_equal(v, velocities[i])
    assert np.array_equal(dynamics.mass_matrix(q), m)
    assert np.array_equal(dynamics.bias(q, qd), k)
    assert np.array_equal(dynamics.generalized_forces(q, qd, forces=forces), g)


@pytest.mark.parametrize("name", maglev.BUILTIN_GEOMETRIES)
def test_the_generated_engine_agrees_with_the_recursive_one(name):
    """Two derivations of the same equations: the CAS's generated code and the hand-written
    recursive algorithms."""
    geometry = maglev.Geometry.builtin(name)
    generated, recursive = geometry.dynamics(), geometry.dynamics("recursive")
    assert generated.engine == "generated"
    q, qd = random_states(geometry.coordinate_count, 20, seed=11)
    for a, b in zip(generated.equations(q, qd), recursive.equations(q, qd)):
        scale = max(1.0, float(np.max(np.abs(b))))
        assert float(np.max(np.abs(a - b))) / scale < 1e-11


def test_the_mass_matrix_is_the_kinetic_energy():
    """T = 1/2 Yd^T M Yd: the kinetic energy of the points' velocities for a body of point
    masses is checked elsewhere; here M is symmetric positive definite at random states."""
    dynamics = maglev.Geometry.builtin("sprung-conveyor").dynamics()
    q, _ = random_states(dynamics.coordinate_count, 50, seed=3)
    m = dynamics.mass_matrix(q)
    assert np.allclose(m, np.transpose(m, (0, 2, 1)), rtol=0, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(m) > 0)


def test_a_geometry_from_a_dict_is_the_file():
    path = ROOT / "tests/reference-data/test-vehicle.json"
    from_file = maglev.Geometry.load(path).dynamics("tape")
    from_dict = maglev.Geometry.from_dict(load_json(path)).dynamics("tape")
    q, qd = random_states(6, 4, seed=2)
    for a, b in zip(from_file.equations(q, qd), from_dict.equations(q, qd)):
        assert np.array_equal(a, b)


def test_a_load_changes_mass_and_gravity():
    dynamics = maglev.Geometry.builtin("conveyor").dynamics()
    load = {"mass": 25.0, "position": [0.0, 0.0, 0.25], "inertia": [[0.5, 0, 0], [0, 1.1, 0], [0, 0, 1.4]]}
    m, _, g = dynamics.equations(np.zeros(6), load=load)
    m0, _, g0 = dynamics.equations(np.zeros(6))
    assert m[0, 0] == pytest.approx(m0[0, 0] + 25.0)
    assert g[2] == pytest.approx(g0[2] - 25.0 * 9.81)
    # A load 0.25 m above O adds m p^2 to the roll inertia, besides its own.
    assert m[3, 3] == pytest.approx(m0[3, 3] + 0.5 + 25.0 * 0.25**2)
