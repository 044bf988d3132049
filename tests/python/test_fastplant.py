"""The C++ plant (contact_tools/fastplant.py, fastplant.cpp) against the
Python reference path (plant.Plant, Simulation(reference=True)).

Same scenario, same noise: every array of the run (measured q, v, tau, the
plant state, the commanded and sensor torques, the true external torque,
force and point) within 1e-9 of the reference, on the paper's scenarios
with the geared plant and the ideal one, and on an arm with friction, a
mismatched plant and a force constant in the link frame (the other branches
of the C++ code). The differences are rounding (about 1e-13 here): 1e-9 is
the issue's bound, far below the sensor noise (0.1 N m, 1e-3 rad/s).
"""

import copy

import numpy as np
import pytest
import yaml

from contact_tools import fastplant, sim
from contact_tools.scenario import scenario_from_dict

FIELDS = (
    "q",
    "v",
    "tau_meas",
    "q_true",
    "v_true",
    "q_des",
    "tau_cmd",
    "tau_ext_true",
    "force_base",
    "point_base",
    "qdd_true",
    "tau_sensor",
)
TOL = 1e-9


def _data(scenario_dir, name):
    return yaml.safe_load((scenario_dir / f"{name}.yaml").read_text())


def _ideal(data):
    data = copy.deepcopy(data)
    data["plant"]["model"] = "ideal"
    for key in ("torque_source", "rotor_inertia", "joint_stiffness"):
        data["plant"].pop(key, None)
    return data


def _both(scenario_dir, data, duration, noise=True):
    """(fast SimResult, reference SimResult, fast Simulation)."""
    sc = scenario_from_dict(data, base_dir=scenario_dir, name="t")
    fast = sim.build_simulation(sc, duration=duration, noise=noise)
    assert fast.fast_plant is not None, "the C++ plant did not load"
    ref = sim.build_simulation(sc, duration=duration, reference=True, noise=noise)
    assert ref.fast_plant is None
    return sim.collect(fast, fast.samples()), sim.collect(ref, ref.samples()), fast


def _assert_same(a, b):
    assert len(a.t) == len(b.t)
    worst = {name: float(np.max(np.abs(getattr(a, name) - getattr(b, name)))) for name in FIELDS}
    bad = {k: v for k, v in worst.items() if not v <= TOL}
    assert not bad, f"fast vs reference beyond {TOL:g}: {bad}"
    return worst


# The link-6 case over its whole duration (ramp up, full push, ramp down,
# release); the others to 2.6 s (onset at 2.0 s, full from 2.2 s).
CASES = [
    ("paper_link6", "geared", None),
    ("paper_link6", "ideal", 2.6),
    ("paper_link3", "geared", 2.6),
    ("paper_link3", "ideal", 2.6),
    ("contact_free", "geared", 2.6),
    ("contact_free", "ideal", 2.6),
]


@pytest.mark.parametrize("name,model,duration", CASES)
def test_fast_plant_matches_reference(scenario_dir, name, model, duration):
    data = _data(scenario_dir, name)
    if model == "ideal":
        data = _ideal(data)
    assert data["plant"].get("model", "geared") == model
    fast, ref, simulation = _both(scenario_dir, data, duration)
    _assert_same(fast, ref)
    if simulation.force is not None:
        # The run must contain the push, or the force path is untested.
        assert np.max(np.linalg.norm(ref.force_base, axis=1)) > 0.9 * simulation.force.magnitude
        assert np.max(np.abs(ref.tau_ext_true)) > 1.0
    if duration is None:
        assert ref.t[-1] == pytest.approx(data["duration"])
        assert not ref.contact_active[-1]


def test_fast_plant_friction_mismatch_link_force(scenario_dir):
    """Friction (tanh), a mismatched plant (random bodies and armature), a
    force fixed in the link frame without ramp, the controller on the true
    state: the remaining branches; then the same without noise (no
    quantisation) on the ideal plant."""
    data = _data(scenario_dir, "paper_link6")
    data["plant"]["viscous_friction"] = 0.5
    data["plant"]["coulomb_friction"] = 0.3
    data["plant"]["mismatch"] = {
        "scale": 1.0,
        "seed": 3,
        "mass": 0.15,
        "com": 0.01,
        "inertia": 0.15,
        "rotation_deg": 5.0,
    }
    data["force"]["direction"] = {"type": "link", "vector": [0.3, -0.2, 1.0]}
    data["force"]["ramp"] = 0.0
    data["force"]["onset"] = 0.2
    data["force"]["end"] = 0.5
    data["controller"]["feedback"] = "true"
    fast, ref, simulation = _both(scenario_dir, data, 0.6)
    assert simulation.plant._has_friction
    assert simulation.mismatch_draws is not None
    worst = _assert_same(fast, ref)
    # The friction is not negligible in this run (the tanh path counts).
    fric = np.array([simulation.plant.friction(v) for v in ref.v_true])
    assert np.max(np.abs(fric)) > 0.1
    assert np.max(np.linalg.norm(ref.force_base, axis=1)) == pytest.approx(20.0, rel=1e-12)
    assert worst["v_true"] <= TOL
    fast, ref, simulation = _both(scenario_dir, _ideal(data), 0.6, noise=False)
    assert simulation.scenario.measurement.position_quantum == 0.0
    _assert_same(fast, ref)
    assert np.max(np.linalg.norm(ref.force_base, axis=1)) == pytest.approx(20.0, rel=1e-12)


def test_fast_plant_acceleration_matches_pinocchio(scenario_dir):
    """One call each: FastPlant.acceleration and .advance against Plant's."""
    simulation = sim.build_simulation(scenario_dir / "paper_link6.yaml", duration=0.01)
    fp, plant = simulation.fast_plant, simulation.plant
    rng = np.random.default_rng(4)
    q = simulation.trajectory.evaluate(0.0)[0] + rng.uniform(-0.3, 0.3, 7)
    v = rng.uniform(-1.0, 1.0, 7)
    tau = rng.uniform(-20.0, 20.0, 7)
    for t in (1.0, 2.1, 5.0):  # before, on the ramp, at full force
        a_ref = plant.acceleration(t, q, v, tau, True)
        a = fp.acceleration(t, q, v, tau, True)
        assert np.max(np.abs(a - a_ref)) <= 1e-11 * max(1.0, np.max(np.abs(a_ref)))
        q_ref, v_ref = q, v
        for i in range(4):
            q_ref, v_ref = plant.step(t + i * 2.5e-4, q_ref, v_ref, tau, 2.5e-4)
        q1, v1 = fp.advance(t, q, v, tau, 2.5e-4, 4)
        assert np.max(np.abs(q1 - q_ref)) <= 1e-13
        assert np.max(np.abs(v1 - v_ref)) <= 1e-11
    # The force changes the answer (the force path is exercised).
    assert (
        np.max(
            np.abs(fp.acceleration(5.0, q, v, tau, True) - fp.acceleration(5.0, q, v, tau, False))
        )
        > 1e-3
    )


def test_build_failure_is_reported(tmp_path, monkeypatch):
    """A compiler that fails gives Unavailable with the command and no
    cached file."""
    monkeypatch.setenv("CONTACT_FASTPLANT_DIR", str(tmp_path))
    monkeypatch.setenv("CXX", "false")
    with pytest.raises(fastplant.Unavailable, match="compiling .*fastplant.cpp failed"):
        fastplant.build(verbose=False)
    assert not list(tmp_path.glob("*.so"))


def test_unavailable_falls_back_with_a_message(scenario_dir, monkeypatch, capsys):
    """Without the C++ library the simulation runs on the Python plant and
    says why on stderr (the same run as the reference)."""

    def broken():
        raise fastplant.Unavailable("no compiler here")

    monkeypatch.setattr(fastplant, "_library", broken)
    s = sim.build_simulation(scenario_dir / "contact_free.yaml", duration=0.05)
    assert s.fast_plant is None
    assert "C++ plant is unavailable" in capsys.readouterr().err
    ref = sim.build_simulation(scenario_dir / "contact_free.yaml", duration=0.05, reference=True)
    a, b = sim.collect(s, s.samples()), sim.collect(ref, ref.samples())
    assert np.array_equal(a.tau_meas, b.tau_meas) and len(a.t) == 51
