"""The short Panda run of bench/robots.py (CI): example-robot-data's Panda as
published, through contact-config, the geared plant with the exact model,
contactd and contact-eval; the issue's targets on the last three links and
no detection in the contact-free run."""

import os
import pathlib

from bench_modules import load

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_panda_short_run(tmp_path):
    os.environ.setdefault("CONTACT_BUILD_DIR", str(ROOT / "build"))
    bench = load("robots", "bench_robots")
    (t,) = bench.main(["--quick", "--out", str(tmp_path)])
    assert t["robot"] == "panda" and t["joints"] == 7
    assert t["folded"] == 2 and t["dropped"] == 0 and t["triangles"] > 1000
    assert t["distal_n"] == 3
    assert t["distal_median_cm"] <= 0.1
    assert t["distal_p90_cm"] <= 0.5
    assert t["distal_right_link_pct"] == 100.0
    assert t["false_detections"] == 0
