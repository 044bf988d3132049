"""Tests of the geared plant (plant.model: geared), the plant mismatch and the
torque-sensor bias (tools/contact_tools/plant.py, sim.py, scenario.py).

The link-side identity is checked with Pinocchio's RNEA on the PLANT's own
bodies (without the rotor inertia) and the integrator's own acceleration;
the stiffness with a static push at the flange; the random mismatch against
its bounds and the physical-consistency conditions computed here.
"""

import copy
import math

import numpy as np
import pinocchio as pin
import pytest
import yaml

from contact_tools import sim
from contact_tools.plant import inertia_is_physical, mismatched_model
from contact_tools.scenario import MismatchConfig, ScenarioError, scenario_from_dict

PAPER_Q0 = [0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, math.pi / 4]


def _data(scenario_dir, name):
    return yaml.safe_load((scenario_dir / f"{name}.yaml").read_text())


def _set(data, **changes):
    """A deep copy of a scenario mapping with dotted keys replaced (value
    None deletes the key)."""
    data = copy.deepcopy(data)
    for dotted, value in changes.items():
        node = data
        *parents, leaf = dotted.split(".")
        for key in parents:
            node = node.setdefault(key, {})
        if value is None:
            node.pop(leaf, None)
        else:
            node[leaf] = value
    return data


def _ideal(data):
    """The scenario mapping on the ideal plant (plant.model: ideal, without
    the geared plant's keys)."""
    data = _set(data, **{"plant.model": "ideal"})
    for key in ("torque_source", "rotor_inertia", "joint_stiffness"):
        data["plant"].pop(key, None)
    return data


def _run(scenario_dir, data, duration, noise=False):
    sc = scenario_from_dict(data, base_dir=scenario_dir, name="test")
    simulation = sim.build_simulation(sc, duration=duration, noise=noise)
    return simulation, sim.collect(simulation, simulation.samples())


def _link6_force(scenario_dir):
    """paper_link6's force, ramping 0.1-0.2 s, off at 0.8 s."""
    force = _data(scenario_dir, "paper_link6")["force"]
    force.update(onset=0.1, ramp=0.1, end=0.8)
    return force


@pytest.fixture(scope="module")
def geared(scenario_dir):
    return _data(scenario_dir, "geared_contact_free")


@pytest.fixture(scope="module")
def geared_contact_run(scenario_dir, geared):
    """1 s of the geared scenario (mismatch, friction, bias) with the link-6
    push, noise off."""
    data = _set(geared, force=_link6_force(scenario_dir))
    return _run(scenario_dir, data, 1.0)


def _link_side_residual(simulation, r):
    """M(q) qdd + C qd + g - J^T f - tau_J, the plant's bodies, no rotor."""
    links = simulation.plant.model.copy()
    links.armature = np.zeros(links.nv)
    data = links.createData()
    lhs = np.array(
        [pin.rnea(links, data, q, v, a) for q, v, a in zip(r.q_true, r.v_true, r.qdd_true)]
    )
    return lhs - r.tau_ext_true - r.tau_sensor


def test_link_side_torque_obeys_the_link_dynamics(geared_contact_run, model_nominal):
    simulation, r = geared_contact_run
    assert simulation.geared and not simulation.motor_current
    assert np.max(np.abs(r.tau_ext_true)) > 1.0  # the push is on
    res = _link_side_residual(simulation, r)
    assert np.max(np.abs(res)) < 1e-6, np.max(np.abs(res))
    # The nominal model does not have the plant's bodies: the mismatch shows.
    data = model_nominal.createData()
    lhs = np.array(
        [pin.rnea(model_nominal, data, q, v, a) for q, v, a in zip(r.q_true, r.v_true, r.qdd_true)]
    )
    assert np.max(np.abs(lhs - r.tau_ext_true - r.tau_sensor)) > 0.3
    # The motor side: (M + B) qdd + h = tau_m - tau_fric + J^T f, i.e. the
    # sensor sees the motor torque less friction and the rotor's B qdd.
    B = simulation.plant.rotor_inertia
    np.testing.assert_allclose(B, 0.2)
    fric = np.array([simulation.plant.friction(v) for v in r.v_true])
    np.testing.assert_allclose(r.tau_cmd - fric - B * r.qdd_true, r.tau_sensor, rtol=0, atol=1e-12)
    # Noise off: the measurement is tau_J plus the sensors' bias and drift.
    bias = np.array([simulation.torque_bias(t) for t in r.t])
    np.testing.assert_allclose(r.tau_meas - r.tau_sensor, bias, rtol=0, atol=1e-12)


def test_qdd_is_the_integrators_acceleration(geared_contact_run):
    """qdd_true is the acceleration RK4 integrates: the velocity's mean slope
    over a sample equals the mean of qdd at its ends to second order."""
    _, r = geared_contact_run
    dt = r.t[1] - r.t[0]
    slope = np.diff(r.v_true, axis=0) / dt
    # Away from the push's ramps (where the force's slope jumps).
    keep = (r.t[:-1] > 0.25) & (r.t[:-1] < 0.65)
    err = slope[keep] - 0.5 * (r.qdd_true[1:][keep] + r.qdd_true[:-1][keep])
    assert np.max(np.abs(err)) < 1e-2 * np.max(np.abs(r.qdd_true)) + 1e-3


@pytest.fixture(scope="module")
def model_nominal(urdf_path):
    return pin.buildModelFromUrdf(str(urdf_path))


def _flange_push(geared, magnitude):
    """Hold PAPER_Q0; a push of `magnitude` N along y_7 at 5 cm from the
    joint-7 axis on the flange (a 1 N m moment about z_7 at 20 N)."""
    return _set(
        geared,
        **{
            "trajectory": {"type": "hold", "q0": PAPER_Q0},
            "force": {
                "link": "lwr_link_7",
                "point": [0.05, 0.0, 0.0],
                "magnitude": magnitude,
                "onset": 0.1,
                "ramp": 0.1,
                "end": 2.0,
                "direction": {"type": "link", "vector": [0.0, 1.0, 0.0]},
            },
        },
    )


def test_joint_stiffness_seen_by_a_flange_push(scenario_dir, geared):
    base = _set(geared, **{"plant.mismatch": {"scale": 1.0}, "plant.coulomb_friction": 0.0})
    _, pushed = _run(scenario_dir, _flange_push(base, 20.0), 0.8)
    _, free = _run(scenario_dir, _flange_push(base, 0.0), 0.8)
    tau7 = pushed.tau_ext_true[-1, 6]
    assert abs(tau7 - 1.0) < 1e-3  # 20 N x 5 cm about z_7
    dq = pushed.q_true[-1] - free.q_true[-1]
    assert abs(dq[6]) < 1e-3  # far less than 0.01 rad
    stiffness = tau7 / dq[6]  # joint 7 gives way by tau / K
    assert 0.8 * 4000.0 < stiffness < 1.25 * 4000.0, stiffness
    # The ideal plant's computed torque is ~M_77 kp = 1 N m/rad at joint 7.
    ideal = _set(_flange_push(geared, 20.0), **{"plant": {"model": "ideal"}})
    _, soft = _run(scenario_dir, ideal, 0.4)
    assert np.max(np.abs(soft.q_true[:, 6] - PAPER_Q0[6])) > 0.05


def _principal(inertia):
    return np.linalg.eigvalsh(inertia)


def test_random_mismatch_draw(model_nominal):
    bounds = dict(mass=0.15, com=0.01, inertia=0.15, rotation_deg=5.0)
    a, draws = mismatched_model(model_nominal, MismatchConfig(seed=7, **bounds))
    b, _ = mismatched_model(model_nominal, MismatchConfig(seed=7, **bounds))
    c, _ = mismatched_model(model_nominal, MismatchConfig(seed=8, **bounds))
    assert len(draws) == model_nominal.njoints - 1
    differs = 0.0
    for i in range(1, model_nominal.njoints):
        nom, pa, pb, pc = (m.inertias[i] for m in (model_nominal, a, b, c))
        # Reproducible by seed, different with another.
        assert pa.mass == pb.mass
        np.testing.assert_array_equal(pa.lever, pb.lever)
        np.testing.assert_array_equal(pa.inertia, pb.inertia)
        differs = max(differs, abs(pa.mass - pc.mass))
        # Physically consistent, checked here from scratch.
        lam = _principal(pa.inertia)
        np.testing.assert_allclose(pa.inertia, pa.inertia.T, rtol=0, atol=0)
        assert lam[0] > 0.0 and lam[2] <= lam[0] + lam[1]
        # Within its bounds.
        assert abs(pa.mass / nom.mass - 1.0) <= 0.15 + 1e-12
        assert np.max(np.abs(pa.lever - nom.lever)) <= 0.01 + 1e-12
        ratio = lam / _principal(nom.inertia)
        assert np.all(np.abs(ratio - 1.0) <= 0.15 + 1e-9), (i, ratio)
        assert abs(draws[i - 1]["angle_deg"]) <= 5.0
        # The draw is a draw: not the nominal body.
        assert abs(pa.mass - nom.mass) > 0.0
    assert differs > 1e-3
    # The rotation turns the principal axes, not the moments: at 45 deg and
    # no scaling the moments stay and the tensor changes.
    d, draws = mismatched_model(model_nominal, MismatchConfig(seed=1, rotation_deg=45.0))
    for i in range(1, model_nominal.njoints):
        np.testing.assert_allclose(
            _principal(d.inertias[i].inertia), _principal(model_nominal.inertias[i].inertia)
        )
    assert max(abs(dr["angle_deg"]) for dr in draws) > 5.0


def test_wide_draws_are_rejected_until_physical(model_nominal):
    # Link 7's moments (1.44, 1.44, 2.40) e-4 kg m^2: +-50 % would break the
    # triangle inequality often; every drawn body must still be physical.
    for seed in range(20):
        m, _ = mismatched_model(model_nominal, MismatchConfig(seed=seed, inertia=0.5))
        for i in range(1, m.njoints):
            body = m.inertias[i]
            assert inertia_is_physical(body.mass, body.inertia)


def test_physical_inertia_conditions():
    assert inertia_is_physical(1.0, np.diag([1.0, 1.0, 1.5]))
    assert not inertia_is_physical(1.0, np.diag([1.0, 1.0, 2.5]))  # triangle
    assert not inertia_is_physical(1.0, np.diag([1.0, -1.0, 1.0]))  # not PD
    assert not inertia_is_physical(0.0, np.eye(3))
    assert not inertia_is_physical(1.0, np.array([[1, 0.1, 0], [0, 1, 0], [0, 0, 1.0]]))


def test_explicit_link_mismatch(scenario_dir, geared, model_nominal):
    links = {"lwr_link_3": {"mass": 1.2, "com": [0.0, 0.01, 0.0]}}
    data = _set(geared, **{"plant.mismatch": {"links": links}})
    simulation, _ = _run(scenario_dir, data, 0.01)
    body, nom = simulation.plant.model.inertias[3], model_nominal.inertias[3]
    assert body.mass == pytest.approx(1.2 * nom.mass)
    np.testing.assert_allclose(body.lever - nom.lever, [0.0, 0.01, 0.0], atol=1e-15)
    np.testing.assert_allclose(body.inertia, nom.inertia)
    for i in (1, 2, 4, 5, 6, 7):
        other, nom = simulation.plant.model.inertias[i], model_nominal.inertias[i]
        assert other.mass == nom.mass
        np.testing.assert_array_equal(other.lever, nom.lever)
        np.testing.assert_array_equal(other.inertia, nom.inertia)
    bad = {"lwr_link_3": {"inertia": [0.01, 0.01, 0.03, 0.0, 0.0, 0.0]}}
    data = _set(geared, **{"plant.mismatch": {"links": bad}})
    with pytest.raises(ScenarioError, match="lwr_link_3.*physical"):
        _run(scenario_dir, data, 0.01)
    data = _set(geared, **{"plant.mismatch": {"links": {"no_link": {"mass": 1.1}}}})
    with pytest.raises(ScenarioError, match="no_link"):
        _run(scenario_dir, data, 0.01)


def test_motor_current_contains_rotor_and_friction(scenario_dir, geared):
    simulation, link = _run(scenario_dir, geared, 0.5)
    motor_data = _set(geared, **{"plant.torque_source": "motor_current"})
    motor_sim, motor = _run(scenario_dir, motor_data, 0.5)
    assert motor_sim.motor_current
    # The measurement does not feed back: the same motion.
    np.testing.assert_array_equal(motor.q_true, link.q_true)
    np.testing.assert_array_equal(motor.tau_sensor, motor.tau_cmd)
    B = simulation.plant.rotor_inertia
    fric = np.array([simulation.plant.friction(v) for v in link.v_true])
    np.testing.assert_allclose(
        motor.tau_meas - link.tau_meas, B * link.qdd_true + fric, rtol=0, atol=1e-12
    )
    assert np.max(np.abs(B * link.qdd_true)) > 0.01  # not vacuous


def test_bias_and_drift_as_configured(scenario_dir, geared):
    bias = [0.3, -0.25, 0.15, -0.4, 0.1, -0.05, 0.2]
    drift = [0.05, -0.1, 0.02, 0.08, -0.03, 0.01, -0.06]
    assert geared["measurement"]["torque_bias"] == bias
    assert geared["measurement"]["torque_bias_drift"] == drift
    _, r = _run(scenario_dir, geared, 0.5)
    expected = np.array(bias) + np.outer(r.t, drift) / 60.0
    np.testing.assert_allclose(r.tau_meas - r.tau_sensor, expected, rtol=0, atol=1e-12)
    # The same keys on the ideal plant.
    ideal = _set(_ideal(_data(scenario_dir, "contact_free")), **{"measurement.torque_bias": 0.2})
    ideal["measurement"]["torque_bias_drift"] = 0.6
    _, r = _run(scenario_dir, ideal, 0.5)
    expected = np.broadcast_to(0.2 + 0.01 * r.t[:, None], r.tau_meas.shape)
    np.testing.assert_allclose(r.tau_meas - r.tau_cmd, expected, rtol=0, atol=1e-12)


def _with_old_keys(data, inertia_scale=1.0, joint=0, offset=0.0):
    """The scenario written with the keys before plant.mismatch and
    measurement.torque_bias."""
    return _set(
        data,
        **{
            "plant.model": None,
            "plant.mismatch": None,
            "plant.inertia_scale": inertia_scale,
            "measurement.torque_bias": None,
            "measurement.torque_bias_drift": None,
            "measurement.torque_offset_joint": joint,
            "measurement.torque_offset": offset,
        },
    )


@pytest.mark.parametrize("name", ["contact_free", "paper_link6"])
def test_migrated_keys_give_the_old_results(scenario_dir, name):
    new = _data(scenario_dir, name)
    pairs = [(new, _with_old_keys(new))]
    mismatched = _set(
        new,
        **{
            "plant.mismatch.scale": 1.05,
            "measurement.torque_bias": [0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
        },
    )
    pairs.append((mismatched, _with_old_keys(new, 1.05, 2, 0.3)))
    for a, b in pairs:
        _, ra = _run(scenario_dir, a, 0.3, noise=True)
        _, rb = _run(scenario_dir, b, 0.3, noise=True)
        for field in ("q_true", "v_true", "q", "v", "tau_meas", "tau_cmd"):
            np.testing.assert_allclose(getattr(ra, field), getattr(rb, field), rtol=0, atol=1e-12)


def test_geared_keys_need_the_geared_plant(scenario_dir):
    data = _set(_ideal(_data(scenario_dir, "contact_free")), **{"plant.joint_stiffness": 3000.0})
    with pytest.raises(ScenarioError, match="plant.joint_stiffness: only with plant.model: geared"):
        scenario_from_dict(data, base_dir=scenario_dir)
    data = _set(_data(scenario_dir, "contact_free"), **{"plant.model": "flexible"})
    with pytest.raises(ScenarioError, match="plant.model"):
        scenario_from_dict(data, base_dir=scenario_dir)
    data = _set(_data(scenario_dir, "contact_free"), **{"plant.mismatch.mass": 0.9})
    with pytest.raises(ScenarioError, match="plant.mismatch.mass"):
        scenario_from_dict(data, base_dir=scenario_dir)
