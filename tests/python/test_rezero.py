"""contact-identify --rezero: torque offsets from a log of the arm at rest.

The plant is the like-LWR4+ arm of seed 2 (config/scenarios/lwr4plus_like.yaml:
geared, link-side sensors, per-link mismatch, offsets drawn +-0.4 N m and
drifting up to 0.1 N m/min) simulated by contact-sim's Simulation; the
config given to --rezero is that arm's exact model (its true inertials as a
URDF), so the offsets are the only unknown. Stated tolerance: 4 x the
offset's standard error 0.1 N m / sqrt(N) (N = 2001 samples: 0.0022 N m, so
0.009 N m); the reported std between 0.8 and 3 x 0.1 / sqrt(N) (the held
arm's PD jitter adds correlated torque on joint 2) and covering the error. A moving log
and a touched log are refused with the time span named.
"""

import copy
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import yaml

pytest.importorskip("pinocchio")
pytest.importorskip("scipy")

from contact_tools import identify, realarm  # noqa: E402
from contact_tools import scenario as scn  # noqa: E402
from contact_tools import sim as simmod  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
URDF = REPO / "config" / "lwr4plus" / "lwr4plus.urdf"
CONFIG = REPO / "config" / "lwr4plus.yaml"
SEED = 2
Q0 = [0.2, 0.3, -0.1, 1.3, 0.2, -0.3, 0.6]
CLOCK = 90.0  # s: the rest starts 1.5 min into the sensors' time line


def rest_dict(duration=2.0, trajectory=None, force=None, clock=CLOCK):
    d = realarm.motion(SEED, trajectory or {"type": "hold", "q0": Q0}, duration, 77)
    d["measurement"]["sensor_clock_start"] = clock
    d["force"] = force
    return d


@pytest.fixture(scope="module")
def exact_config(tmp_path_factory):
    """contactd config of the seed's exact model (offsets 0: to be re-zeroed)."""
    d = tmp_path_factory.mktemp("exact")
    sim, pi, model = realarm.true_model(SEED)
    identify.write_urdf(URDF, d / "exact.urdf", model, pi)
    text, missing = identify.edit_yaml_text(
        CONFIG.read_text(), {("robot", "urdf"): str(d / "exact.urdf")}
    )
    assert not missing
    (d / "contactd.yaml").write_text(text)
    return d / "contactd.yaml", sim


def test_sensor_clock_start_shifts_the_drift():
    d = rest_dict(clock=0.0)
    a = simmod.Simulation(scn.scenario_from_dict(d, str(realarm.SCENARIOS), name="a"))
    d["measurement"]["sensor_clock_start"] = 30.0
    b = simmod.Simulation(scn.scenario_from_dict(d, str(realarm.SCENARIOS), name="b"))
    np.testing.assert_allclose(b.torque_bias(0.0), a.torque_bias(30.0), atol=1e-15)
    np.testing.assert_allclose(b.torque_bias(1.0) - b.torque_bias(0.0), a.bias_drift, atol=1e-15)
    assert np.max(np.abs(a.bias_drift)) * 60 > 0.02  # the seed drifts: the test means something
    d["measurement"]["sensor_clock_start"] = -1.0
    with pytest.raises(scn.ScenarioError, match="sensor_clock_start"):
        scn.scenario_from_dict(d, str(realarm.SCENARIOS), name="c")


def test_rezero_recovers_the_offsets(exact_config, tmp_path):
    cfg, sim = exact_config
    log = realarm.simulate("rest", rest_dict(), tmp_path / "rest.lcmlog")
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "contact_tools.identify", "--rezero", str(log)]
        + ["--config", str(cfg), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    rep = yaml.safe_load((out / "rezero.json").read_text())
    n = 2001
    truth = sim.bias + sim.bias_drift * (CLOCK + 1.0)  # mean over the 2 s rest
    err = np.array(rep["offset"]) - truth
    se = 0.1 / math.sqrt(n)
    print("\nrezero error [N m]", np.round(err, 5), "standard error", round(se, 5))
    assert rep["rest_logs"][0]["samples"] == n
    std = np.array(rep["offset_std"])
    print("reported std [N m]", np.round(std, 5))
    assert np.max(np.abs(err)) < 4 * se
    # The reported std: at least the white-noise figure, at most 3x it (joint 2's
    # held-arm jitter is correlated), and it covers the error.
    assert np.all(std >= 0.8 * se) and np.all(std <= 3 * se)
    assert np.all(np.abs(err) < 4 * std)
    # Without re-zeroing the config's offsets (0) are off by the true ones.
    assert np.max(np.abs(truth)) > 20 * se
    # The written config: offsets in, paths absolute, everything else carried.
    new = yaml.safe_load((out / "contactd.yaml").read_text())
    old = yaml.safe_load(cfg.read_text())
    np.testing.assert_allclose(new["robot"]["torque_offset"], rep["offset"], atol=1e-5)
    assert pathlib.Path(new["robot"]["urdf"]).is_absolute()
    for sec in ("observer", "detector", "cpf", "input"):
        assert new.get(sec) == old.get(sec), sec
    assert "rezero" in (out / "rezero.md").read_text()


def test_rezero_config_runs_from_elsewhere(exact_config, tmp_path):
    import os

    build = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR") or REPO / "build")
    contactd = build / "daemon" / "contactd"
    if not contactd.is_file():
        pytest.fail(f"contactd not built at {contactd} (set CONTACT_BUILD_DIR)")
    cfg, _ = exact_config
    log = realarm.simulate("rest", rest_dict(duration=0.5), tmp_path / "rest.lcmlog")
    identify.rezero([log], cfg, tmp_path / "o", log=lambda m: None)
    r = subprocess.run(
        [str(contactd), "--config", str(tmp_path / "o" / "contactd.yaml"), "--check-config"],
        cwd="/",
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_rezero_refuses_moving_and_touched(exact_config, tmp_path):
    cfg, _ = exact_config
    moving = copy.deepcopy(realarm.VALIDATION)
    log = realarm.simulate("mv", rest_dict(1.0, moving), tmp_path / "mv.lcmlog")
    with pytest.raises(identify.IdentificationError, match=r"moves at t = [0-9.]+\.\.[0-9.]+ s"):
        identify.rezero([log], cfg, tmp_path / "o1", log=lambda m: None)
    push = yaml.safe_load((realarm.SCENARIOS / "paper_link6.yaml").read_text())["force"]
    push.update(onset=0.8, ramp=0.1, end=1.4, magnitude=15.0)
    log = realarm.simulate("touch", rest_dict(2.0, force=push), tmp_path / "touch.lcmlog")
    with pytest.raises(identify.IdentificationError, match="touched") as exc:
        identify.rezero([log], cfg, tmp_path / "o2", log=lambda m: None)
    # The span named covers the push (0.8..1.4 s, padded by 0.1 s).
    import re

    m = re.search(r"touched.*? at t = ([0-9.]+)\.\.([0-9.]+) s", exc.value.args[0])
    t0, t1 = float(m.group(1)), float(m.group(2))
    assert 0.6 <= t0 <= 0.95 and 1.25 <= t1 <= 1.6, (t0, t1)
    assert not (tmp_path / "o2" / "contactd.yaml").exists()
    # The CLI: exit 2 and the message on stderr.
    r = subprocess.run(
        [sys.executable, "-m", "contact_tools.identify", "--rezero", str(log)]
        + ["--config", str(cfg), "--out", str(tmp_path / "o3")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "touched" in r.stderr, r.stderr
