"""bench/latency_summary.py: percentiles, steal and targets from the block files."""

import pytest
from bench_modules import load

latency_summary = load("latency_summary")


def _stat(steal, total):
    # user nice system idle iowait irq softirq steal guest guest_nice; total = first 8
    user = total - steal - 100
    return f"cpu {user} 0 0 100 0 0 0 {steal} 7 7\n"


def _write(d, who, b, latencies, steal0, total0, steal1, total1):
    (d / f"{who}-{b}.lat").write_text("".join(f"{k} {us}\n" for k, us in enumerate(latencies)))
    (d / f"{who}-{b}.stat0").write_text(_stat(steal0, total0))
    (d / f"{who}-{b}.stat1").write_text(_stat(steal1, total1))


def test_summary_pools_blocks_and_judges_targets(tmp_path):
    # contactd: 1..100 us and one lost sample over two blocks; echo: 0.5..50 us.
    _write(tmp_path, "contactd", 0, list(range(1, 51)) + [-1], 0, 1000, 10, 2000)
    _write(tmp_path, "contactd", 1, list(range(51, 101)), 10, 2000, 10, 3000)
    _write(tmp_path, "echo", 0, [0.5 * k for k in range(1, 101)], 0, 1000, 30, 2000)
    _write(tmp_path, "echo", 1, [], 0, 1000, 0, 1000)
    r = latency_summary.summarise(tmp_path, 2)
    c, e = r["contactd"], r["echo"]
    assert c["p50"] == 50 and c["p99"] == 99 and c["max"] == 100
    assert c["sent"] == 101 and c["lost"] == 1
    assert c["steal_pct"] == pytest.approx(100.0 * 10 / 2000)
    assert e["p50"] == 25 and e["steal_pct"] == pytest.approx(3.0)
    assert r["ratio"]["p50"] == pytest.approx(2.0)
    assert r["targets"]["p99"]["bound_us"] == pytest.approx(1.5 * 49.5 + 200)
    assert r["targets"]["p99"]["pass"] and r["targets"]["p50"]["pass"]
    assert not r["targets"]["lost"]["pass"]  # one lost message fails the target


def test_summary_refuses_damaged_files(tmp_path):
    _write(tmp_path, "contactd", 0, [1, 2], 0, 10, 0, 20)
    _write(tmp_path, "echo", 0, [1, 2], 0, 10, 0, 20)
    (tmp_path / "echo-0.lat").write_text("0 1.0\n1\n")
    with pytest.raises(ValueError, match="echo-0.lat:2"):
        latency_summary.summarise(tmp_path, 1)
    (tmp_path / "echo-0.lat").write_text("0 1.0\n")
    (tmp_path / "echo-0.stat1").write_text("intr 1 2 3\n")
    with pytest.raises(ValueError, match="not a /proc/stat cpu line"):
        latency_summary.summarise(tmp_path, 1)


def test_summary_adds_the_detection_and_the_filter_starts(tmp_path):
    for b in range(2):
        _write(tmp_path, "contactd", b, [100.0] * 10, 0, 1000, 0, 2000)
        _write(tmp_path, "echo", b, [50.0] * 10, 0, 1000, 0, 2000)
    # Without .det files (an older run, or the echo): no detection row.
    assert "detection" not in latency_summary.summarise(tmp_path, 2)
    (tmp_path / "contactd-0.det").write_text("".join(f"{k} {k + 1}.0\n" for k in range(10)))
    (tmp_path / "contactd-1.det").write_text("0 -1\n1 20.0\n")
    (tmp_path / "contactd-0.stdout").write_text(
        "  first estimate with a contact (sample 2000): detection 12.5 us, estimate 480.0 us\n"
    )
    (tmp_path / "contactd-1.stdout").write_text("no start in this block\n")
    d = latency_summary.summarise(tmp_path, 2)["detection"]
    # 1..10 and 20 us pooled, one lost: p50 at rank 6 of 11.
    assert d["p50"] == 6.0 and d["max"] == 20.0 and d["lost"] == 1
    assert d["starts"] == [{"detection_us": 12.5, "estimate_us": 480.0}]
    assert d["start_estimate_us"] == {"median": 480.0, "min": 480.0, "max": 480.0}
    # One block without its .det file: no pooled detection (not a partial one).
    (tmp_path / "contactd-1.det").unlink()
    assert "detection" not in latency_summary.summarise(tmp_path, 2)
