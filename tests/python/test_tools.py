"""Tests of the Python tools (contact_tools: logdata, evaluate, plot, record).

Synthetic logs are built with the generated LCM types: 400 samples at 1 kHz
from utime 5 s; a truth force of (12, -5, 9) N (15.8 N) on link 6 at the
paper's point from sample 100; a pseudoinversion estimate offset by exactly
(1, 0, 0) cm with the force scaled by 1.1 from sample 107 (7 ms delay), on
link 5 for samples 250-259; a particle-filter estimate offset by
(0, 0.3, 0.4) cm (0.5 cm) with 0.95 times the force from sample 110, an
alternative exactly at the truth, and no estimate for samples 300-304; the
residual detects from sample 104. The evaluation window 0.25 s to 0.349 s
holds samples 250-349 (100 samples), so the missing shares are 10 % and 5 %.

Run quickly without the network test: pytest -m "not net".
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
TOOLS = ROOT / "tools"
URDF = ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"


def _lcm_py_dir():
    """Directory holding the generated package contact_estimation."""
    for candidate in (os.environ.get("CONTACT_LCM_PY"), ROOT / "build" / "lcm_py"):
        if candidate and (pathlib.Path(candidate) / "contact_estimation" / "__init__.py").is_file():
            return pathlib.Path(candidate)
    out = pathlib.Path("/tmp/lcm_py_tools_test")
    if not (out / "contact_estimation" / "__init__.py").is_file():
        lcm_files = sorted(str(p) for p in (ROOT / "lcm_types").glob("*.lcm"))
        subprocess.run(
            ["/usr/bin/lcm-gen", "--python", "--ppath", str(out)] + lcm_files, check=True
        )
    return out


LCM_PY = _lcm_py_dir()
for _path in (str(TOOLS), str(LCM_PY)):
    if _path not in sys.path:
        sys.path.insert(0, _path)

import lcm  # noqa: E402

import contact_estimation as ce  # noqa: E402
from contact_tools import contract, evaluate, logdata, plot, record  # noqa: E402

N_SAMPLES = 400
T0_US = 5_000_000
DT_US = 1000
N_JOINTS = 7
ONSET = 100  # first sample with the true force
RES_DETECT = 104  # first sample with residual in_contact
PINV_DETECT = 107  # first sample with a pinv estimate
CPF_DETECT = 110  # first sample with a cpf estimate
PINV_WRONG = range(250, 260)  # pinv on link 5
CPF_NONE = range(300, 305)  # no cpf estimate
WINDOW = ("0.25", "0.349")  # s: samples 250..349
TRUE_LINK = 6
TRUE_POINT = np.array([-0.043, -0.0495, -0.023])
TRUE_FORCE = np.array([12.0, -5.0, 9.0])
PINV_OFFSET = np.array([0.01, 0.0, 0.0])
CPF_OFFSET = np.array([0.0, 0.003, 0.004])


def _point(link, point_link, force_base, probability=1.0, spread=0.0):
    c = ce.contact_point_t()
    c.link_index = link
    c.link_name = f"lwr_link_{link}"
    c.point_link = [float(x) for x in point_link]
    c.point_base = [float(x) for x in point_link + np.array([0.0, 0.0, 0.8])]
    c.force_base = [float(x) for x in force_base]
    c.probability = float(probability)
    c.spread = float(spread)
    return c


def _estimate(utime, method, contacts, alternatives=()):
    msg = ce.contact_estimate_t()
    msg.utime = utime
    msg.method = method
    msg.fit_error = 0.01
    msg.condition_number = 3.0 if method == 0 else 0.0
    msg.num_contacts = len(contacts)
    msg.contacts = list(contacts)
    msg.num_alternatives = len(alternatives)
    msg.alternatives = list(alternatives)
    return msg.encode()


def write_synthetic_log(path, truth=True, contact=True):
    """The log described in the module doc; returns the published counts.

    contact=False: a contact-free run (zero truth force), where the
    residual nevertheless flags samples 200-202 and the filter reports a
    contact at samples 201-202.
    """
    rng = np.random.default_rng(1)
    log = logdata.LogWriter(path)
    counts = {}

    def write(channel, utime, data):
        log.write_event(utime + 150, channel, data)
        counts[channel] = counts.get(channel, 0) + 1

    for k in range(N_SAMPLES):
        utime = T0_US + k * DT_US
        t = k * 1e-3
        js = ce.joint_state_t()
        js.utime = utime
        js.num_joints = N_JOINTS
        js.position = [0.1 * (1 - np.cos(t))] * N_JOINTS
        js.velocity = [0.1 * np.sin(t)] * N_JOINTS
        js.torque = list(rng.normal(0.0, 0.1, N_JOINTS))
        write(contract.JOINT_STATE, utime, js.encode())

        forced = contact and k >= ONSET
        if truth:
            contacts = [_point(TRUE_LINK, TRUE_POINT, TRUE_FORCE)] if forced else []
            write(contract.CONTACT_TRUTH, utime, _estimate(utime, 2, contacts))

        res = ce.residual_t()
        res.utime = utime
        res.num_joints = N_JOINTS
        level = 4.0 if forced else 0.0
        res.residual = list(
            level * np.linspace(-1.0, 1.0, N_JOINTS) + rng.normal(0.0, 0.05, N_JOINTS)
        )
        res.threshold = [1.5] * N_JOINTS
        detected = (k >= RES_DETECT) if contact else (200 <= k <= 202)
        res.in_contact = 1 if detected else 0
        res.link_index = TRUE_LINK if detected else 0
        write(contract.CONTACT_RESIDUAL, utime, res.encode())

        pinv = []
        if contact and k >= PINV_DETECT:
            link = 5 if k in PINV_WRONG else TRUE_LINK
            pinv = [_point(link, TRUE_POINT + PINV_OFFSET, 1.1 * TRUE_FORCE)]
        write(contract.CONTACT_PINV, utime, _estimate(utime, 0, pinv))

        cpf, alts = [], []
        if (contact and k >= CPF_DETECT and k not in CPF_NONE) or (not contact and k in (201, 202)):
            cpf = [_point(TRUE_LINK, TRUE_POINT + CPF_OFFSET, 0.95 * TRUE_FORCE, 0.7, 0.002)]
            alts = [_point(TRUE_LINK, TRUE_POINT, TRUE_FORCE, 0.3, 0.004)]
        write(contract.CONTACT_CPF, utime, _estimate(utime, 1, cpf, alts))

        if cpf and k % 10 == 0:
            parts = ce.contact_particles_t()
            parts.utime = utime
            parts.link_index = TRUE_LINK
            parts.num_particles = 60
            pts = TRUE_POINT + CPF_OFFSET + rng.normal(0.0, 0.003, (60, 3))
            parts.point_link = [list(p) for p in pts]
            parts.weight = list(np.full(60, 1.0 / 60))
            write(contract.CONTACT_PARTICLES, utime, parts.encode())

        if k % 100 == 99:
            st = ce.contactd_status_t()
            st.utime = utime
            st.received = k + 1
            st.accepted = k + 1
            st.num_reasons = 1
            st.reject_reason = ["stale"]
            st.rejected = [0]
            st.in_contact = res.in_contact
            st.link_index = res.link_index
            st.filter_active = 1 if cpf else 0
            st.num_particles = 60
            st.state = "running"
            write(contract.CONTACT_STATUS, utime, st.encode())
    log.close()
    return counts


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Paths of the synthetic logs: with truth, without, contact-free."""
    d = tmp_path_factory.mktemp("logs")
    out = {
        "truth": d / "case_link6.lcmlog",
        "notruth": d / "robot_link6.lcmlog",
        "free": d / "contact_free.lcmlog",
    }
    out["counts"] = write_synthetic_log(out["truth"])
    write_synthetic_log(out["notruth"], truth=False)
    write_synthetic_log(out["free"], contact=False)
    return out


# --------------------------------------------------------------------------
# logdata


def test_read_log_arrays(logs):
    data = logdata.read_log(logs["truth"])
    assert data.t0_utime == T0_US
    assert data.counts == logs["counts"]
    assert len(data.joint) == len(data.truth) == len(data.cpf) == N_SAMPLES
    assert data.joint.position.shape == (N_SAMPLES, N_JOINTS)
    assert data.residual.threshold.shape == (N_SAMPLES, N_JOINTS)
    assert data.joint.t[1] == pytest.approx(1e-3, abs=1e-12)
    assert np.all(data.joint.recv_utime - data.joint.utime == 150)
    assert data.cpf.num_modes == 2
    k = CPF_DETECT
    np.testing.assert_allclose(data.cpf.point_link[k], TRUE_POINT + CPF_OFFSET, atol=1e-15)
    np.testing.assert_allclose(data.cpf.mode_point_link[k, 1], TRUE_POINT, atol=1e-15)
    assert data.cpf.probability[k] == 0.7
    assert np.isnan(data.cpf.point_link[CPF_DETECT - 1]).all()
    assert data.link_names[TRUE_LINK] == "lwr_link_6"
    assert len(data.particles) == len(data.particles.point_link) > 0
    assert data.particles.point_link[0].shape == (60, 3)
    assert data.status.rejected["stale"].shape == (len(data.status),)
    assert logdata.read_log(logs["notruth"]).truth is None


def test_undecodable_event_names_event_and_channel(tmp_path):
    path = tmp_path / "bad_event.lcmlog"
    log = logdata.LogWriter(path)
    js = ce.joint_state_t()
    js.num_joints = 1
    js.position, js.velocity, js.torque = [0.0], [0.0], [0.0]
    log.write_event(0, contract.JOINT_STATE, js.encode())
    log.write_event(1, contract.CONTACT_CPF, js.encode())  # wrong type
    log.close()
    with pytest.raises(logdata.LogError) as err:
        logdata.read_log(path)
    text = str(err.value)
    assert str(path) in text and "event 1" in text
    assert contract.CONTACT_CPF in text and "contact_estimate_t" in text


# --------------------------------------------------------------------------
# evaluate


def _rows_by_method(out_dir):
    rows = json.loads((out_dir / "eval.json").read_text())["rows"]
    return {(r["scenario"], r["method"]): r for r in rows}


def test_eval_numbers_exact(logs, tmp_path, capsys):
    targets = tmp_path / "targets.json"
    targets.write_text(
        json.dumps(
            {
                "pinv": {"link": 6, "point_cm": 1.0, "force_pct": 5.0, "delay_ms": 10.0},
                "cpf": {"link": 6, "point_cm": 0.5, "force_pct": 5.0, "delay_ms": 10.0},
            }
        )
    )
    no_targets = tmp_path / "none.json"
    no_targets.write_text("{}")
    out = tmp_path / "eval"
    status = evaluate.main(
        [
            str(logs["truth"]),
            str(logs["free"]),
            "--out",
            str(out),
            "--window",
            *WINDOW,
            "--scenario",
            str(targets),
            "--scenario",
            str(no_targets),
            "-q",
        ]
    )
    assert status == 0
    printed = capsys.readouterr().out
    assert "case_link6" in printed and "contact_free" in printed
    rows = _rows_by_method(out)
    pinv, cpf = rows["case_link6", "pinv"], rows["case_link6", "cpf"]
    exact = dict(abs=1e-9)

    assert pinv["delay_ms"] == pytest.approx(PINV_DETECT - ONSET, **exact)
    assert cpf["delay_ms"] == pytest.approx(CPF_DETECT - ONSET, **exact)
    assert pinv["onset_s"] == pytest.approx(ONSET * 1e-3, **exact)
    assert pinv["window_samples"] == cpf["window_samples"] == 100
    assert pinv["true_link"] == pinv["link"] == cpf["link"] == TRUE_LINK

    assert pinv["point_cm"] == pytest.approx(1.0, **exact)
    assert pinv["missing_pct"] == pytest.approx(10.0, **exact)
    assert pinv["force_pct"] == pytest.approx(10.0, **exact)
    assert pinv["alt_point_cm"] == pytest.approx(1.0, **exact)
    assert pinv["p1"] == 1.0 and pinv["p2"] == 0.0

    assert cpf["point_cm"] == pytest.approx(0.5, **exact)
    assert cpf["missing_pct"] == pytest.approx(5.0, **exact)
    assert cpf["force_pct"] == pytest.approx(5.0, **exact)
    assert cpf["alt_point_cm"] == pytest.approx(0.0, **exact)
    assert cpf["alt_force_pct"] == pytest.approx(0.0, **exact)
    assert cpf["alt_missing_pct"] == pytest.approx(5.0, **exact)
    assert cpf["p1"] == pytest.approx(0.7, **exact)
    assert cpf["p2"] == pytest.approx(0.3, **exact)
    assert cpf["spread_cm"] == pytest.approx(0.2, **exact)

    assert pinv["residual_in_contact"] == N_SAMPLES - RES_DETECT
    assert pinv["false_alarms"] == cpf["false_alarms"] == 0
    # pinv: force 10 % > 5 %; cpf: all within bounds.
    assert pinv["verdict"] == "FAIL (force_pct)"
    assert cpf["verdict"] == "PASS"

    free = rows["contact_free", "cpf"]
    assert free["delay_ms"] is None and free["point_cm"] is None
    assert free["residual_in_contact"] == 3
    assert free["detections"] == free["false_alarms"] == 2
    assert rows["contact_free", "pinv"]["detections"] == 0

    md = (out / "eval.md").read_text()
    assert "| case_link6 | pinv |" in md and "FAIL" in md


def test_eval_scenario_targets_and_check(logs, tmp_path, scenario_dir):
    out = tmp_path / "eval"
    free = str(scenario_dir / "contact_free.yaml")
    args = [str(logs["free"]), "--out", str(out), "--window", *WINDOW, "--check", "-q"]
    assert evaluate.main(args + ["--scenario", free]) == 1  # the run raised detections
    rows = _rows_by_method(out)
    assert rows["contact_free", "cpf"]["verdict"].startswith("FAIL")
    # The targets come from the scenario, not the log's name: renamed, the
    # same verdict; without a scenario, none.
    renamed = tmp_path / "paper_link6_run.lcmlog"
    shutil.copyfile(logs["free"], renamed)
    args[0] = str(renamed)
    assert evaluate.main(args + ["--scenario", free]) == 1
    rows = _rows_by_method(out)
    assert rows["paper_link6_run", "cpf"]["verdict"].startswith("FAIL (detections")
    assert evaluate.main(args) == 0
    assert _rows_by_method(out)["paper_link6_run", "cpf"]["verdict"] == "-"


def test_eval_targets_errors(logs, tmp_path, scenario_dir, capsys):
    out = str(tmp_path / "eval")
    link6 = str(scenario_dir / "paper_link6.yaml")
    with pytest.raises(SystemExit):  # two scenarios for three logs
        evaluate.main([str(logs["free"])] * 3 + ["--out", out, "--scenario", link6] * 2)
    bad = tmp_path / "bad.yaml"
    bad.write_text("cpf: {point_mm: 1.0}\n")
    assert evaluate.main([str(logs["free"]), "--out", out, "--targets", str(bad), "-q"]) == 2
    assert "cpf.point_mm: unknown metric" in capsys.readouterr().err
    assert evaluate.load_targets(link6)["cpf"]["link"] == 6


def test_eval_metrics_on_arrays():
    """The pure functions work without a log (benchmark use)."""
    utime = np.arange(10) * 1000
    force = np.zeros((10, 3))
    force[4:] = [0.0, 0.0, 6.0]
    detected = np.arange(10) >= 6
    assert evaluate.detection_delay_ms(utime, force, utime, detected) == 2.0
    assert evaluate.detection_delay_ms(utime, np.zeros((10, 3)), utime, detected) is None
    truth = logdata.Estimates.from_arrays(
        utime, np.where(np.arange(10) >= 4, 3, 0), np.zeros((10, 3)), force, method=2
    )
    est = logdata.Estimates.from_arrays(
        utime,
        np.where(detected, 3, 0),
        np.tile([0.0, 0.02, 0.0], (10, 1)),
        force * 1.2,
        alt_link=np.full((10, 1), 3),
        alt_point_link=np.zeros((10, 1, 3)),
        alt_force_base=force[:, None],
        alt_probability=np.full((10, 1), 0.25),
    )
    m = evaluate.evaluate_method(truth, est, window=(0.004, 0.009))
    assert m["delay_ms"] == 2.0 and m["link"] == 3
    assert m["point_cm"] == pytest.approx(2.0)
    assert m["missing_pct"] == pytest.approx(100.0 * 2 / 6)
    assert m["force_pct"] == pytest.approx(20.0)
    assert m["alt_point_cm"] == 0.0 and m["alt_force_pct"] == 0.0
    assert m["p2"] == pytest.approx(0.25)


# --------------------------------------------------------------------------
# plot


@pytest.mark.parametrize("which", ["truth", "notruth"])
def test_plot_writes_figures(logs, tmp_path, which):
    out = tmp_path / which
    status = plot.main(
        [
            str(logs[which]),
            "--out",
            str(out),
            "--urdf",
            str(URDF),
            "--window",
            *WINDOW,
            "--dpi",
            "90",
            "-q",
        ]
    )
    assert status == 0
    for name in plot.FIGURES:
        png, pdf = out / f"{name}.png", out / f"{name}.pdf"
        assert png.stat().st_size > 5000, png
        assert pdf.stat().st_size > 1000, pdf


# --------------------------------------------------------------------------
# Unreadable logs: exit 2 with a message naming the file.


@pytest.fixture
def broken_logs(logs, tmp_path):
    data = logs["truth"].read_bytes()
    truncated = tmp_path / "truncated.lcmlog"
    truncated.write_bytes(data[: len(data) // 2 + 37])  # cut mid-event
    garbage = tmp_path / "garbage.lcmlog"
    garbage.write_bytes(np.random.default_rng(7).bytes(20000))
    return truncated, garbage


@pytest.mark.parametrize("tool", ["eval", "plot"])
def test_broken_logs_exit_2(broken_logs, tmp_path, capsys, tool):
    for path in broken_logs:
        args = [str(path), "--out", str(tmp_path / "out"), "-q"]
        main = evaluate.main if tool == "eval" else plot.main
        assert main(args) == 2
        err = capsys.readouterr().err
        assert str(path) in err, err
        assert "Traceback" not in err


def test_truncated_log_names_the_event(broken_logs):
    truncated, garbage = broken_logs
    with pytest.raises(logdata.LogError, match=r"truncated.*event \d+"):
        logdata.read_log(truncated)
    with pytest.raises(logdata.LogError, match="not an LCM log"):
        logdata.read_log(garbage)


# --------------------------------------------------------------------------
# record


def test_record_memq_rotation(tmp_path, capsys):
    """In-process over memq: every event kept, files rotated."""
    lc = lcm.LCM("memq://")
    base = tmp_path / "rot.lcmlog"
    rec = record.Recorder(
        lc, record.channel_regex([contract.JOINT_STATE, "X.*"]), base, rotate_bytes=20_000
    )
    payload = bytes(200)
    for _ in range(500):
        lc.publish(contract.JOINT_STATE, payload)
        lc.publish("XYZ", payload)
        lc.publish("OTHER", payload)  # not subscribed
    rec.run(duration=0.5)
    rec.close()
    files = sorted(tmp_path.glob("rot.*.lcmlog"))
    assert len(files) >= 10
    assert files[0].name == "rot.00000.lcmlog"
    seen = {}
    for f in files:
        for _, _, channel, _ in logdata.iter_events(f):
            seen[channel] = seen.get(channel, 0) + 1
    assert seen == {contract.JOINT_STATE: 500, "XYZ": 500}
    assert rec.counts == seen


_DRIVER = textwrap.dedent("""
    import json, os, signal, subprocess, sys, time
    import lcm
    from contact_tools import contract
    out, url, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
    rec = subprocess.Popen(
        [sys.executable, "-c",
         "import sys; from contact_tools import record; "
         "sys.exit(record.main(sys.argv[1:]))",
         "--lcm-url", url, "-o", out, "--channels", contract.JOINT_STATE,
         contract.CONTACT_RESIDUAL], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    line = rec.stderr.readline()          # "... recording ..." when ready
    assert "recording" in line, line
    lc = lcm.LCM(url)
    n = int(round(seconds * 1000))
    start = time.perf_counter()
    for k in range(n):
        wait = start + k * 1e-3 - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        lc.publish(contract.JOINT_STATE, k.to_bytes(8, "big") + bytes(300))
        lc.publish(contract.CONTACT_RESIDUAL, k.to_bytes(8, "big") + bytes(150))
        lc.publish("IGNORED", bytes(10))
    elapsed = time.perf_counter() - start
    time.sleep(0.3)
    rec.send_signal(signal.SIGTERM)
    stdout, stderr = rec.communicate(timeout=10)
    print(json.dumps({"published": n, "elapsed": elapsed,
                      "returncode": rec.returncode, "stdout": stdout,
                      "stderr": line + stderr}))
""")


@pytest.mark.net
def test_record_udpm_in_network_namespace(tmp_path):
    """10 s at 1 kHz on two channels over udpm in a private network
    namespace: the log holds every published event, in order."""
    setup = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"
    probe = subprocess.run(["unshare", "-n", "sh", "-c", setup], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.fail(
            "this test needs a private network namespace "
            "(unshare -n, as root) for udpm multicast: "
            + probe.stderr.strip()
            + " -- deselect with -m 'not net'"
        )
    driver = tmp_path / "driver.py"
    driver.write_text(_DRIVER)
    out = tmp_path / "net.lcmlog"
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(TOOLS), str(LCM_PY), os.environ.get("PYTHONPATH", "")]),
    )
    # 4 MB socket buffers: the kernel's default (~200 KB) overflows when a
    # loaded machine starves the recorder for a few tens of ms.
    url = contract.DEFAULT_LCM_URL_BIG_BUFFER
    cmd = f"{setup} && exec {sys.executable} {driver} {out} '{url}' 10"
    proc = subprocess.run(
        ["unshare", "-n", "sh", "-c", cmd], env=env, capture_output=True, text=True, timeout=40
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["returncode"] == 0, result["stderr"]
    n = result["published"]
    assert n == 10000
    seq = {contract.JOINT_STATE: [], contract.CONTACT_RESIDUAL: []}
    for _, _, channel, data in logdata.iter_events(out):
        seq[channel].append(int.from_bytes(data[:8], "big"))
    for channel, numbers in seq.items():
        assert numbers == list(range(n)), f"{channel}: {len(numbers)} of {n} recorded"
    # stopped by SIGTERM with status 0, counts printed
    assert contract.JOINT_STATE in result["stdout"] and str(n) in result["stdout"]


# --------------------------------------------------------------------------
# record on a full disk

_FULL_DRIVER = textwrap.dedent("""
    import json, shutil, signal, subprocess, sys, time
    import lcm
    from contact_tools import contract
    out, copy, url, seconds = sys.argv[1:5]
    rec = subprocess.Popen(
        [sys.executable, "-m", "contact_tools.record", "--lcm-url", url,
         "-o", out, "-q", "--channels", contract.JOINT_STATE,
         contract.CONTACT_RESIDUAL], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    line = rec.stderr.readline()
    assert "recording" in line, line
    lc = lcm.LCM(url)
    n = int(round(float(seconds) * 1000))
    start = time.perf_counter()
    for k in range(n):
        wait = start + k * 1e-3 - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        lc.publish(contract.JOINT_STATE, k.to_bytes(8, "big") + bytes(300))
        lc.publish(contract.CONTACT_RESIDUAL, k.to_bytes(8, "big") + bytes(150))
    time.sleep(0.3)
    if rec.poll() is None:
        rec.send_signal(signal.SIGTERM)
    stdout, stderr = rec.communicate(timeout=10)
    if copy != "-":
        shutil.copyfile(out, copy)
    print(json.dumps({"returncode": rec.returncode, "stdout": stdout,
                      "stderr": line + stderr}))
""")


@pytest.mark.net
@pytest.mark.parametrize("where", ["tmpfs", "dev_full"])
def test_record_full_disk(tmp_path, where):
    """contact-record into a 256 KiB tmpfs (private mount and network
    namespace) or /dev/full while a publisher sends at 1 kHz for 2 s: it
    says why on stderr, exits non-zero, and the file holds whole events,
    as many as it printed."""
    setup = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"
    small = tmp_path / "small"
    small.mkdir()
    mount = f"mount -t tmpfs -o size=256k tmpfs {small}"
    probe = subprocess.run(
        ["unshare", "-m", "-n", "sh", "-c", f"{mount} && {setup}"], capture_output=True, text=True
    )
    if probe.returncode != 0:
        pytest.fail(
            "this test needs private mount and network namespaces "
            "(unshare -m -n, as root): " + probe.stderr.strip() + " -- deselect with -m 'not net'"
        )
    driver = tmp_path / "driver.py"
    driver.write_text(_FULL_DRIVER)
    out = small / "full.lcmlog" if where == "tmpfs" else "/dev/full"
    copy = tmp_path / "copy.lcmlog" if where == "tmpfs" else "-"
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(TOOLS), str(LCM_PY), os.environ.get("PYTHONPATH", "")]),
    )
    url = contract.DEFAULT_LCM_URL_BIG_BUFFER
    cmd = f"{mount} && {setup} && exec {sys.executable} {driver} {out} {copy} '{url}' 2"
    proc = subprocess.run(
        ["unshare", "-m", "-n", "sh", "-c", cmd],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["returncode"] not in (0, None), result
    assert str(out) in result["stderr"], result["stderr"]
    assert "No space left" in result["stderr"], result["stderr"]
    assert "Traceback" not in result["stderr"], result["stderr"]
    totals = [
        line.split()[-1] for line in result["stdout"].splitlines() if line.startswith("total")
    ]
    assert len(totals) == 1, result["stdout"]
    printed = int(totals[0])
    if where == "dev_full":
        assert printed == 0
        return
    size = copy.stat().st_size
    assert 100_000 < size <= 256 * 1024
    counts = {}
    for _, _, channel, _ in logdata.iter_events(copy):  # no damage
        counts[channel] = counts.get(channel, 0) + 1
    assert sum(counts.values()) == printed
    for channel, count in counts.items():
        assert f"{channel}" in result["stdout"]
        assert any(
            line.split() == [channel, str(count)] for line in result["stdout"].splitlines()
        ), (channel, count, result["stdout"])
