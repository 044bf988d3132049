"""Tests of the plant simulator (tools/contact_tools/sim.py and its parts).

Each check is against something computed independently here: Pinocchio's
RNEA for the rigid-body equation, a finite-difference contact Jacobian for
the external torque, the trajectory formula for the controller, the checked log reader
and the generated types for the log. Runs are kept short (about 1 s of
simulated time each).

The rigid-body and controller checks are of the ideal plant
(plant.model: ideal, the computed-torque controller), which the shipped
scenarios reach by that one key; the geared plant, their default, has its
own tests in test_geared_plant.py.
"""

import math
import time

import numpy as np
import pinocchio as pin
import pytest
import yaml

from contact_tools import logdata, sim
from contact_tools.plant_mesh import closest_points_on_triangles
from contact_tools.robot import ModelError, load_robot
from contact_tools.scenario import ScenarioError, load_scenario, scenario_from_dict

DT = 1e-3
PAPER_Q0 = np.array([0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, math.pi / 4])


def _scenario(scenario_dir, name, ideal=True, **changes):
    """A scenario file with some keys replaced ("force.onset": 0.1, ...), on
    the ideal plant unless ideal=False."""
    data = yaml.safe_load((scenario_dir / f"{name}.yaml").read_text())
    if ideal:
        data["plant"]["model"] = "ideal"
        for key in ("torque_source", "rotor_inertia", "joint_stiffness"):
            data["plant"].pop(key, None)
    for dotted, value in changes.items():
        node = data
        *parents, leaf = dotted.split(".")
        for key in parents:
            node = node.setdefault(key, {})
        node[leaf] = value
    return scenario_from_dict(data, base_dir=scenario_dir, name=name)


def _early_force(scenario_dir, name, **changes):
    """The scenario with its force ramping 0.1-0.3 s, full to 0.7, off at
    0.9 s, so a 1 s run sees the whole profile."""
    return _scenario(
        scenario_dir, name, **{"force.onset": 0.1, "force.ramp": 0.2, "force.end": 0.9, **changes}
    )


def _midpoint_residual(model, result, tau_ext=None, friction=None):
    """rnea(q_mid, v_mid, (v_k+1 - v_k)/dt) - tau_k - tau_ext_mid + fric.

    The controller's torque is held over each sample period, so over
    [t_k, t_k+1] the plant obeys M a + h = tau_k + tau_ext - tau_fric; the
    midpoint rule makes this second order in dt (~1e-7 N m here).
    """
    data = model.createData()
    q_mid = 0.5 * (result.q_true[1:] + result.q_true[:-1])
    v_mid = 0.5 * (result.v_true[1:] + result.v_true[:-1])
    a_mean = np.diff(result.v_true, axis=0) / DT
    lhs = np.array([pin.rnea(model, data, q, v, a) for q, v, a in zip(q_mid, v_mid, a_mean)])
    rhs = result.tau_cmd[:-1].copy()
    if tau_ext is not None:
        rhs += 0.5 * (tau_ext[1:] + tau_ext[:-1])
    if friction is not None:
        rhs -= friction(v_mid)
    return lhs - rhs


@pytest.fixture(scope="module")
def model(urdf_path):
    return pin.buildModelFromUrdf(str(urdf_path))


@pytest.fixture(scope="module")
def free_run(scenario_dir):
    """1 s of the contact-free scenario, noise off."""
    return sim.run_simulation(_scenario(scenario_dir, "contact_free"), duration=1.0, noise=False)


@pytest.fixture(scope="module")
def link3_run(scenario_dir):
    """1 s of the link-3 scenario with the force profile early, noise off."""
    sc = _early_force(scenario_dir, "paper_link3")
    return sim.run_simulation(sc, duration=1.0, noise=False)


# --------------------------------------------------------------------------
# Rigid-body dynamics and the controller.


def _assert_velocity_integrates_to_position(result):
    """(q_k+1 - q_k) / dt is the trapezoid mean of v, to dt^2/12 |jerk|.

    Only for smooth runs (~7e-7 rad/s here; Euler positions give 1e-5): a
    contact excites the controller's fast modes and the bound means little.
    """
    dq = np.diff(result.q_true, axis=0) / DT
    v_mean = 0.5 * (result.v_true[1:] + result.v_true[:-1])
    assert np.max(np.abs(v_mean)) > 1e-3
    np.testing.assert_allclose(dq, v_mean, rtol=0, atol=3e-6)


def test_contact_free_torque_satisfies_rigid_body_equation(free_run, model):
    _assert_velocity_integrates_to_position(free_run)
    res = _midpoint_residual(model, free_run)
    scale = np.max(np.abs(free_run.tau_meas))
    assert scale > 10.0  # gravity on the shoulder: the check is not vacuous
    assert np.max(np.abs(res)) < 1e-6 * scale
    # Noise off: the measured torque is the commanded one, exactly.
    np.testing.assert_array_equal(free_run.tau_meas, free_run.tau_cmd)


def test_contact_free_tracking_and_controller(free_run, model, scenario_dir):
    r = free_run
    assert len(r.t) == 1001
    np.testing.assert_allclose(r.t, np.arange(1001) * DT, atol=1e-12)
    # The paper trajectory, written out here independently of the package.
    q_d = PAPER_Q0 + 0.1 * (1.0 - np.cos(r.t))[:, None]
    qd_d = 0.1 * np.sin(r.t)[:, None] * np.ones(7)
    qdd_d = 0.1 * np.cos(r.t)[:, None] * np.ones(7)
    np.testing.assert_allclose(r.q_des, q_d, atol=1e-12)
    np.testing.assert_allclose(r.q_true[0], PAPER_Q0, atol=0)
    np.testing.assert_allclose(r.v_true[0], 0.0, atol=0)
    assert np.max(np.abs(r.q_true - q_d)) < 1e-3
    # The torque is the computed-torque law on the recorded measurements.
    sc = _scenario(scenario_dir, "contact_free")
    kp, kd = sc.controller.kp, sc.controller.kd
    data = model.createData()
    tau = np.array(
        [
            pin.rnea(model, data, q, v, qdd + kp * (qd - q) + kd * (vd - v))
            for q, v, qd, vd, qdd in zip(r.q, r.v, q_d, qd_d, qdd_d)
        ]
    )
    np.testing.assert_allclose(r.tau_meas, tau, rtol=0, atol=1e-9 * np.max(np.abs(tau)))


def test_contact_run_satisfies_rigid_body_equation(link3_run, model):
    r = link3_run
    assert np.max(np.linalg.norm(r.force_base, axis=1)) == pytest.approx(30.0)
    scale = np.max(np.abs(r.tau_meas))
    res = _midpoint_residual(model, r, tau_ext=r.tau_ext_true)
    assert np.max(np.abs(res)) < 1e-6 * scale
    # Leaving the contact out must break the equation by the contact torque.
    res_without = _midpoint_residual(model, r)
    assert np.max(np.abs(res_without)) > 1.0


def test_external_torque_equals_finite_difference_jacobian(link3_run, model):
    r = link3_run
    data = model.createData()
    fid = model.getFrameId(r.link_name)
    assert r.link_name == "lwr_link_3" and r.link_index == 3

    def point(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid].act(r.point_link)

    h = 1e-6
    checked = 0
    for k in range(0, len(r.t), 50):
        q = r.q_true[k]
        np.testing.assert_allclose(r.point_base[k], point(q), atol=1e-12)
        J = np.empty((3, 7))
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = h
            J[:, j] = (point(q + dq) - point(q - dq)) / (2.0 * h)
        np.testing.assert_allclose(r.tau_ext_true[k], J.T @ r.force_base[k], rtol=0, atol=1e-6)
        checked += np.linalg.norm(r.force_base[k]) > 0
    assert checked >= 10
    # A link-3 force moves joints 1 to 3 only.
    assert np.max(np.abs(r.tau_ext_true[:, 3:])) < 1e-12
    assert np.max(np.abs(r.tau_ext_true[:, :3])) > 1.0


def test_force_direction_is_tilted_normal_fixed_in_base(link3_run, model, urdf_path):
    r = link3_run
    on = np.linalg.norm(r.force_base, axis=1) > 1.0
    d = r.force_base[on] / np.linalg.norm(r.force_base[on], axis=1)[:, None]
    np.testing.assert_allclose(d, np.broadcast_to(d[0], d.shape), atol=1e-12)
    # The projected point is on the mesh and 25 deg from the inward normal,
    # in the link pose of the trajectory at the onset.
    mesh = load_robot(urdf_path).mesh("lwr_link_3")
    _, normal, dist = mesh.closest_point(r.point_link)
    assert dist < 1e-9
    data = model.createData()
    q_onset = PAPER_Q0 + 0.1 * (1.0 - math.cos(0.1))
    pin.framesForwardKinematics(model, data, q_onset)
    R_B_L = data.oMf[model.getFrameId("lwr_link_3")].rotation
    d_L = R_B_L.T @ d[0]
    assert math.degrees(math.acos(-normal @ d_L)) == pytest.approx(25.0, abs=1e-9)
    # Sign convention: a positive tilt turns the push about +z_link, so on
    # the link-3 cylinder its moment about z_3 is negative.
    t = np.cross([0.0, 0.0, 1.0], -normal)
    assert d_L @ t > 0.0
    assert np.cross(r.point_link, d_L)[2] < -0.02


def test_force_ramps_cross_5_newton_on_time(link3_run, scenario_dir):
    r = link3_run
    mag = np.linalg.norm(r.force_base, axis=1)
    up = np.flatnonzero((mag[:-1] < 5.0) & (mag[1:] >= 5.0))
    down = np.flatnonzero((mag[:-1] >= 5.0) & (mag[1:] < 5.0))
    assert len(up) == 1 and len(down) == 1

    def crossing(k):
        return r.t[k] + DT * (5.0 - mag[k]) / (mag[k + 1] - mag[k])

    # 30 N reached linearly in 0.2 s: 5 N after 1/30 s.
    assert crossing(up[0]) == pytest.approx(0.1 + 0.2 / 6.0, abs=1e-9)
    assert crossing(down[0]) == pytest.approx(0.9 - 0.2 / 6.0, abs=1e-9)
    assert mag[r.t < 0.1 - 1e-9].max() == 0.0
    assert mag[r.t > 0.9 + 1e-9].max() == 0.0
    assert np.all(np.abs(mag[(r.t > 0.3) & (r.t < 0.7)] - 30.0) < 1e-12)
    # The shipped files: 2.0-2.2 s up, 9.8-10.0 s down.
    for name, peak in (("paper_link6", 20.0), ("paper_link3", 30.0)):
        force = sim.build_simulation(scenario_dir / f"{name}.yaml").force
        t = np.array(
            [1.999, 2.0 + 0.2 * 5.0 / peak, 2.2, 6.0, 9.8, 10.0 - 0.2 * 5.0 / peak, 10.0, 11.0]
        )
        np.testing.assert_allclose(
            force.magnitude_at(t), [0, 5, peak, peak, peak, 5, 0, 0], atol=1e-9
        )


def test_plant_mismatch_friction_and_offset(scenario_dir, model):
    # Friction on the heavy joints 1 to 4: on the light wrist joints its
    # time constant is far below the 1 ms sample period, and the midpoint
    # check below would measure the sampling, not the plant.
    viscous = np.array([0.5, 0.5, 0.5, 0.5, 0.0, 0.0, 0.0])
    coulomb = np.array([0.2, 0.2, 0.2, 0.2, 0.0, 0.0, 0.0])
    sc = _scenario(
        scenario_dir,
        "contact_free",
        **{
            "plant.inertia_scale": 1.05,
            "plant.viscous_friction": viscous.tolist(),
            "plant.coulomb_friction": coulomb.tolist(),
            "measurement.torque_offset_joint": 2,
            "measurement.torque_offset": 0.3,
        },
    )
    r = sim.run_simulation(sc, duration=0.5, noise=False)
    offset = r.tau_meas - r.tau_cmd
    np.testing.assert_allclose(offset[:, 1], 0.3, atol=1e-12)
    np.testing.assert_allclose(np.delete(offset, 1, axis=1), 0.0, atol=0)

    plant = model.copy()
    for i in range(1, plant.njoints):
        body = plant.inertias[i]
        plant.inertias[i] = pin.Inertia(body.mass * 1.05, body.lever, body.inertia * 1.05)

    def friction(v):
        return viscous * v + coulomb * np.tanh(v / 0.05)

    res_plant = _midpoint_residual(plant, r, friction=friction)
    assert np.max(np.abs(res_plant)) < 1e-6 * np.max(np.abs(r.tau_cmd))
    # The nominal model misses the 5 % of gravity the plant has more.
    res_nominal = _midpoint_residual(model, r, friction=friction)
    assert np.max(np.abs(res_nominal)) > 0.5


def test_stiff_friction_shortens_the_step(scenario_dir):
    # 0.5 N m s/rad on the 2.4e-4 kg m^2 flange joint: a 2 kHz rate that
    # the default 0.25 ms RK4 step would not integrate stably.
    sc = _scenario(
        scenario_dir,
        "contact_free",
        **{"plant.viscous_friction": 0.5, "plant.coulomb_friction": 0.2},
    )
    simulation = sim.build_simulation(sc, duration=0.3, noise=False)
    assert simulation.num_substeps > 10
    r = sim.collect(simulation, simulation.samples())
    assert np.all(np.isfinite(r.v_true))
    assert np.max(np.abs(r.q_true - r.q_des)) < 1e-2


# --------------------------------------------------------------------------
# Measurements.


def test_noise_statistics_and_quantisation(scenario_dir):
    # On the default (geared) plant: the noise is on the sensor's torque.
    path = scenario_dir / "contact_free.yaml"
    r = sim.run_simulation(path, duration=1.0)
    assert load_scenario(path).plant.model == "geared"
    noise = r.tau_meas - r.tau_sensor
    std = noise.std(axis=0)
    assert np.all(np.abs(std - 0.1) < 0.01), std
    assert np.all(np.abs(noise.mean(axis=0)) < 4 * 0.1 / math.sqrt(len(r.t)))
    v_std = (r.v - r.v_true).std(axis=0)
    assert np.all(np.abs(v_std - 1e-3) < 1e-4), v_std
    steps = r.q / 1e-5
    assert np.max(np.abs(steps - np.round(steps))) < 1e-6
    assert np.max(np.abs(r.q - r.q_true)) <= 0.5e-5 + 1e-12
    assert np.max(np.abs(r.q - r.q_true)) > 0.4e-5  # really quantised
    # Reproducible with the seed, different without it.
    again = sim.run_simulation(path, duration=1.0)
    np.testing.assert_array_equal(again.tau_meas, r.tau_meas)
    np.testing.assert_array_equal(again.v, r.v)
    other = sim.run_simulation(path, duration=1.0, seed=12345)
    assert np.max(np.abs(other.tau_meas - r.tau_meas)) > 0.1


# --------------------------------------------------------------------------
# Meshes.


def test_closest_point_on_triangle_regions():
    tri = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    cases = {
        (0.2, 0.3, 0.7): (0.2, 0.3, 0.0),  # face
        (-1.0, -1.0, 0.5): (0.0, 0.0, 0.0),  # vertex a
        (2.0, -0.5, 0.0): (1.0, 0.0, 0.0),  # vertex b
        (-0.1, 3.0, 0.0): (0.0, 1.0, 0.0),  # vertex c
        (0.5, -2.0, 1.0): (0.5, 0.0, 0.0),  # edge ab
        (-2.0, 0.5, 0.0): (0.0, 0.5, 0.0),  # edge ac
        (1.0, 1.0, -1.0): (0.5, 0.5, 0.0),  # edge bc
    }
    for p, expected in cases.items():
        np.testing.assert_allclose(
            closest_points_on_triangles(np.array(p), tri)[0], expected, atol=1e-15, err_msg=str(p)
        )


def test_link_meshes_read_closed_and_outward(urdf_path):
    raw = load_robot(urdf_path).triangles("lwr_link_3")
    assert raw.shape[1:] == (3, 3) and len(raw) > 1000
    mesh = load_robot(urdf_path).mesh("lwr_link_3")
    # The link-3 cylinder of radius 6 cm: a point on its axis is 6 cm from
    # the surface, the outward normal of a wall point points away from it.
    _, _, dist = mesh.closest_point([0.0, 0.0, 0.10])
    assert dist == pytest.approx(0.06, abs=2e-3)
    c, n, _ = mesh.closest_point([0.1, 0.0, 0.10])
    assert c[0] == pytest.approx(0.06, abs=2e-3) and n[0] > 0.95
    with pytest.raises(ModelError, match="no link"):
        load_robot(urdf_path).mesh("no_such_link")


# --------------------------------------------------------------------------
# The command and its LCM log.


def test_log_round_trip(tmp_path, scenario_dir, lcm_types):
    sc_path = tmp_path / "early.yaml"
    data = yaml.safe_load((scenario_dir / "paper_link6.yaml").read_text())
    data["model"]["urdf"] = str((scenario_dir / data["model"]["urdf"]).resolve())
    data["force"].update(onset=0.05, ramp=0.1, end=0.25)
    sc_path.write_text(yaml.safe_dump(data))
    out = tmp_path / "run.lcmlog"
    start = 1_700_000_000_000_000
    assert (
        sim.main(
            [
                str(sc_path),
                "-o",
                str(out),
                "--duration",
                "0.3",
                "--start-utime",
                str(start),
                "--quiet",
                "--joint-channel",
                "JS",
                "--truth-channel",
                "TRUTH",
                "--source-id",
                "-77",
            ]
        )
        == 0
    )

    events = list(logdata.read_events(out))
    assert len(events) == 2 * 301
    assert [e[1] for e in events] == ["JS", "TRUTH"] * 301
    ref = sim.run_simulation(sc_path, duration=0.3)
    for k in range(301):
        (ts_j, _, raw_j), (ts_t, _, raw_t) = events[2 * k], events[2 * k + 1]
        js = lcm_types.joint_state_v2_t.decode(raw_j)
        assert js.sequence == k + 1 and js.mac_length == 0
        truth = lcm_types.contact_estimate_t.decode(raw_t)
        utime = start + 1000 * k
        assert ts_j == ts_t == js.utime == truth.utime == utime
        assert js.source_id == -77
        assert js.num_joints == 7
        np.testing.assert_array_equal(js.position, ref.q[k])
        np.testing.assert_array_equal(js.velocity, ref.v[k])
        np.testing.assert_array_equal(js.torque, ref.tau_meas[k])
        assert truth.method == lcm_types.contact_estimate_t.METHOD_GROUND_TRUTH
        assert truth.fit_error == 0 and truth.condition_number == 0
        assert truth.num_alternatives == 0
        active = np.linalg.norm(ref.force_base[k]) > 0
        assert truth.num_contacts == int(active)
        if active:
            c = truth.contacts[0]
            assert c.link_index == 6 and c.link_name == "lwr_link_6"
            np.testing.assert_array_equal(c.point_link, ref.point_link)
            np.testing.assert_array_equal(c.point_base, ref.point_base[k])
            np.testing.assert_array_equal(c.force_base, ref.force_base[k])
            assert c.probability == 1 and c.spread == 0
    n_active = sum(1 for k in range(301) if np.linalg.norm(ref.force_base[k]) > 0)
    assert 190 <= n_active <= 200  # force on from 0.05 to 0.25 s
    # The package's reader gives the same.
    states = logdata.read_joint_states(out, "JS")
    np.testing.assert_array_equal(states["torque"], ref.tau_meas)
    truth = logdata.first_contact_arrays(logdata.read_contact_estimates(out, "TRUTH"))
    assert int(truth["num_contacts"].sum()) == n_active


@pytest.mark.parametrize(
    "name", ["paper_link6", "paper_link3", "contact_free", "geared_contact_free", "lwr4plus_like"]
)
def test_each_scenario_file_runs(tmp_path, scenario_dir, lcm_types, name, capsys):
    out = tmp_path / f"{name}.lcmlog"
    assert sim.main([str(scenario_dir / f"{name}.yaml"), "-o", str(out), "--duration", "0.5"]) == 0
    err = capsys.readouterr().err
    assert "501 samples" in err and "max tracking error" in err
    states = logdata.read_joint_states(out)
    assert states["position"].shape == (501, 7)
    assert np.all(np.isfinite(states["torque"]))
    assert len(logdata.read_contact_estimates(out)) == 501


def test_all_shipped_scenarios_are_tested(scenario_dir):
    # The MuJoCo engine's scenarios (mujoco_*) are tested in test_mujoco_plant.py.
    names = {p.stem for p in scenario_dir.glob("*.yaml") if not p.stem.startswith("mujoco_")}
    assert names == {
        "paper_link6",
        "paper_link3",
        "contact_free",
        "geared_contact_free",
        "lwr4plus_like",
    }


def test_live_publishing_is_paced(monkeypatch, scenario_dir, lcm_types):
    sent = []

    class Recorder:
        def __init__(self, url):
            self.url = url

        def publish(self, channel, utime, data):
            sent.append((time.perf_counter(), channel, data))

        def close(self):
            pass

    monkeypatch.setattr(sim, "LcmPublisher", Recorder)
    t0 = time.perf_counter()
    assert (
        sim.main(
            [
                str(scenario_dir / "contact_free.yaml"),
                "--live",
                "--lcm-url",
                "memq://",
                "--duration",
                "0.3",
                "--quiet",
            ]
        )
        == 0
    )
    assert len(sent) == 2 * 301
    stamps = np.array([s[0] for s in sent[::2]]) - t0
    # Never early (absolute deadlines), on average on time.
    assert np.all(stamps >= np.arange(301) * DT - 1e-3)
    assert stamps[-1] == pytest.approx(0.3, abs=0.1)
    js = lcm_types.joint_state_v2_t.decode(sent[-2][2])
    assert js.utime == 300_000 and js.sequence == 301 and js.source_id != 0


def test_bad_scenarios_are_errors_that_name_the_key(tmp_path, scenario_dir, capsys):
    with pytest.raises(ScenarioError, match="force.magnitud"):
        _scenario(scenario_dir, "paper_link6", **{"force.magnitud": 3.0})
    with pytest.raises(ScenarioError, match="measurement.torque_noise_std"):
        _scenario(scenario_dir, "paper_link6", **{"measurement.torque_noise_std": -1.0})
    with pytest.raises(ScenarioError, match="controller.kp"):
        sim.build_simulation(
            _scenario(scenario_dir, "paper_link6", **{"controller.kp": [1.0, 2.0]})
        )
    with pytest.raises(ScenarioError, match="targets.cpf.point_mm: unknown metric"):
        _scenario(scenario_dir, "paper_link6", **{"targets.cpf.point_mm": 1.0})
    with pytest.raises(ScenarioError, match="targets.lsq"):
        _scenario(scenario_dir, "paper_link6", **{"targets.lsq": {"link": 6}})
    assert _scenario(scenario_dir, "paper_link6").targets["cpf"]["point_cm"] == 0.5
    bad = tmp_path / "bad.yaml"
    bad.write_text("model: {urdf: x.urdf}\nduraton: 3\n")
    assert sim.main([str(bad), "-o", str(tmp_path / "x.lcmlog")]) == 2
    assert "duraton" in capsys.readouterr().err


def test_help(capsys):
    with pytest.raises(SystemExit) as exc:
        sim.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for flag in (
        "--output",
        "--live",
        "--lcm-url",
        "--duration",
        "--seed",
        "--joint-channel",
        "--truth-channel",
        "--quiet",
    ):
        assert flag in out
