"""bench/contacts.py's press cases (issue 9): the issue's 50 pushes of the 1 cm
fingertip on links 2-7, each at a point of its own, and the points a push
gets when its first one cannot be held, which no two cases may share (until
stop 30 every case redrawn on the same link at the same onset got the same
point)."""

import collections
import functools
import json

import bench_modules
import numpy as np
import pytest

contacts = bench_modules.load("contacts", "contacts_bench")


@functools.cache
def _cases(draw):
    """contacts.cases(False, draw), made once per draw (about 10 s each)."""
    return contacts.cases(False, draw)


@pytest.fixture(scope="module")
def presses():
    if not contacts.PROBE.exists():
        pytest.fail(f"{contacts.PROBE} is missing: build the project first")
    return [c for c in _cases(0) if c[1] in ("press_r10", "press_l23")]


def test_the_issues_fifty_pushes(presses):
    links = collections.Counter((family, d["pushes"][0]["link"]) for _, family, d, _ in presses)
    assert sum(n for (f, _), n in links.items() if f == "press_r10") == 34
    assert sum(n for (f, _), n in links.items() if f == "press_l23") == 16
    # Links 4-7 in turn, links 2-3 in turn.
    assert [links[("press_r10", f"lwr_link_{k}")] for k in (4, 5, 6, 7)] == [9, 9, 8, 8]
    assert [links[("press_l23", f"lwr_link_{k}")] for k in (2, 3)] == [8, 8]
    for _, _, d, spec in presses:
        (p,) = d["pushes"]
        assert d["probe"]["radius"] == pytest.approx(0.01)
        assert 20.0 <= p["magnitude"] <= 35.0
        assert 10.0 <= abs(p["direction"]["tilt_deg"]) <= 35.0
        assert spec["span"] == (9.3, 9.8)
    points = {tuple(np.round(d["pushes"][0]["point"], 9)) for _, _, d, _ in presses}
    assert len(points) == 50


def test_no_two_cases_share_a_redrawn_point(presses):
    own = {}
    for name, _, d, spec in presses:
        (p,) = d["pushes"]
        seeds = {
            (p["link"], contacts.redraw_point_seed(spec.get("redraw_seed"), r, p["onset"]))
            for r in range(1, 6)
        }
        assert spec.get("redraw_seed") is not None, name
        for s in seeds:
            assert s not in own, f"{name} and {own[s]} share the redrawn point {s}"
            own[s] = name
    assert len(own) == 5 * 50
    # Nor a point the other families redraw (77000 + 1000 r + 10 onset).
    assert not {s for _, s in own} & set(range(77000, 83000))
    # A seed of its own is also no first point's seed (9000 + k, 9500 + k).
    assert min(s for _, s in own) > 9600


@pytest.mark.parametrize("a,b", [(0, 1), (0, 2), (1, 2)])
def test_two_draws_share_no_seed_and_no_point(presses, a, b):
    """--draw 1 and 2: the same families and counts, no plant seed, point or
    redrawn point of draw 0 (the pushes no estimator choice was tuned on)
    nor of each other."""
    every_a = _cases(a)
    every_b = _cases(b)
    assert [(n, f) for n, f, _, _ in every_b] == [(n, f) for n, f, _, _ in every_a]
    noise_a = {d["seed"] for _, _, d, _ in every_a}
    noise_b = {d["seed"] for _, _, d, _ in every_b}
    assert not noise_a & noise_b

    def drawn(every):
        # The points of the drawn pushes (the paper's two and the slides on
        # links 4-5 are fixed points in every draw).
        return {
            tuple(np.round(p["point"], 9))
            for name, _, d, _ in every
            if not name.startswith(("press_paper", "slide_"))
            for p in d["pushes"]
        }

    assert len(drawn(every_b)) == len(drawn(every_a))
    assert not drawn(every_a) & drawn(every_b)

    def redraws(every):
        out = set()
        for _, _, d, spec in every:
            for p in d["pushes"]:
                for r in range(1, 6):
                    s = contacts.redraw_point_seed(
                        spec.get("redraw_seed"), r, p["onset"], spec.get("redraw_offset", 0)
                    )
                    out.add((p["link"], s))
        return out

    assert not redraws(every_a) & redraws(every_b)
    presses_b = [c for c in every_b if c[1] in ("press_r10", "press_l23")]
    assert len(presses_b) == len(presses) == 50
    for _, _, d, _spec in presses_b:
        (p,) = d["pushes"]
        assert 20.0 <= p["magnitude"] <= 35.0
        assert 10.0 <= abs(p["direction"]["tilt_deg"]) <= 35.0


def _result(family, name, err_cm):
    n = len(err_cm)
    return {
        "name": name,
        "family": family,
        "surface": {"over": 0, "max_mm": 0.03},
        "unanswered": 0,
        "err": [e / 100.0 for e in err_cm],
        "ferr": [0.01] * n,
        "right": [True] * n,
        "alt": [e / 100.0 for e in err_cm],
        "within": [True] * n,
    }


def test_draws_pooled_over_their_cases(tmp_path, capsys):
    """--draws 0 1: each draw's table over its own cases, then one over both
    draws' cases together (not the median of the two medians)."""
    errs = {
        0: {"press_r10_0": [0.1, 0.2, 0.3], "press_r10_1": [0.4]},
        1: {"press_r10_0": [5.0, 6.0]},
    }
    for k, per_case in errs.items():
        d = tmp_path / (f"draw-{k}" if k else "") / "results-t"
        d.mkdir(parents=True)
        for name, e in per_case.items():
            (d / f"{name}.json").write_text(json.dumps(_result("press_r10", name, e)))
    rc = contacts.main(
        [
            "--draws",
            "0",
            "1",
            "--report-only",
            "--quick",
            "--families",
            "press_r10",
            "--tag",
            "t",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    table0 = json.loads((tmp_path / "contacts-t.json").read_text())["press_r10"]
    table1 = json.loads((tmp_path / "draw-1" / "contacts-t.json").read_text())["press_r10"]
    pooled = json.loads((tmp_path / "pooled-0-1" / "contacts-t.json").read_text())["press_r10"]
    assert table0["cases"] == 2 and table1["cases"] == 1 and pooled["cases"] == 3
    assert table0["median_cm"] == pytest.approx(0.25)
    assert table1["median_cm"] == pytest.approx(5.5)
    # The six samples' median (0.3 and 0.4), not (0.25 + 5.5) / 2.
    assert pooled["median_cm"] == pytest.approx(0.35)
    # Per link of the push: case 0 of both draws on one link, case 1 on the next.
    links = {n: d["pushes"][0]["link"] for n, f, d, _ in contacts.cases(True) if f == "press_r10"}
    assert links["press_r10_0"] != links["press_r10_1"]
    by_link = pooled["by_link"]
    assert by_link[links["press_r10_0"]]["median_cm"] == pytest.approx(0.3)
    assert by_link[links["press_r10_1"]]["median_cm"] == pytest.approx(0.4)
    out = capsys.readouterr().out
    assert "draws 0 1 pooled (3 cases)" in out
    assert "per link" in out
