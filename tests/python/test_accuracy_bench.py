"""bench/accuracy.py's honest share (vectorised) against the per-sample loop
it replaced, and run_all_summary's accuracy rows on known timings."""

import json
import math
import pathlib
import subprocess

import numpy as np
import pytest
from bench_modules import load

from contact_tools import logdata

accuracy = load("accuracy")
summary = load("run_all_summary")


def honest_share_loop(data):
    """The per-sample loop of bench/accuracy.py before it was vectorised."""
    truth, est = data.truth, data.cpf
    if truth is None or est is None or len(est) == 0:
        return float("nan")
    ev = accuracy.evaluate
    mask = ev.window_mask(truth.utime, data.t0_utime, accuracy.WINDOW) & (
        np.linalg.norm(truth.force_base, axis=1) >= 5.0
    )
    idx = ev.match_samples(truth.utime[mask], est.utime)
    ok = []
    for ti, ei in zip(np.nonzero(mask)[0], idx):
        if ei < 0:
            ok.append(False)
            continue
        good = False
        for m in range(est.num_modes):
            if est.mode_link[ei, m] != truth.link_index[ti] or est.mode_link[ei, m] == 0:
                continue
            dist = np.linalg.norm(est.mode_point_link[ei, m] - truth.point_link[ti])
            if dist <= max(0.02, 2.0 * est.mode_spread[ei, m]):
                good = True
        ok.append(good)
    return float(np.mean(ok)) if ok else float("nan")


def _case(seed, k=12000):
    """A LogData with a truth and a filter estimate (3 alternatives) whose
    points are 0-6 cm off, on the true link or not, some samples missing."""
    rng = np.random.default_rng(seed)
    utime = np.arange(k, dtype=np.int64) * 1000
    f = np.where((utime >= 1_000_000)[:, None], [[3.0, 4.0, 12.0 * rng.uniform(0.3, 1.0)]], 0.0)
    f[rng.random(k) < 0.1] *= 0.2  # below 5 N now and then
    p_true = rng.normal(0.0, 0.05, (k, 3))
    truth = logdata.Estimates.from_arrays(
        utime, np.full(k, 6), p_true, f, t0_utime=0, method=logdata.METHOD_GROUND_TRUTH
    )
    keep = rng.random(k) > 0.05  # estimates missing for some samples
    e_ut = utime[keep]
    m = keep.sum()
    link = rng.choice([0, 5, 6], size=m, p=[0.1, 0.3, 0.6])
    alt_link = rng.choice([0, 5, 6, 7], size=(m, 3))
    off = rng.normal(0.0, 0.02, (m, 3))
    alt_off = rng.normal(0.0, 0.02, (m, 3, 3))
    spread = rng.uniform(0.0, 0.02, m)
    spread[rng.random(m) < 0.05] = np.nan
    alt_spread = rng.uniform(0.0, 0.02, (m, 3))
    est = logdata.Estimates.from_arrays(
        e_ut,
        link,
        p_true[keep] + off,
        f[keep],
        spread=spread,
        alt_link=alt_link,
        alt_point_link=p_true[keep][:, None, :] + alt_off,
        alt_spread=alt_spread,
        t0_utime=0,
    )
    return logdata.LogData(
        path=pathlib.Path("x.lcmlog"), t0_utime=0, counts={}, link_names={}, truth=truth, cpf=est
    )


@pytest.mark.parametrize("seed", range(6))
def test_honest_share_is_the_loop(seed):
    data = _case(seed)
    got, ref = accuracy.honest_share(data), honest_share_loop(data)
    assert 0.2 < ref < 0.95  # neither all nor nothing: the comparison means something
    assert got == ref


def test_honest_share_without_window_samples():
    data = _case(0, k=500)  # ends before the window
    assert math.isnan(accuracy.honest_share(data)) and math.isnan(honest_share_loop(data))


def test_summary_accuracy_rows(tmp_path):
    (tmp_path / "accuracy_full_counts.json").write_text(
        json.dumps({"replays": 311, "simulations": 183, "by_substeps": {"1": 180, "4": 3}})
    )

    def cases(sim1, sim4, replay, score):
        out = [dict(sim_s=sim1, substeps_per_sample=1, replay_s=replay, score_s=score)] * 14
        out += [dict(sim_s=sim4, substeps_per_sample=4, replay_s=replay, score_s=score)] * 3
        return out + [dict(sim_s=0.0, substeps_per_sample=1, replay_s=replay, score_s=score)]

    for who, c, wall in (
        ("fast", cases(0.5, 1.0, 0.7, 0.2), 25.0),
        ("python", cases(2.0, 6.0, 0.7, 1.7), 80.0),
    ):
        (tmp_path / f"accuracy_{who}.json").write_text(
            json.dumps({"timing": {"wall_s": wall, "cases": c}})
        )
    ac = summary.accuracy(tmp_path)
    fast, py = ac["fast"], ac["python"]
    assert fast["projected_full_s"] == pytest.approx(180 * 0.5 + 3 * 1.0 + 311 * 0.9)
    assert py["projected_full_s"] == pytest.approx(180 * 2.0 + 3 * 6.0 + 311 * 2.4)
    # The cached simulation (sim_s 0) is not a simulation's time.
    assert fast["per_case_s"]["sim_s"] == pytest.approx((14 * 0.5 + 3 * 1.0) / 17)
    assert fast["per_case_s"]["score_s"] == pytest.approx(0.2)
    assert py["per_case_s"]["replay_s"] == pytest.approx(0.7)


def test_probe_points_in_one_process_are_the_single_probes():
    """surface_probe --batch gives, per (link, seed), the point of its own
    `surface_probe URDF LINK 1 SEED` run (the random cases unchanged)."""
    assert accuracy.PROBE.is_file(), f"{accuracy.PROBE} not built"
    probes = [("lwr_link_%d" % (2 + k % 6), 11000 + 37 * k) for k in range(12)]
    got = accuracy.probe_points(probes)
    assert got == [accuracy.surface_points(link, 1, seed)[0] for link, seed in probes]
    assert len({tuple(p) for p in got}) == len(probes)  # distinct points
    with pytest.raises(subprocess.CalledProcessError) as err:
        accuracy.probe_points([("no_such_link", 1)])
    assert "no moving link 'no_such_link'" in err.value.stderr


def test_random_cases_the_same_on_both_paths():
    """--reference-paths (a probe process per point) draws the same cases."""
    fast = accuracy.random_cases(["lwr_link_4", "lwr_link_2"], 4, 11)
    accuracy.PLANT["reference_paths"] = True
    try:
        ref = accuracy.random_cases(["lwr_link_4", "lwr_link_2"], 4, 11)
    finally:
        accuracy.PLANT["reference_paths"] = False
    assert fast == ref and len(fast) == 4
    assert len({tuple(d["force"]["point"]) for _, d in fast}) == 4


def test_summary_replay_loop_and_start_up(tmp_path):
    (tmp_path / "replay_input.json").write_text(json.dumps({"samples": 8000, "data_s": 8.0}))
    (tmp_path / "replay_check.json").write_text(json.dumps({"filter_estimates": 100}))
    (tmp_path / "replay.txt").write_text(
        "new 1 0.40 0.30\nbaseline 1 0.60 0.48\nnew 2 0.44 0.32\nbaseline 2 0.58 0.46\n"
        "new 3 0.42 0.34\nbaseline 3 0.62 0.50\n"
    )
    rp = summary.replay(tmp_path)
    new, base = rp["new"], rp["baseline"]
    assert new["samples_per_s"] == pytest.approx(8000 / 0.42)
    assert new["loop_samples_per_s"] == pytest.approx(8000 / 0.32)
    assert base["loop_samples_per_s"] == pytest.approx(8000 / 0.48)
    assert new["startup_median_s"] == pytest.approx(0.10)
    assert base["startup_median_s"] == pytest.approx(0.12)
    # Per pair of adjacent runs: 0.60 / 0.40, 0.58 / 0.44, 0.62 / 0.42.
    assert rp["pairs"]["ratios"] == pytest.approx([1.5, 0.58 / 0.44, 0.62 / 0.42])
    assert rp["pairs"]["median"] == pytest.approx(0.62 / 0.42)
    assert rp["pairs"]["loop_median"] == pytest.approx(0.50 / 0.34)  # of 1.6, 1.44, 1.47
    # A run of a build that printed no loop time (the older lines): no loop figures.
    (tmp_path / "replay.txt").write_text("new 1 0.40\nbaseline 1 0.60\n")
    rp = summary.replay(tmp_path)
    assert "loop_samples_per_s" not in rp["new"] and rp["new"]["median_s"] == pytest.approx(0.40)


def stats_row(label, n, p50, p90, p99, p999, mx, mean):
    """A line as bench_daemon's printStats writes it."""
    return (
        f"  {label:<34} n={n:6d}  p50 {p50:7.1f}  p90 {p90:7.1f}  p99 {p99:7.1f}"
        f"  p99.9 {p999:7.1f}  max {mx:8.1f}  mean {mean:7.1f} us\n"
    )


def run_note(k, steal):
    return (
        f"    run {k}: steal {steal:.2f} %, fixed work p50 18.4 p99 20.7 us; cycles slowed"
        " >= 5 us over their least 1.13 % (565 per s of filter time)\n"
    )


def daemon_1a(p2, s2):
    """bench_daemon's sections 1 and 1a over three runs; run 2's p99 and steal given."""
    return (
        "1. per-cycle compute, Pipeline::onJointState (decode, checks, estimator, encode):\n"
        + stats_row("contact-free", 5001, 0.8, 0.8, 0.9, 1.3, 50.0, 0.8)
        + stats_row("filter running", 2482, 19.0, 23.5, 42.7, 68.2, 456.6, 20.0)
        + stats_row("baseline: fixed work, same loop", 2482, 18.4, 18.5, 20.7, 61.8, 88.3, 18.6)
        + "  steal over the run: 0.00 % of CPU time (/proc/stat; -1: unknown)\n\n"
        + "1a. the same cycles in 3 runs (run 1 is the one above), each followed by a scan\n"
        + stats_row("filter running, run 1 of 3", 2482, 19.0, 23.5, 42.7, 68.2, 456.6, 20.0)
        + run_note(1, 0.0)
        + stats_row("filter running, run 2 of 3", 2482, 19.5, 24.7, p2, 67.0, 488.8, 20.5)
        + run_note(2, s2)
        + stats_row("filter running, run 3 of 3", 2482, 21.0, 26.6, 36.5, 112.8, 491.5, 22.0)
        + run_note(3, 0.0)
        + "  filter p99, median of the 3 runs: 39.0 us (runs 36.5-42.7)\n"
        + stats_row("the work's own: least of the runs", 2482, 18.5, 22.7, 29.4, 43.1, 456.6, 19.2)
        + "  machine: 631 stops per s (473 of 5 us or more), p50 20.5 p90 39.6 p99 59.6"
        " max 156.7 us, 1.35 % of the time (5.0 s scanned)\n"
    )


def filter_p99_verdict(tmp_path, p2, s2):
    (tmp_path / "daemon.txt").write_text(daemon_1a(p2, s2))
    summary.main([str(tmp_path)])
    rows = json.loads((tmp_path / "summary.json").read_text())["rows"]
    return next(r["verdict"] for r in rows if r["figure"] == "filter cycle p99 (us)")


def test_summary_daemon_runs_the_median_p99_is_judged(tmp_path):
    (tmp_path / "daemon.txt").write_text(daemon_1a(39.0, 0.0))
    dm = summary.daemon(tmp_path)
    assert [r["p99"] for r in dm["runs"]] == [42.7, 39.0, 36.5]
    assert [r["steal_pct"] for r in dm["runs"]] == [0.0, 0.0, 0.0]
    assert dm["own"]["p99"] == 29.4 and dm["own"]["p50"] == 18.5
    assert (
        dm["stops"]["per_s"] == 631
        and dm["stops"]["p50"] == 20.5
        and dm["stops"]["share_pct"] == 1.35
    )
    # Run 1 alone (42.7) would fail; the median of the three (39.0) passes,
    # 40.5 fails it, and so does a run whose steal reaches 1 % (the ratio
    # rule then: 42.7 x 18.4 / 20.7 = 38.0 <= 40 passes, so the steal case
    # is told by the median row).
    assert filter_p99_verdict(tmp_path, 39.0, 0.0) == "PASS"
    assert filter_p99_verdict(tmp_path, 40.5, 0.0) == "FAIL"
    rows = json.loads((tmp_path / "summary.json").read_text())["rows"]
    median_row = next(r for r in rows if r["figure"].startswith("  filter p99, median of 3 runs"))
    assert median_row["value"] == "40.5" and median_row["verdict"] == "FAIL"
    filter_p99_verdict(tmp_path, 39.0, 1.2)
    rows = json.loads((tmp_path / "summary.json").read_text())["rows"]
    median_row = next(r for r in rows if r["figure"].startswith("  filter p99, median of 3 runs"))
    assert median_row["verdict"] == "FAIL" and median_row["steal %"] == "1.20"
