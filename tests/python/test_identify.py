"""contact-excite and contact-identify on synthetic data.

The plant is a mismatched copy of the URDF model (every link +10 % mass and
inertia, link 4's centre of mass shifted by (1, -0.5, 2) cm, link 3's
inertia +20 %); its torques are Pinocchio's own inverse dynamics (pin.rnea)
along a contact-excite trajectory. contact-sim is not used.

Stated tolerances: without noise every base parameter within 1e-3 |beta| +
1e-5; with 0.1 N m torque noise within 4 of its reported std (the consistent set
within 3 std of the identified base parameters); friction and
offsets within 5 % / 0.01 N m.
"""

import json
import os
import pathlib
import shutil
import subprocess
import time

import numpy as np
import pytest
import yaml

pin = pytest.importorskip("pinocchio")
pytest.importorskip("scipy")

from contact_tools import contract, excite, identify, logdata  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
URDF = REPO / "config" / "lwr4plus" / "lwr4plus.urdf"
CONFIG = REPO / "config" / "lwr4plus.yaml"
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR") or REPO / "build").resolve()
RATE = 1000.0
FV = np.array([0.8, 0.7, 0.5, 0.5, 0.3, 0.2, 0.1])
FC = np.array([0.5, 0.6, 0.4, 0.3, 0.2, 0.1, 0.05])
OFFSET = np.array([0.2, -0.3, 0.1, 0.05, -0.05, 0.02, 0.01])


@pytest.fixture(scope="module")
def model():
    return pin.buildModelFromUrdf(str(URDF))


@pytest.fixture(scope="module")
def base(model):
    return identify.BaseParameters.from_model(model)


@pytest.fixture(scope="module")
def plant(model):
    p = identify.model_with(model, identify.nominal_parameters(model))
    for i in range(1, model.njoints):
        inertia = p.inertias[i]
        shift = np.array([0.01, -0.005, 0.02]) if i == 4 else np.zeros(3)
        scale = 1.1 * (1.2 if i == 3 else 1.0)
        p.inertias[i] = pin.Inertia(
            inertia.mass * 1.1, inertia.lever + shift, inertia.inertia * scale
        )
    return p


@pytest.fixture(scope="module")
def trajectory(model, base):
    # A short optimisation keeps the test fast; the CLI's default runs longer.
    traj, cond = excite.optimise(model, restarts=2, maxiter=3, seed=3, base=base)
    print(f"\nexcitation: condition number {cond:.1f}")
    return traj


def samples(traj, seconds):
    t = np.arange(int(seconds * RATE) + 1) / RATE
    return (t, *traj.evaluate(t))


def plant_torque(plant, q, qd, qdd):
    return identify.predict(plant, identify.nominal_parameters(plant), q, qd, qdd)


# --------------------------------------------------------------------------
# contact-excite


def test_excite_limits_rest_and_determinism(model, base, tmp_path):
    bounds = excite.make_bounds(model)
    a, c1 = excite.optimise(model, restarts=1, maxiter=2, seed=5, base=base, bounds=bounds)
    b, c2 = excite.optimise(model, restarts=1, maxiter=2, seed=5, base=base, bounds=bounds)
    assert c1 == c2 and np.array_equal(a.a, b.a)
    t = np.linspace(0, a.period, 20001)
    q, qd, qdd = a.evaluate(t)
    assert np.all(q >= bounds.lower - 1e-9) and np.all(q <= bounds.upper + 1e-9)
    assert np.all(np.abs(qd) <= bounds.vmax + 1e-9)
    assert np.all(np.abs(qdd) <= bounds.amax + 1e-9)
    for k in (0, -1):
        np.testing.assert_allclose(q[k], excite.PAPER_Q0, atol=1e-9)
        np.testing.assert_allclose(qd[k], 0, atol=1e-9)
        np.testing.assert_allclose(qdd[k], 0, atol=1e-9)
    # The CLI: CSV at 1 kHz and a YAML that plays the same trajectory.
    rc = excite.main(
        [
            str(URDF),
            "--out",
            str(tmp_path / "ex"),
            "--restarts",
            "1",
            "--maxiter",
            "1",
            "--period",
            "4",
        ]
    )
    assert rc == 0
    csv = np.loadtxt(tmp_path / "ex.csv", delimiter=",", skiprows=1)
    assert csv.shape == (4001, 22)
    np.testing.assert_allclose(np.diff(csv[:, 0]), 1e-3, atol=1e-9)
    again = excite.FourierTrajectory.from_yaml(tmp_path / "ex.yaml")
    q2, qd2, qdd2 = again.evaluate(csv[:, 0])
    np.testing.assert_allclose(q2, csv[:, 1:8], atol=1e-7)
    np.testing.assert_allclose(qdd2, csv[:, 15:22], atol=1e-6)


# --------------------------------------------------------------------------
# Library


def test_base_parameters_noise_free_and_noisy(model, base, plant, trajectory):
    t, q, qd, qdd = samples(trajectory, 30)
    tau = plant_torque(plant, q, qd, qdd)
    beta_true = base.of(identify.nominal_parameters(plant))
    s = identify.preprocess(t, q, qd, tau)
    r = identify.identify(model, s, base=base)
    err = np.abs(r.beta - beta_true)
    print(f"noise-free: max |beta err| {err.max():.2e}, cond {r.cond_base:.1f}")
    assert np.all(err <= 1e-3 * np.abs(beta_true) + 1e-5)
    pi, info = identify.consistent_parameters(model, base, r.beta, r.beta_std)
    np.testing.assert_allclose(base.of(pi), r.beta, rtol=1e-3, atol=1e-5)
    for i in range(model.njoints - 1):
        assert identify.pseudo_inertia_eigenvalues(pi[10 * i : 10 * i + 10])[0] > 0
    names = [u["name"] for u in info["unexcited"]]
    assert "lwr_link_1.m" in names  # link 1's mass moves nothing
    before = identify.rms(
        identify.predict(model, identify.nominal_parameters(model), s.q, s.qd, s.qdd) - s.tau
    )
    after = identify.rms(identify.predict(model, pi, s.q, s.qd, s.qdd) - s.tau)
    print("noise-free RMS before", np.round(before, 4), "after", np.round(after, 6))
    assert np.all(after < 1e-3)

    rng = np.random.default_rng(7)
    s = identify.preprocess(t, q, qd, tau + 0.1 * rng.standard_normal(tau.shape))
    r = identify.identify(model, s, base=base)
    z = np.abs(r.beta - beta_true) / r.beta_std
    print(f"noise 0.1 N m: max |beta err| / std {z.max():.2f}, sigma {np.round(r.sigma, 4)}")
    assert np.all(z < 4.0)
    pi, info = identify.consistent_parameters(model, base, r.beta, r.beta_std)
    assert info["base_error_over_std_max"] < 3.0
    for i in range(model.njoints - 1):
        assert identify.pseudo_inertia_eigenvalues(pi[10 * i : 10 * i + 10])[0] > 0


def test_friction_and_offsets(model, base, plant, trajectory):
    t, q, qd, qdd = samples(trajectory, 30)
    tau = plant_torque(plant, q, qd, qdd) + FV * qd + FC * np.tanh(qd / 0.01) + OFFSET
    rng = np.random.default_rng(2)
    s = identify.preprocess(t, q, qd, tau + 0.1 * rng.standard_normal(tau.shape))
    r = identify.identify(model, s, friction=True, offsets=True, base=base)
    print("Fv", np.round(r.fv, 3), "Fc", np.round(r.fc, 3), "tau0", np.round(r.offset, 3))
    np.testing.assert_allclose(r.fv, FV, rtol=0.05, atol=0.01)
    np.testing.assert_allclose(r.fc, FC, rtol=0.05, atol=0.01)
    np.testing.assert_allclose(r.offset, OFFSET, rtol=0.05, atol=0.01)


def test_bad_input(model, base, trajectory):
    t, q, qd, qdd = samples(trajectory, 5)
    tau = np.zeros_like(q)
    with pytest.raises(identify.IdentificationError, match="NaN"):
        bad = q.copy()
        bad[100, 2] = np.nan
        identify.check_raw(t, bad, qd, tau, 7)
    with pytest.raises(identify.IdentificationError, match="gaps"):
        keep = np.r_[0:1000, 1200 : len(t)]
        identify.check_raw(t[keep], q[keep], qd[keep], tau[keep], 7)
    with pytest.raises(identify.IdentificationError, match="the URDF 6"):
        identify.check_raw(t, q, qd, tau, 6)
    # Too little data; too little excitation (the arm still at q0: gravity only).
    s = identify.preprocess(t[:400], q[:400], qd[:400], tau[:400])
    with pytest.raises(identify.IdentificationError, match="too little data"):
        identify.identify(model, s, base=base)
    t, q, qd, qdd = samples(trajectory, 20)
    q[:] = excite.PAPER_Q0
    qd[:] = 0
    s = identify.preprocess(t, q, qd, np.zeros_like(q))
    with pytest.raises(identify.IdentificationError, match="not identifiable.*lwr_link_1.Izz"):
        identify.identify(model, s, base=base)


# --------------------------------------------------------------------------
# Command line


def write_log(path, t, q, qd, tau):
    w = logdata.LogWriter(path)
    for i in range(len(t)):
        u = int(round(1_000_000 + t[i] * 1e6))
        w.publish(
            contract.JOINT_STATE,
            u,
            contract.encode_joint_state_v2(u, q[i], qd[i], tau[i], 7, i + 1),
        )
    w.close()


def contact_torque(plant, q, f=(0.0, 25.0, -15.0), link=5):
    """J^T f of a force f (N, base frame) at joint `link`'s origin (the end of link 4)."""
    m = plant
    d = m.createData()
    out = np.zeros_like(q)
    for i in range(len(q)):
        pin.computeJointJacobians(m, d, q[i])
        j = pin.getJointJacobian(m, d, link, pin.LOCAL_WORLD_ALIGNED)[:3]
        out[i] = j.T @ np.asarray(f)
    return out


@pytest.fixture(scope="module")
def cli_dir(tmp_path_factory, plant, trajectory, lcm_types):
    d = tmp_path_factory.mktemp("ident")
    # The reference config, comments and all, with its URDF path relative to d.
    text = CONFIG.read_text().replace(
        "urdf: lwr4plus/lwr4plus.urdf", f"urdf: {os.path.relpath(URDF, d)}"
    )
    (d / "cfg.yaml").write_text(text)
    rng = np.random.default_rng(11)
    t, q, qd, qdd = samples(trajectory, 60)
    plain = plant_torque(plant, q, qd, qdd) + 0.1 * rng.standard_normal(q.shape)
    tau = plain + FV * qd + FC * np.tanh(qd / 0.01) + OFFSET
    write_log(d / "id.lcm", t, q, qd, tau)
    # Validation: another (random, unoptimised) Fourier trajectory of 20 s.
    model = identify.model_with(plant, identify.nominal_parameters(plant))
    bounds = excite.make_bounds(model)
    tcheck = np.linspace(0, 8.0, 2000, endpoint=False)
    x = np.random.default_rng(5).normal(0, 0.5, 2 * 7 * 4)
    other = excite._build(x, 7, 5, 8.0, np.array(excite.PAPER_Q0), bounds, tcheck)
    other.periods = 3
    tv, qv, qdv, qddv = samples(other, 20)
    tauv = plant_torque(plant, qv, qdv, qddv) + 0.1 * rng.standard_normal(qv.shape)
    write_log(d / "val.lcm", tv, qv, qdv, tauv + FV * qdv + FC * np.tanh(qdv / 0.01) + OFFSET)
    burst = (t >= 15.0) & (t < 15.5)
    tc = plain[:30001].copy()
    tc[burst[:30001]] += contact_torque(plant, q[:30001][burst[:30001]])
    write_log(d / "contact.lcm", t[:30001], q[:30001], qd[:30001], tc)
    return d


def test_cli_identifies_60s_and_config_checks(cli_dir, base, plant):
    out = cli_dir / "out"
    t0 = time.perf_counter()
    c0 = time.process_time()
    rc = identify.main(
        [
            str(cli_dir / "id.lcm"),
            "--config",
            str(cli_dir / "cfg.yaml"),
            "--out",
            str(out),
            "--validate",
            str(cli_dir / "val.lcm"),
            "--friction",
            "--offsets",
        ]
    )
    elapsed = time.perf_counter() - t0
    cpu = time.process_time() - c0
    print(f"\ncontact-identify, 60 s + 20 s validation: {elapsed:.1f} s wall, {cpu:.1f} s CPU")
    assert rc == 0
    # The bound (60 s on this machine) on the CPU time, all threads:
    # the wall time of a shared machine says more about the other jobs.
    assert cpu <= 60.0
    rep = json.loads((out / "report.json").read_text())
    print("RMS id before", np.round(rep["rms_error_identification"]["before"], 3))
    print("RMS id after ", np.round(rep["rms_error_identification"]["after"], 3))
    print("RMS val after", np.round(rep["rms_error_validation"]["after"], 3))
    print("base_threshold", np.round(rep["recommended_base_threshold"], 3))
    assert all(a < 0.05 for a in rep["rms_error_validation"]["after"])
    assert rep["unexcited_parameters"]
    for name in ("identified.urdf", "report.md", "contactd.yaml"):
        assert (out / name).is_file()
    # The identified URDF loads, with the same kinematics.
    m = pin.buildModelFromUrdf(str(out / "identified.urdf"))
    m0 = pin.buildModelFromUrdf(str(URDF))
    assert m.nq == m0.nq
    for i in range(1, m.njoints):
        np.testing.assert_allclose(
            m.jointPlacements[i].homogeneous, m0.jointPlacements[i].homogeneous
        )
    # Its inertials reproduce the identified base parameters, near the plant's.
    beta = np.array([b["value"] for b in rep["base_parameters"]])
    std = np.array([b["std"] for b in rep["base_parameters"]])
    pi_urdf = identify.nominal_parameters(m)
    assert np.all(np.abs(base.of(pi_urdf) - beta) < 3 * std)
    beta_plant = base.of(identify.nominal_parameters(plant))
    assert np.all(np.abs(beta - beta_plant) < 4 * std)
    for i in range(m.njoints - 1):
        assert identify.pseudo_inertia_eigenvalues(pi_urdf[10 * i : 10 * i + 10])[0] > 0
    text = (out / "contactd.yaml").read_text()
    cfg = yaml.safe_load(text)
    assert cfg["robot"]["urdf"] == "identified.urdf"
    assert "# Per-joint values: one number for every joint" in text  # comments kept
    want = yaml.safe_load(CONFIG.read_text())
    for section in ("lcm", "channels", "input", "realtime", "pinv", "cpf"):
        assert cfg[section] == want[section]
    assert len(cfg["detector"]["base_threshold"]) == 7
    np.testing.assert_allclose(cfg["observer"]["friction"]["viscous"], FV, rtol=0.05, atol=0.01)
    np.testing.assert_allclose(cfg["observer"]["friction"]["coulomb"], FC, rtol=0.05, atol=0.01)
    np.testing.assert_allclose(rep["torque_offsets"]["value"], OFFSET, rtol=0.05, atol=0.01)
    # The offsets go to contactd's robot.torque_offset (subtracted from the measured torque).
    np.testing.assert_allclose(cfg["robot"]["torque_offset"], OFFSET, rtol=0.05, atol=0.01)
    assert "torque sensor offsets tau0" in text
    # The detector's model-error file, referenced by the config, on the fit's covariance.
    assert cfg["detector"]["model_error"] == "model_error.yaml"
    me = identify.read_model_error(out / "model_error.yaml")
    assert me["friction"] and me["offsets"]
    assert len(me["cholesky"]) == base.size + 21
    # The recommended threshold comes from contactd's residual on the validation
    # data, the noise as the detector counts it subtracted: at most 1.5 x what the
    # exact model (the plant's parameters) needs by the same procedure, and far
    # below what the nominal (10 % off) model needs.
    cfg_in = yaml.safe_load((cli_dir / "cfg.yaml").read_text())
    raw = [identify.read_joint_log(cli_dir / "val.lcm", 7, cfg_in)]
    exact = identify.Params(identify.nominal_parameters(plant), FV, FC, OFFSET, 0.01)
    thr_exact, _ = identify.recommended_threshold(m0, exact, cfg_in, raw)
    nominal = identify.Params(identify.nominal_parameters(m0), FV, FC, OFFSET, 0.01)
    thr_nominal, _ = identify.recommended_threshold(m0, nominal, cfg_in, raw)
    rec = np.array(rep["recommended_base_threshold"])
    print("base_threshold exact", np.round(thr_exact, 3), "nominal", np.round(thr_nominal, 3))
    assert np.all(rec <= 1.5 * thr_exact + 1e-12)
    assert np.all(thr_nominal[1:4] > 10 * thr_exact[1:4])  # the 10 % error: joints 2-4
    np.testing.assert_allclose(cfg["detector"]["base_threshold"], rec, atol=1e-4)
    # The generated config moves with its directory and passes contactd's check.
    moved = cli_dir / "moved"
    shutil.copytree(out, moved)
    contactd = BUILD / "daemon" / "contactd"
    assert contactd.is_file(), f"{contactd} not built (build the project first)"
    proc = subprocess.run(
        [str(contactd), "--config", str(moved / "contactd.yaml"), "--check-config"],
        cwd="/",
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_cli_refuses_contact_and_excludes_it(cli_dir, capsys):
    args = [str(cli_dir / "contact.lcm"), "--config", str(cli_dir / "cfg.yaml")]
    rc = identify.main(args + ["--out", str(cli_dir / "c1")])
    err = capsys.readouterr().err
    print(err)
    assert rc != 0
    assert "contact-like" in err and "contact.lcm t = " in err
    import re

    spans = re.findall(r"t = ([0-9.]+)\.\.([0-9.]+) s", err)
    assert len(spans) == 1
    t0, t1 = map(float, spans[0])
    assert 14.7 <= t0 <= 15.0 and 15.5 <= t1 <= 15.8
    rc = identify.main(args + ["--out", str(cli_dir / "c2"), "--exclude-outliers"])
    assert rc == 0
    rep = json.loads((cli_dir / "c2" / "report.json").read_text())
    assert len(rep["outlier_spans_excluded"]) == 1


def test_cli_joint_count_mismatch(cli_dir, tmp_path, capsys):
    t = np.arange(3000) / RATE
    z = np.zeros((len(t), 6))
    w = logdata.LogWriter(tmp_path / "six.lcm")
    for i in range(len(t)):
        u = int(1_000_000 + t[i] * 1e6)
        w.publish(contract.JOINT_STATE, u, contract.encode_joint_state(u, z[i], z[i], z[i]))
    w.close()
    rc = identify.main(
        [
            str(tmp_path / "six.lcm"),
            "--config",
            str(cli_dir / "cfg.yaml"),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert rc != 0
    assert "the log has 6 joints, the URDF 7" in capsys.readouterr().err


def test_cli_gap_nan_and_short_logs(cli_dir, trajectory, plant, tmp_path, capsys):
    t, q, qd, qdd = samples(trajectory, 3)
    tau = plant_torque(plant, q, qd, qdd)
    cfg = ["--config", str(cli_dir / "cfg.yaml"), "--out", str(tmp_path / "o")]
    keep = np.r_[0:1000, 1100 : len(t)]
    write_log(tmp_path / "gap.lcm", t[keep], q[keep], qd[keep], tau[keep])
    assert identify.main([str(tmp_path / "gap.lcm")] + cfg) != 0
    assert "gaps longer than 5.0 ms (0.999..1.100 s)" in capsys.readouterr().err
    bad = tau.copy()
    bad[1500, 3] = np.nan
    write_log(tmp_path / "nan.lcm", t, q, qd, bad)
    assert identify.main([str(tmp_path / "nan.lcm")] + cfg) != 0
    assert "NaN/inf tau, first at t = 1.500 s" in capsys.readouterr().err
    write_log(tmp_path / "short.lcm", t[:1500], q[:1500], qd[:1500], tau[:1500])
    assert identify.main([str(tmp_path / "short.lcm")] + cfg) != 0
    assert "too little data" in capsys.readouterr().err


def _cosine(seconds, q0, amp, omega):
    t = np.arange(int(seconds * RATE) + 1) / RATE
    wt = np.outer(t, omega)
    return t, q0 + amp * (1 - np.cos(wt)), amp * omega * np.sin(wt), amp * omega**2 * np.cos(wt)


def _consistent_rms(model, base, s, sv, projection, refit):
    """Validation RMS of the least-squares fit and of the consistent set written."""
    r = identify.identify(model, s, offsets=True, base=base)
    cov = r.cov[: base.size, : base.size] if projection == "covariance" else None
    pi, _ = identify.consistent_parameters(model, base, r.beta, r.beta_std, beta_cov=cov)
    ls = identify.rms(identify.predict_base(model, base, r.beta, r, sv) - sv.tau)
    if refit:
        r = identify.refit_friction_offsets(model, base, s, pi, r)
    params = identify.Params(pi, r.fv, r.fc, r.offset, 0.01)
    return ls, identify.rms(identify.predict(model, params, sv.q, sv.qd, sv.qdd) - sv.tau)


def test_consistent_set_after_a_short_identification(model, base, plant, trajectory):
    """3 s of the 10 s-period excitation (about the least data identify accepts
    with offsets): the consistent set, whitened by the base-parameter covariance
    and with the offsets refitted, predicts a different motion within 1.3x of
    the least-squares fit's RMS on every joint (bench/model_error.py, seed 7:
    1.04x; the per-parameter-std projection without refit: 16.8x on joint 2)
    and below 0.05 N m; here the old projection is > 2x worse on some joint
    (measured 3.2x on joint 2). At 30 s within 1.05x."""
    rng = np.random.default_rng(5)
    t, q, qd, qdd = samples(trajectory, 30.0)
    tau = plant_torque(plant, q, qd, qdd) + OFFSET + 0.1 * rng.standard_normal(q.shape)
    q0 = np.array(excite.PAPER_Q0)
    amp = np.array([0.4, 0.3, 0.4, 0.3, 0.5, 0.4, 0.5])
    omega = np.array([0.9, 1.3, 0.7, 1.1, 1.5, 0.8, 1.2])
    tv, qv, qdv, qddv = _cosine(10.0, q0, amp, omega)
    tauv = plant_torque(plant, qv, qdv, qddv) + OFFSET + 0.1 * rng.standard_normal(qv.shape)
    sv = identify.preprocess(tv, qv, qdv, tauv)
    for seconds, factor in ((3.0, 1.3), (30.0, 1.05)):
        k = int(seconds * RATE) + 1
        s = identify.preprocess(t[:k], q[:k], qd[:k], tau[:k])
        ls, new = _consistent_rms(model, base, s, sv, "covariance", True)
        _, old = _consistent_rms(model, base, s, sv, "diagonal", False)
        print(
            f"\n{seconds:.0f} s: validation RMS [N m] LS {np.round(ls, 4)}\n"
            f"  consistent (covariance, refit) {np.round(new, 4)}\n"
            f"  consistent (own std, no refit) {np.round(old, 4)}"
        )
        assert np.all(new <= factor * ls), (seconds, new / ls)
        # At noise level (0.1 N m filtered to 20 Hz: about 0.02 N m) on every joint.
        assert np.all(new < 0.05), new
        if seconds == 3.0:  # what the projection fixes: the old one is far off
            assert np.max(old / new) > 2.0, old / new


# --------------------------------------------------------------------------
# A changed tool (--payload)

#: +1 kg at 5 cm along the flange axis of link 7, a 3 cm sphere.
PAYLOAD_MASS = 1.0
PAYLOAD_COM = np.array([0.0, 0.0, 0.05])


def test_payload_recovers_an_added_mass(model, trajectory, lcm_types, tmp_path):
    """10 s of the excitation on the URDF's arm whose link 7 carries +1 kg at
    5 cm (a 3 cm solid sphere), torque noise 0.1 N m, torque offsets OFFSET:
    contact-identify --payload --offsets on the URDF's own config recovers
    the added mass within 0.03 kg, the link's COM within 2 mm, its rotational
    inertia about the COM within 0.005 kg m^2 per element and the offsets
    within 0.01 N m; links 1-6 are written unchanged."""
    plant = identify.model_with(model, identify.nominal_parameters(model))
    i_sphere = 0.4 * PAYLOAD_MASS * 0.03**2 * np.eye(3)
    extra = pin.Inertia(PAYLOAD_MASS, PAYLOAD_COM, i_sphere)
    plant.inertias[7] = plant.inertias[7] + extra
    truth = plant.inertias[7]
    text = CONFIG.read_text().replace(
        "urdf: lwr4plus/lwr4plus.urdf", f"urdf: {os.path.relpath(URDF, tmp_path)}"
    )
    (tmp_path / "cfg.yaml").write_text(text)
    cfg = yaml.safe_load(text)
    fv = identify._config_friction(cfg, "viscous", 7)
    fc = identify._config_friction(cfg, "coulomb", 7)
    rng = np.random.default_rng(17)
    t, q, qd, qdd = samples(trajectory, 10.0)
    tau = plant_torque(plant, q, qd, qdd) + fv * qd + fc * np.tanh(qd / 0.01) + OFFSET
    write_log(tmp_path / "tool.lcm", t, q, qd, tau + 0.1 * rng.standard_normal(q.shape))
    out = tmp_path / "out"
    rc = identify.main(
        [str(tmp_path / "tool.lcm"), "--payload", "--offsets", "--config"]
        + [str(tmp_path / "cfg.yaml"), "--out", str(out)]
    )
    assert rc == 0
    rep = json.loads((out / "payload.json").read_text())
    m0 = model.inertias[7].mass
    print(
        f"\npayload: mass {rep['before']['mass']:.4f} -> {rep['after']['mass']:.4f} kg"
        f" (true {truth.mass:.4f}), COM {np.round(rep['after']['com'], 4)}"
        f" (true {np.round(truth.lever, 4)}), offsets {np.round(rep['torque_offsets']['value'], 4)}"
    )
    assert abs(rep["after"]["mass"] - m0 - PAYLOAD_MASS) < 0.03
    assert np.max(np.abs(np.array(rep["after"]["com"]) - truth.lever)) < 0.002
    assert np.max(np.abs(np.array(rep["after"]["inertia"]) - truth.inertia)) < 0.005
    np.testing.assert_allclose(rep["torque_offsets"]["value"], OFFSET, atol=0.01)
    # The written model: links 1-6 as they were, link 7 the new one, config runs.
    new = pin.buildModelFromUrdf(str(out / "identified.urdf"))
    for i in range(1, 7):
        np.testing.assert_allclose(
            new.inertias[i].toDynamicParameters(),
            model.inertias[i].toDynamicParameters(),
            atol=1e-7,
        )
    assert abs(new.inertias[7].mass - rep["after"]["mass"]) < 1e-6
    c = yaml.safe_load((out / "contactd.yaml").read_text())
    assert c["robot"]["urdf"] == "identified.urdf"
    np.testing.assert_allclose(c["robot"]["torque_offset"], OFFSET, atol=0.01)
    before, after = (np.array(rep["rms_error"][k]) for k in ("before", "after"))
    assert np.max(before) > 0.5 and np.max(after) < 0.05, (before, after)
    contactd = BUILD / "daemon" / "contactd"
    assert contactd.is_file(), f"{contactd} not built (build the project first)"
    r = subprocess.run(
        [str(contactd), "--config", str(out / "contactd.yaml"), "--check-config"],
        cwd="/",
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_payload_refuses_a_still_arm(model, trajectory):
    """The arm held at one pose (gravity only) cannot tell the last link's
    inertia: refused, the parameters named; too short a log likewise."""
    t, q, qd, qdd = samples(trajectory, 6.0)
    q[:], qd[:], qdd[:] = excite.PAPER_Q0, 0.0, 0.0
    tau = plant_torque(model, q, qd, qdd)
    s = identify.preprocess(t, q, qd, tau)
    params = identify.Params.nominal(model)
    with pytest.raises(
        identify.IdentificationError, match="payload: not identifiable.*lwr_link_7.Ixx"
    ):
        identify.identify_payload(model, s, params)
    with pytest.raises(identify.IdentificationError, match="too little data"):
        identify.identify_payload(model, s.select(np.arange(100)), params)
