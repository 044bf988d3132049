"""contactd live over udpm in a private network namespace: a stream that
stalls for 150 ms every 500 ms (a loaded publisher) keeps its status on the
sample clock: no status says "waiting" once samples are accepted (before the
fix, the wall-clock fallback fired on every delay over the status period),
and a real silence of 1 s gives "waiting" statuses at the status rate."""

import json
import os
import pathlib
import subprocess
import sys

import pytest

from contact_tools import contract

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR", ROOT / "build"))
LCM_PY = pathlib.Path(os.environ.get("CONTACT_LCM_PY", BUILD / "lcm_py"))

_DRIVER = r"""
import json, subprocess, sys, threading, time
import lcm
from contact_tools import contract, logdata
contactd, config, log, url = sys.argv[1:5]
statuses = []
def on_status(channel, data):
    msg = contract.decode_any(data, ("contactd_status_v2_t", "contactd_status_t"))
    statuses.append((time.monotonic(), msg.state, msg.accepted))
lc = lcm.LCM(url)
lc.subscribe(contract.CONTACT_STATUS, on_status)
stop = False
def spin():
    while not stop:
        lc.handle_timeout(20)
threading.Thread(target=spin, daemon=True).start()
d = subprocess.Popen([contactd, "--config", config, "--lcm-url", url],
                     stderr=subprocess.PIPE, text=True)
deadline = time.monotonic() + 30
while not any(s[1] == "waiting" for s in statuses):
    assert time.monotonic() < deadline, "contactd did not start"
    time.sleep(0.05)
events = [(ts, d_) for ts, ch, d_ in logdata.read_events(log) if ch == contract.JOINT_STATE]
pub = lcm.LCM(url)
t0 = time.monotonic()
first_sent = None
for k, (ts, data) in enumerate(events):
    # 1 kHz, with a 150 ms stall every 500 samples
    target = t0 + k * 1e-3 + 0.15 * (k // 500)
    while time.monotonic() < target:
        time.sleep(max(0.0, min(0.001, target - time.monotonic())))
    pub.publish(contract.JOINT_STATE, data)
    if first_sent is None:
        first_sent = time.monotonic()
last_sent = time.monotonic()
time.sleep(1.0)   # a real silence
d.send_signal(2)
err = d.communicate(timeout=30)[1]
stop = True
during = [s for s in statuses if first_sent + 0.1 < s[0] <= last_sent]
after = [s for s in statuses if last_sent + 0.3 < s[0] <= last_sent + 1.0]
print(json.dumps({"returncode": d.returncode, "stderr": err,
                  "during": [s[1] for s in during], "after": [s[1] for s in after],
                  "sent": len(events)}))
"""


@pytest.mark.net
def test_stalls_do_not_say_waiting_and_silence_does(tmp_path):
    setup = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"
    probe = subprocess.run(["unshare", "-n", "sh", "-c", setup], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.fail(
            "this test needs a private network namespace (unshare -n, "
            "as root): " + probe.stderr.strip()
        )
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join(
            [str(ROOT / "tools"), str(LCM_PY), os.environ.get("PYTHONPATH", "")]
        ),
    )
    log = tmp_path / "free.lcmlog"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "contact_tools.sim",
            str(ROOT / "config" / "scenarios" / "contact_free.yaml"),
            "-o",
            str(log),
            "--duration",
            "3",
            "--quiet",
        ],
        check=True,
        env=env,
        timeout=300,
    )
    driver = tmp_path / "driver.py"
    driver.write_text(_DRIVER)
    url = contract.DEFAULT_LCM_URL_BIG_BUFFER
    cmd = (
        f"{setup} && exec {sys.executable} {driver} {BUILD / 'daemon' / 'contactd'} "
        f"{ROOT / 'config' / 'lwr4plus.yaml'} {log} '{url}'"
    )
    proc = subprocess.run(
        ["unshare", "-n", "sh", "-c", cmd], env=env, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["returncode"] == 0, result["stderr"]
    during, after = result["during"], result["after"]
    # 3 s of samples (+ 5 stalls) at 5 Hz: about 18 statuses, none "waiting".
    assert len(during) >= 12, during
    assert "waiting" not in during, during
    # The silence: "waiting" at the status rate (0.7 s at 5 Hz: 3 or 4).
    assert 2 <= after.count("waiting") <= 5, after
