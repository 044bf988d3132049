#!/usr/bin/env python3
"""contact-record at 1 kHz for 60 s over udpm inside a private network
namespace: published against recorded counts per channel (the same driver as
the 10 s test in tests/python/test_tools.py).

  .venv/bin/python bench/record_bench.py [--seconds 60]
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tools"), str(ROOT / "tests" / "python")]
from test_tools import _DRIVER  # noqa: E402  (the test's publisher and recorder driver)

from contact_tools import contract, logdata  # noqa: E402

SETUP = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seconds", type=float, default=60.0)
    args = ap.parse_args(argv)
    lcm_py = os.environ.get("CONTACT_LCM_PY", str(ROOT / "build" / "lcm_py"))
    with tempfile.TemporaryDirectory() as tmp:
        driver = pathlib.Path(tmp) / "driver.py"
        driver.write_text(_DRIVER)
        out = pathlib.Path(tmp) / "bench.lcmlog"
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "tools"), lcm_py]))
        url = contract.DEFAULT_LCM_URL_BIG_BUFFER
        cmd = "%s && exec %s %s %s '%s' %g" % (
            SETUP,
            sys.executable,
            driver,
            out,
            url,
            args.seconds,
        )
        proc = subprocess.run(
            ["unshare", "-n", "sh", "-c", cmd],
            env=env,
            capture_output=True,
            text=True,
            timeout=args.seconds + 60,
        )
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return 1
        result = json.loads(proc.stdout.strip().splitlines()[-1])
        counts = {}
        for _, _, channel, _ in logdata.iter_events(out):
            counts[channel] = counts.get(channel, 0) + 1
    n = result["published"]
    print(
        "published %d per channel in %.2f s (%.0f Hz)"
        % (n, result["elapsed"], n / result["elapsed"])
    )
    for ch in (contract.JOINT_STATE, contract.CONTACT_RESIDUAL):
        print("  %-17s recorded %d, lost %d" % (ch, counts.get(ch, 0), n - counts.get(ch, 0)))
    return (
        0
        if all(counts.get(ch, 0) == n for ch in (contract.JOINT_STATE, contract.CONTACT_RESIDUAL))
        else 1
    )


if __name__ == "__main__":
    sys.exit(main())
