"""The real-arm pieces: the seeded sensor-offset draw, the Fourier
trajectory in contact-sim, the release-time metric, and bench/real_arm.py
end to end on a tiny case.

The release metric is checked on synthetic estimate logs whose release is
known by construction (to the sample, 1 ms); the offset draw against its
bounds and numpy's stream; the Fourier playback against the series itself.
"""

import copy
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import yaml

from contact_tools import evaluate, excite, sim
from contact_tools.scenario import BiasRandomConfig, ScenarioError, scenario_from_dict

REPO = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR") or REPO / "build").resolve()


def _like(scenario_dir):
    return yaml.safe_load((scenario_dir / "lwr4plus_like.yaml").read_text())


# --------------------------------------------------------------------------
# Seeded torque-sensor offsets.


def test_offset_draw_within_bounds_and_reproducible(scenario_dir):
    data = _like(scenario_dir)
    assert data["measurement"]["torque_bias_random"] == {"seed": 1, "bias": 0.4, "drift": 0.1}
    biases, drifts = [], []
    for seed in range(40):
        d = copy.deepcopy(data)
        d["measurement"]["torque_bias_random"]["seed"] = seed
        s = sim.Simulation(scenario_from_dict(d, base_dir=scenario_dir, name="t"))
        biases.append(s.bias)
        drifts.append(s.bias_drift * 60.0)
    biases, drifts = np.array(biases), np.array(drifts)
    assert np.all(np.abs(biases) <= 0.4) and np.all(np.abs(drifts) <= 0.1)
    # The draw uses its range: 280 uniform draws come within 5 % of each bound.
    assert biases.max() > 0.38 and biases.min() < -0.38
    assert drifts.max() > 0.095 and drifts.min() < -0.095
    # The documented stream: 7 offsets, then 7 drifts, of default_rng(seed).
    u = np.random.default_rng(3).uniform(-1.0, 1.0, 14)
    b, dr = BiasRandomConfig(seed=3, bias=0.4, drift=0.1).draw(7)
    np.testing.assert_array_equal(b, 0.4 * u[:7])
    np.testing.assert_array_equal(dr, 0.1 * u[7:])
    # Same seed, same arm; the draw adds to an explicit offset.
    d = copy.deepcopy(data)
    d["measurement"]["torque_bias_random"]["seed"] = 3
    d["measurement"]["torque_bias"] = 1.0
    s = sim.Simulation(scenario_from_dict(d, base_dir=scenario_dir, name="t"))
    np.testing.assert_allclose(s.bias, 1.0 + b, atol=1e-15)
    np.testing.assert_allclose(s.torque_bias(30.0), 1.0 + b + 0.5 * dr, atol=1e-12)


def test_offset_draw_is_in_the_measured_torque(scenario_dir):
    d = _like(scenario_dir)
    d["duration"] = 0.2
    sc = scenario_from_dict(d, base_dir=scenario_dir, name="t")
    r = sim.run_simulation(sc, noise=False)
    b, dr = BiasRandomConfig(seed=1, bias=0.4, drift=0.1).draw(7)
    expected = b + np.outer(r.t, dr) / 60.0
    np.testing.assert_allclose(r.tau_meas - r.tau_sensor, expected, rtol=0, atol=1e-12)


def test_offset_draw_bad_keys_name_the_key(scenario_dir):
    for key, value, match in (
        ("bias", 6.0, "torque_bias_random.bias"),
        ("drift", -0.1, "torque_bias_random.drift"),
        ("seed", -1, "torque_bias_random.seed"),
        ("offset", 0.1, "torque_bias_random.offset"),
    ):
        d = _like(scenario_dir)
        d["measurement"]["torque_bias_random"][key] = value
        with pytest.raises(ScenarioError, match=match):
            scenario_from_dict(d, base_dir=scenario_dir)


# --------------------------------------------------------------------------
# contact-sim plays a contact-excite trajectory.


def test_fourier_trajectory_is_played(scenario_dir, tmp_path, urdf_path):
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf_path))
    # A random series of contact-excite's form, scaled into the limits
    # (the optimiser is tested in test_identify.py).
    bounds = excite.make_bounds(model)
    free = np.random.default_rng(2).normal(0.0, 0.5, 2 * 7 * 2)
    t_check = np.linspace(0.0, 2.0, 1200, endpoint=False)
    q0 = np.array(excite.PAPER_Q0)
    traj = excite._build(free, 7, 3, 2.0, q0, bounds, t_check)
    coeffs = tmp_path / "ex.yaml"
    coeffs.write_text(yaml.safe_dump(traj.to_dict()))
    d = _like(scenario_dir)
    d["trajectory"] = {"type": "fourier", "file": str(coeffs)}
    d["duration"] = 3.0
    sc = scenario_from_dict(d, base_dir=scenario_dir, name="t")
    r = sim.run_simulation(sc, noise=False)
    q_d, _, _ = traj.evaluate(r.t)
    np.testing.assert_allclose(r.q_des, q_d, atol=1e-12)
    # Periodic: 2.5 s plays 0.5 s again; and the plant follows it.
    np.testing.assert_allclose(r.q_des[2500], r.q_des[500], atol=1e-12)
    assert np.ptp(r.q_des, axis=0).max() > 0.05  # it moves
    assert np.max(np.abs(r.q_true - r.q_des)) < 2e-3
    # Relative paths are the scenario's; a bad file names it.
    d["trajectory"]["file"] = "ex.yaml"
    assert scenario_from_dict(d, base_dir=tmp_path).trajectory.file == coeffs.resolve()
    (tmp_path / "bad.yaml").write_text("period: 1.0\n")
    d["trajectory"]["file"] = "bad.yaml"
    with pytest.raises(ScenarioError, match="trajectory.file: .*bad.yaml"):
        scenario_from_dict(d, base_dir=tmp_path)
    d["trajectory"] = {"type": "fourier"}
    with pytest.raises(ScenarioError, match="trajectory.file: required"):
        scenario_from_dict(d, base_dir=tmp_path)


# --------------------------------------------------------------------------
# Release time.


def _truth_force(n=3000, on=1000, ramp_end=2000, ramp=200):
    """(utime us, force (n, 3) N): 1 kHz, zero before `on`, 20 N, ramping
    linearly to 0 at sample ramp_end (the first zero sample after it)."""
    utime = np.arange(n, dtype=np.int64) * 1000 + 5_000_000
    mag = np.zeros(n)
    mag[on:ramp_end] = 20.0
    k = np.arange(ramp_end - ramp, ramp_end)
    mag[k] = 20.0 * (ramp_end - k) / ramp
    force = np.zeros((n, 3))
    force[:, 2] = mag
    return utime, force


def test_release_time_on_synthetic_logs():
    utime, force = _truth_force()
    assert evaluate.force_end_utime(utime, force) == utime[2000]
    det = np.zeros(3000, dtype=bool)
    det[1003:2037] = True  # reported ended at sample 2037: 37 ms after the force
    assert evaluate.release_time_ms(utime, force, utime, det) == pytest.approx(37.0, abs=1e-9)
    det[:] = False
    det[1003:1950] = True  # ended 50 ms before the force did
    assert evaluate.release_time_ms(utime, force, utime, det) == pytest.approx(-50.0, abs=1e-9)
    det[2100:2200] = True  # a later, separate detection is not the contact's end
    assert evaluate.release_time_ms(utime, force, utime, det) == pytest.approx(-50.0, abs=1e-9)
    det[:] = False
    det[1003:] = True  # latched to the end of the log
    assert evaluate.release_time_ms(utime, force, utime, det) == math.inf
    det[:] = False  # never detected: no release to measure
    assert evaluate.release_time_ms(utime, force, utime, det) is None
    # The estimate on its own (sparser) clock, shuffled.
    est = utime[::2].copy()
    det = (est >= utime[1003]) & (est < utime[2041])
    order = np.random.default_rng(0).permutation(est.size)
    assert evaluate.release_time_ms(utime, force, est[order], det[order]) == pytest.approx(42.0)
    # No force, or a force still on at the end: None.
    assert evaluate.release_time_ms(utime, np.zeros((3000, 3)), utime, det) is None
    f2 = force.copy()
    f2[-1, 2] = 1.0
    assert evaluate.release_time_ms(utime, f2, utime, np.ones(3000, bool)) is None


def test_release_time_in_the_evaluation_rows():
    from contact_tools import logdata

    utime, force = _truth_force()
    n = utime.size
    truth = logdata.Estimates(
        utime=utime,
        t=(utime - utime[0]) * 1e-6,
        recv_utime=utime,
        method=np.full(n, 3),
        fit_error=np.zeros(n),
        condition_number=np.zeros(n),
        num_contacts=(np.linalg.norm(force, axis=1) > 0).astype(int),
        num_alternatives=np.zeros(n, int),
        mode_link=np.full((n, 1), 6),
        mode_point_link=np.zeros((n, 1, 3)),
        mode_point_base=np.zeros((n, 1, 3)),
        mode_force_base=force[:, None, :],
        mode_probability=np.ones((n, 1)),
        mode_spread=np.zeros((n, 1)),
    )
    est = copy.deepcopy(truth)
    est.num_contacts = np.zeros(n, int)
    est.num_contacts[1010:2080] = 1
    row = evaluate.evaluate_method(truth, est)
    assert row["release_ms"] == pytest.approx(80.0)
    assert row["delay_ms"] == pytest.approx(10.0 - 0.0, abs=1.0)
    assert "release_ms" in evaluate.METRICS
    passed = evaluate.apply_targets(dict(row), {"release_ms": 100.0})["verdict"]
    failed = evaluate.apply_targets(dict(row), {"release_ms": 50.0})["verdict"]
    assert passed == "PASS" and failed == "FAIL (release_ms)"


# --------------------------------------------------------------------------
# bench/real_arm.py end to end.


def test_real_arm_bench_tiny(tmp_path):
    """The whole pipeline on a tiny case: 12 s excitation, identification,
    four configurations (one re-zeroed per run), contact-free 4 s, the two paper pushes shortened,
    two random pushes. Checks the structure and the physics that must hold
    even here (the exact model raises no false detection)."""
    out = tmp_path / "ra"
    env = dict(os.environ, CONTACT_BUILD_DIR=str(BUILD), PYTHONPATH=str(REPO / "tools"))
    proc = subprocess.run(
        [sys.executable, str(REPO / "bench" / "real_arm.py"), "--tiny", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    import json

    rep = json.loads((out / "real_arm.json").read_text())
    assert (out / "real_arm.md").read_text().startswith("# Real arm")
    (seed,) = rep["seeds"]
    s = rep["per_seed"][str(seed)]
    for cfg in ("nominal", "identified", "rezeroed", "exact"):
        assert cfg in s["configs"]
    # Every run re-zeroed on its own 2 s rest log. At the paper's start pose
    # the re-zeroed offset is the true one at the runs' start plus the
    # identified model's gravity error there, g_true(q0) - g_id(q0): within
    # 0.02 N m (std of a 2 s mean 0.002-0.005 N m, drift over the 1 s from
    # the rest's mid-point to the start <= 0.0017 N m).
    import pinocchio as pin

    from contact_tools import scenario as scn

    sd = out / ("seed%d" % seed)
    q0 = np.array(scn.PAPER_Q0, dtype=float)
    g = {}
    for name, urdf in (
        ("id", sd / "identified" / "identified.urdf"),
        ("ex", sd / "exact" / "exact.urdf"),
    ):
        m = pin.buildModelFromUrdf(str(urdf))
        g[name] = pin.computeGeneralizedGravity(m, m.createData(), q0)
    expected = np.array(s["offsets"]["true_run_start"]) + g["ex"] - g["id"]
    for case in s["cases"]:
        if case["name"] in ("free_paper", "paper_link6", "paper_link3"):
            err = np.abs(np.array(case["rezero_offset"]) - expected)
            assert err.max() < 0.02, (case["name"], err)
    ex = s["configs"]["exact"]
    assert ex["free_detections"] == 0
    # The exact model's residual is noise: well under 0.1 N m RMS on every joint.
    assert max(ex["free_residual_rms"]) < 0.1
    assert 0.0 < s["identification_s"] < 300.0
    assert len(s["thresholds"]["identified"]) == 7 and len(s["thresholds"]["exact"]) == 7
    assert {t["name"] for t in s["targets"]} >= {"contact-free detections", "link 6 point"}
    assert "PASS" in proc.stdout or "FAIL" in proc.stdout
