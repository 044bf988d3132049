"""Tests of the MuJoCo engine (engine: mujoco, tools/contact_tools/plant_mujoco.py).

MuJoCo's arm is checked against Pinocchio on the same URDF (mass matrix with
the rotor inertia, bias forces); the link-side sensor identity against
MuJoCo's own contacts; the truth against a press on a known point.
"""

import copy

import mujoco  # tools/requirements.txt pins it: missing is a failure, not a skip
import numpy as np
import pinocchio as pin
import pytest
import yaml

from contact_tools import plant_mujoco, sim
from contact_tools.plant import contact_jacobian
from contact_tools.scenario import ScenarioError, scenario_from_dict


def _data(scenario_dir):
    return yaml.safe_load((scenario_dir / "mujoco_press_link6.yaml").read_text())


def _press(scenario_dir, **push):
    """A 0.8 s run, arm held at q0, one push 0.3-0.7 s on link 4."""
    d = _data(scenario_dir)
    d["duration"] = 0.8
    d["trajectory"] = {"type": "hold"}
    p = d["pushes"][0]
    p.update(
        link="lwr_link_4",
        point=[0.06, 0.0, 0.12],
        magnitude=20.0,
        onset=0.3,
        ramp=0.05,
        end=0.7,
        direction={"type": "normal_tilt", "tilt_deg": 0.0},
    )
    p.update(push)
    return d


def _simulation(scenario_dir, data, noise=False):
    sc = scenario_from_dict(data, base_dir=scenario_dir, name="test")
    return sim.build_simulation(sc, noise=noise)


def test_mass_matrix_and_bias_equal_pinocchio(scenario_dir):
    s = _simulation(scenario_dir, _data(scenario_dir))
    s.reset()
    pm = s.plant_model  # the plant's bodies with armature = B
    pd = pm.createData()
    rng = np.random.default_rng(3)
    n = s.n
    full = np.zeros((s.m.nv, s.m.nv))
    worst_m = worst_b = 0.0
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, n)
        v = rng.uniform(-1.5, 1.5, n)
        s.d.qpos[:n], s.d.qvel[:n] = q, v
        mujoco.mj_forward(s.m, s.d)
        mujoco.mj_fullM(s.m, s.d, full)  # the mujoco 4 signature (requirements.txt)
        M = pin.crba(pm, pd, q)
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(pm, pd, q, v)
        worst_m = max(worst_m, np.max(np.abs(full[:n, :n] - M)))
        worst_b = max(worst_b, np.max(np.abs(s.d.qfrc_bias[:n] - nle)))
        # The probe is a separate body: no coupling with the arm.
        assert np.max(np.abs(full[:n, n:])) == 0.0
    print(f"M: worst {worst_m:.1e}, bias: worst {worst_b:.1e} (20 random states)")
    assert worst_m < 1e-6, worst_m
    assert worst_b < 1e-6, worst_b
    # The rotor inertia is in: M_jj exceeds the rigid arm's by B.
    assert np.allclose(s.m.dof_armature[:n], 0.2)
    assert np.all(s.m.dof_damping[:n] == 0.0) and np.all(s.m.dof_frictionloss[:n] == 0.0)
    assert np.all(s.m.jnt_limited[:n] == 0)


def test_link_side_identity_equals_contact_forces(scenario_dir):
    """Without noise, M qdd + n - tau_J = sum_c J_c^T f_c (rigid arm's M, n
    from Pinocchio; J_c at MuJoCo's contact points, f_c its forces)."""
    tilted = {"type": "normal_tilt", "tilt_deg": 20.0}
    data = _press(scenario_dir, direction=tilted)
    data["mujoco"]["average"] = False  # at the sample instant: the exact identity
    s = _simulation(scenario_dir, data)
    rigid = s.model  # nominal bodies, no armature (the plant has no mismatch here)
    data = rigid.createData()
    worst, checked, peak = 0.0, 0, 0.0
    for smp in s.samples():
        if not smp.raw_contacts:
            continue
        q, v, qdd = smp.q_true, smp.v_true, smp.qdd_true
        lhs = pin.rnea(rigid, data, q, v, qdd) - smp.tau_sensor
        rhs = np.zeros(s.n)
        pin.framesForwardKinematics(rigid, data, q)
        for c in smp.raw_contacts:
            frame = rigid.getFrameId(c["link_name"])
            _, _, J = contact_jacobian(rigid, data, q, frame, c["point_link"])
            rhs += J.T @ c["force_base"]
        worst = max(worst, np.max(np.abs(lhs - rhs)))
        peak = max(peak, np.max(np.abs(rhs)))
        checked += 1
    assert checked > 300
    assert peak > 2.0  # a real push: N m on the joints
    # Measured 1.7e-14 N m at torques of 4 N m (the normal force is
    # MuJoCo's contact, the friction an applied force at the same point).
    print(f"identity: worst {worst:.2e} N m over {checked} samples, peak {peak:.2f} N m")
    assert worst < 1e-9, worst


def test_press_on_known_point_gives_truth_there(scenario_dir):
    s = _simulation(scenario_dir, _press(scenario_dir))
    target = np.array([0.06, 0.0, 0.12])  # on the link-4 cylinder, outward normal +x
    rows = [smp for smp in s.samples() if 0.45 <= smp.t <= 0.6]
    assert len(rows) == 151
    for smp in rows:
        assert len(smp.truth_contacts) == 1
        c = smp.truth_contacts[0]
        assert c["link_index"] == 4
        # The point on the STL (96 facets: within 0.03 mm of the cylinder);
        # the 20 N push turns the stiffly held arm by ~2 mrad under the hand,
        # which holds its point in the base frame: the fingertip rolls
        # ~0.3 mm.
        assert np.linalg.norm(c["point_link"] - target) < 5e-4
        f_link = s._link_pose(4)[0].T @ c["force_base"]
        assert abs(np.linalg.norm(f_link) - 20.0) < 0.5
        assert f_link[0] / np.linalg.norm(f_link) < -np.cos(np.radians(2.0))  # inward normal
    rep = s.surface_report()
    assert rep["over"] == 0 and rep["max_mm"] < 0.05


def test_truth_is_encoded_with_mujoco_contacts(scenario_dir):
    from contact_tools import contract

    s = _simulation(scenario_dir, _press(scenario_dir))
    for smp in s.samples():
        if smp.t >= 0.5:
            break
    _, truth = sim._encode_sample(s, smp, 500000)
    msg = contract.lcm_types().contact_estimate_t.decode(truth)
    assert msg.num_contacts == 1 and msg.contacts[0].link_index == 4
    assert msg.num_alternatives == len(smp.raw_contacts) >= 1
    assert np.allclose(msg.contacts[0].force_base, smp.truth_contacts[0]["force_base"])


def test_scenario_errors_name_the_key(scenario_dir):
    d = _data(scenario_dir)
    bad = copy.deepcopy(d)
    bad["plant"]["model"] = "ideal"
    for key in ("torque_source", "rotor_inertia", "joint_stiffness"):
        bad["plant"].pop(key)
    with pytest.raises(ScenarioError, match="plant.model: geared"):
        _simulation(scenario_dir, bad)
    bad = copy.deepcopy(d)
    bad["engine"] = "pinocchio"
    with pytest.raises(ScenarioError, match="mujoco: only with engine: mujoco"):
        scenario_from_dict(bad, base_dir=scenario_dir)
    bad = copy.deepcopy(d)
    bad["probe"]["radius"] = -1.0
    with pytest.raises(ScenarioError, match="probe.radius"):
        scenario_from_dict(bad, base_dir=scenario_dir)
    bad = copy.deepcopy(d)
    bad["pushes"][0]["modulation"]["amplitude"] = 30.0
    with pytest.raises(ScenarioError, match=r"pushes\[0\].modulation.amplitude"):
        scenario_from_dict(bad, base_dir=scenario_dir)
    bad = copy.deepcopy(d)
    bad["pushes"][0]["onset"] = 0.2  # the approach takes 0.25 s
    with pytest.raises(ScenarioError, match=r"pushes\[0\].onset: .* must be >= 0.25"):
        scenario_from_dict(bad, base_dir=scenario_dir)
    bad = copy.deepcopy(d)
    bad["pushes"][0]["wobble"] = 1
    with pytest.raises(ScenarioError, match=r"pushes\[0\].wobble"):
        scenario_from_dict(bad, base_dir=scenario_dir)


def test_convex_pieces_listing(repo_root):
    pieces = plant_mujoco.convex_pieces(repo_root / "config" / "lwr4plus" / "lwr4plus.urdf")
    assert sorted(pieces) == ["lwr_base"] + [f"lwr_link_{i}" for i in range(1, 8)]
    assert len(pieces["lwr_link_3"]) == 3
    assert pieces["lwr_link_6"][0][1] is None  # the clipped sphere: a mesh
    assert pieces["lwr_link_6"][1][1][0] == "cylinder"


def test_shipped_mujoco_scenarios_run(scenario_dir):
    """Every mujoco_*.yaml loads, builds and runs its first 50 ms."""
    paths = sorted(scenario_dir.glob("mujoco_*.yaml"))
    assert paths
    for path in paths:
        s = sim.build_simulation(path, duration=0.05)
        assert sum(1 for _ in s.samples()) == 51, path.name


def test_fingertip_slips_on_the_moving_arm_without_losing_contact(scenario_dir):
    """The paper's link-6 press with the hand fixed in the base frame: the
    wrist moves under the fingertip until the across spring and the 25 deg
    tilt exceed mu f_n (~2.6 s), then it slips. The contact holds (MuJoCo's
    own soft friction bounced it off here: 0 to 110 N), and every contact
    force stays in the friction cone."""
    d = _data(scenario_dir)
    d["duration"] = 3.2
    d["mujoco"]["average"] = False
    d["pushes"][0]["path"] = {"type": "base"}
    s = _simulation(scenario_dir, d)
    mu = d["probe"]["friction"]
    forces = []
    for smp in s.samples():
        if smp.t < 2.25:
            continue
        assert len(smp.raw_contacts) >= 1, smp.t
        for c in smp.raw_contacts:
            n_in = s._normal_contacts()[c["link_index"]][2]  # probe -> link
            f = c["force_base"]
            fn = float(np.dot(f, n_in))  # the robot is pushed along +n_in
            ft = np.linalg.norm(f - fn * n_in)
            # The friction's cap uses the normal force of the previous 0.1 ms
            # step: within 1 % of mu f_n (measured: up to 0.13 %).
            assert fn > 0.0 and ft <= mu * fn * (1.0 + 1e-2), (smp.t, fn, ft)
        forces.append(np.linalg.norm(smp.force_base))
    forces = np.array(forces)
    slips = s._slips
    assert slips > 500  # steps of 0.1 ms that slipped
    # 20 N along the push plus the across spring (300 N/m over the link's
    # travel): measured 13.3-22.8 N.
    assert 10.0 < forces.min() and forces.max() < 30.0, (forces.min(), forces.max())


def test_contact_sim_reports_the_surface_distance(scenario_dir, tmp_path, capsys, lcm_types):
    """contact-sim on a MuJoCo scenario writes the log and reports how far
    MuJoCo's contact points lie from the STL surface."""
    from contact_tools import logdata

    out = tmp_path / "press.lcmlog"
    d = _press(scenario_dir, onset=0.3, ramp=0.02, end=0.45)
    d["duration"] = 0.5
    path = tmp_path / "press.yaml"
    d["model"]["urdf"] = str((scenario_dir / d["model"]["urdf"]).resolve())
    path.write_text(yaml.safe_dump(d))
    assert sim.main([str(path), "-o", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if "from the STL surface" in x]
    assert len(line) == 1, err
    assert "0 beyond 0.5 mm" in line[0] and "primitives+convex" in line[0]
    truth = logdata.read_log(str(out)).truth
    assert len(truth) == 501
    f = np.linalg.norm(np.nan_to_num(truth.force_base), axis=1)
    assert abs(np.max(f) - 20.0) < 1.0 and np.all(truth.link_index[f > 1.0] == 4)


def test_held_fingertip_rolls_with_its_radius(scenario_dir):
    """Press and hold on the moving arm (the paper's trajectory): the hand
    goes with the point, the link turns under the fingertip, whose contact
    point rolls over the link by about radius x the turn (issue 9: 0.6-4.4 mm
    for 1 cm over an 8 s hold, 0.1-1.1 mm for 2 mm)."""
    travel = {}
    for radius in (0.002, 0.01):
        d = _data(scenario_dir)
        d["duration"] = 6.0
        d["probe"]["radius"] = radius
        d["pushes"][0].update(end=6.0)
        s = _simulation(scenario_dir, d)
        pts = [smp.truth_contacts[0]["point_link"] for smp in s.samples() if smp.t >= 2.3]
        pts = np.array(pts)
        travel[radius] = float(np.max(np.linalg.norm(pts - pts[0], axis=1)))
    print(f"rolling over 3.7 s of hold: {travel}")
    assert 0.3e-3 < travel[0.01] < 6e-3, travel
    assert travel[0.002] < 0.5 * travel[0.01], travel
