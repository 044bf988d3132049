"""The C++ joint-torque regressor and model-error term against Pinocchio and
contact-identify, the model_error.yaml checks, and the Python replica of
contactd's residual (behind the recommended threshold) against contactd.

- Y(q, qd, qdd) of build/tests/regressor_probe equals Pinocchio's
  computeJointTorqueRegressor on the LWR4+ URDF to 1e-9 (relative to the
  largest entry, at least 1) on 300 random states;
- sigma_model of the probe (ModelErrorTerm::instantaneous) equals
  identify.model_error_sigma to 1e-9 relative on 200 states;
- a bad or mismatched model_error.yaml stops contactd --check-config with a
  message naming the file and the field;
- identify.observer_residual equals contactd --replay's CONTACT_RESIDUAL to
  1e-8 N m on a 3 s log.
"""

import os
import pathlib
import subprocess
import types

import numpy as np
import pytest
import yaml

pin = pytest.importorskip("pinocchio")
pytest.importorskip("scipy")

from contact_tools import contract, identify, logdata  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
URDF = REPO / "config" / "lwr4plus" / "lwr4plus.urdf"
CONFIG = REPO / "config" / "lwr4plus.yaml"
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR") or REPO / "build").resolve()
PROBE = BUILD / "tests" / "regressor_probe"
CONTACTD = BUILD / "daemon" / "contactd"


@pytest.fixture(scope="module")
def model():
    return pin.buildModelFromUrdf(str(URDF))


def states(model, k, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, (k, model.nv))
    qd = rng.uniform(-2.0, 2.0, (k, model.nv))
    qdd = rng.uniform(-10.0, 10.0, (k, model.nv))
    return q, qd, qdd


def run_probe(args, q, qd, qdd):
    assert PROBE.is_file(), f"{PROBE} not built (build the project first)"
    text = "\n".join(" ".join(f"{x:.17g}" for x in np.concatenate(s)) for s in zip(q, qd, qdd))
    out = subprocess.run(
        [str(PROBE), *map(str, args)], input=text, capture_output=True, text=True, check=True
    ).stdout
    return np.array([np.array(line.split(), dtype=float) for line in out.strip().splitlines()])


def test_regressor_equals_pinocchio(model):
    n = model.nv
    q, qd, qdd = states(model, 300, 20261215)
    rows = run_probe([URDF], q, qd, qdd)
    assert rows.shape == (300, n * 10 * n)
    data = model.createData()
    worst = 0.0
    for i in range(len(q)):
        ref = pin.computeJointTorqueRegressor(model, data, q[i], qd[i], qdd[i])
        ours = rows[i].reshape(n, 10 * n)
        worst = max(worst, np.max(np.abs(ours - ref)) / max(1.0, np.max(np.abs(ref))))
    print(f"\nregressor: worst relative difference to Pinocchio {worst:.2e}")
    assert worst < 1e-9


def synthetic_model_error(model, friction=True, offsets=True, seed=3):
    """A model_error dict on the true base parameters with a random covariance."""
    base = identify.BaseParameters.from_model(model)
    n = model.nv
    p = base.size + (2 * n if friction else 0) + (n if offsets else 0)
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((p, p)) * 1e-2
    cov = a @ a.T + np.diag(rng.uniform(1e-6, 1e-4, p))
    res = types.SimpleNamespace(
        cov=cov, base=base, friction=friction, offsets=offsets, smoothing_velocity=0.02
    )
    return identify.model_error_data(model, res), cov


@pytest.mark.parametrize("friction,offsets", [(True, True), (False, False), (False, True)])
def test_sigma_model_equals_identify(model, tmp_path, friction, offsets):
    me, cov = synthetic_model_error(model, friction, offsets)
    lo = identify.read_model_error_dict(me)
    np.testing.assert_allclose(lo @ lo.T, cov, rtol=0, atol=1e-14 * np.abs(cov).max())
    path = tmp_path / "model_error.yaml"
    identify.write_model_error(path, me)
    me_read = identify.read_model_error(path)
    q, qd, qdd = states(model, 200, 7)
    qd[:5] *= 1e-3  # the Coulomb column's tanh away from saturation
    ours = run_probe([URDF, path], q, qd, qdd)[:, -model.nv :]
    theirs = identify.model_error_sigma(model, me_read, q, qd, qdd)
    # Directly: sqrt(y Sigma y^T) with the covariance itself.
    data = model.createData()
    y = identify.model_error_regressor(model, me_read, q[0], qd[0], qdd[0], data)
    np.testing.assert_allclose(theirs[0], np.sqrt(np.einsum("ij,jk,ik->i", y, cov, y)), rtol=1e-9)
    rel = np.max(np.abs(ours - theirs) / np.abs(theirs))
    print(f"\nsigma_model: worst relative difference C++ / Python {rel:.2e}")
    assert np.all(theirs > 0)
    assert rel < 1e-9


def check_config(cfg_dir, me_text, name="model_error.yaml"):
    text = (
        CONFIG.read_text()
        .replace("urdf: lwr4plus/lwr4plus.urdf", f"urdf: {URDF}")
        .replace('model_error: ""', f"model_error: {name}")
    )
    assert f"model_error: {name}" in text
    (cfg_dir / "cfg.yaml").write_text(text)
    if me_text is not None:
        (cfg_dir / name).write_text(me_text)
    return subprocess.run(
        [str(CONTACTD), "--config", str(cfg_dir / "cfg.yaml"), "--check-config"],
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_model_error_file_checked(model, tmp_path):
    assert CONTACTD.is_file(), f"{CONTACTD} not built"
    me, _ = synthetic_model_error(model)
    good = tmp_path / "good.yaml"
    identify.write_model_error(good, me)
    text = good.read_text()
    proc = check_config(tmp_path, text)
    assert proc.returncode == 0, proc.stderr
    assert "detector.model_error = " in proc.stdout
    p = len(me["cholesky"])
    bad = {
        "joints": text.replace("lwr_joint_3", "other_joint"),
        "cholesky": "\n".join(text.splitlines()[:-1]) + "\n",  # one row short
        "format": text.replace("contactd-model-error-1", "contactd-model-error-9"),
        "surprise": text + "surprise: 1\n",
        "friction": text.replace("friction: true", "friction: maybe"),
        "columns": text.replace("columns: [", "columns: [70, "),
    }
    for field, t in bad.items():
        proc = check_config(tmp_path, t)
        assert proc.returncode == 2, (field, proc.stdout)
        msg = proc.stderr
        assert "model_error.yaml" in msg and f"{field}:" in msg, (field, msg)
        assert "detector.model_error" in msg
    # A factor row of the wrong length names the row.
    rows = text.splitlines()
    rows[-p + 2] = rows[-p + 2].replace("[", "[1.0, ", 1)
    proc = check_config(tmp_path, "\n".join(rows) + "\n")
    assert proc.returncode == 2 and "cholesky: row 3" in proc.stderr, proc.stderr
    proc = check_config(tmp_path, None, name="missing.yaml")
    assert proc.returncode == 2 and "missing.yaml" in proc.stderr, proc.stderr


def test_observer_replica_matches_contactd(model, tmp_path, lcm_types):
    assert CONTACTD.is_file(), f"{CONTACTD} not built"
    rng = np.random.default_rng(1)
    dt = 1e-3
    t = np.arange(3000) * dt
    w = np.array([0.9, 1.3, 0.7, 1.1, 1.7, 0.5, 2.1])
    q = 0.4 * np.sin(np.outer(t, w)) + np.array([0, 0.5, 0, 1.2, 0, 0.3, 0])
    qd = 0.4 * w * np.cos(np.outer(t, w)) + 1e-3 * rng.standard_normal(q.shape)
    tau = 2.0 * np.sin(np.outer(t, w[::-1])) + 0.1 * rng.standard_normal(q.shape)
    log = tmp_path / "in.lcm"
    wr = logdata.LogWriter(log)
    for i in range(len(t)):
        u = 1_000_000 + int(round(t[i] * 1e6))
        wr.publish(
            contract.JOINT_STATE,
            u,
            contract.encode_joint_state_v2(u, q[i], qd[i], tau[i], 5, i + 1),
        )
    wr.close()
    cfg = yaml.safe_load(CONFIG.read_text())
    cfg["robot"]["urdf"] = str(URDF)
    cfg["robot"]["torque_offset"] = [0.1, -0.2, 0.0, 0.3, 0.0, 0.0, 0.05]
    cfg["observer"]["friction"]["viscous"] = [0.5] * 7
    cfg["observer"]["friction"]["coulomb"] = [0.3] * 7
    cfg["cpf"]["enabled"] = False
    (tmp_path / "cfg.yaml").write_text(yaml.safe_dump(cfg))
    out = tmp_path / "out.lcm"
    subprocess.run(
        [
            str(CONTACTD),
            "--config",
            str(tmp_path / "cfg.yaml"),
            "--replay",
            str(log),
            "--output",
            str(out),
            "--no-copy-input",
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    res = logdata.read_log(out).residual
    v_s = cfg["observer"]["friction"]["smoothing_velocity"]
    params = identify.Params(
        identify.nominal_parameters(model),
        np.full(7, 0.5),
        np.full(7, 0.3),
        np.array(cfg["robot"]["torque_offset"]),
        v_s,
    )
    r, _ = identify.observer_residual(
        model, params, t, q, qd, tau, cfg["observer"]["gain"], cfg["observer"]["output_filter"]
    )
    assert len(res.residual) == len(t)
    err = np.max(np.abs(res.residual - r))
    print(
        f"\nobserver replica vs contactd: max |r difference| {err:.2e} N m"
        f" (|r| up to {np.abs(r).max():.2f} N m)"
    )
    assert np.abs(r).max() > 1.0  # a residual worth comparing
    assert err < 1e-8
