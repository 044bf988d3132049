"""bench/contacts.py's press cases (issue 9): the issue's 50 pushes of the 1 cm
fingertip on links 2-7, each at a point of its own, and the points a push
gets when its first one cannot be held, which no two cases may share (until
stop 30 every case redrawn on the same link at the same onset got the same
point)."""

import collections

import bench_modules
import numpy as np
import pytest

contacts = bench_modules.load("contacts", "contacts_bench")


@pytest.fixture(scope="module")
def presses():
    if not contacts.PROBE.exists():
        pytest.fail(f"{contacts.PROBE} is missing: build the project first")
    return [c for c in contacts.cases(False) if c[1] in ("press_r10", "press_l23")]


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


def test_another_draw_shares_no_seed_and_no_point_with_draw_0(presses):
    """--draw 1: the same families and counts, no plant seed, point or
    redrawn point of draw 0 (the pushes no estimator choice was tuned on)."""
    every0 = contacts.cases(False)
    every1 = contacts.cases(False, 1)
    assert [(n, f) for n, f, _, _ in every1] == [(n, f) for n, f, _, _ in every0]
    noise0 = {d["seed"] for _, _, d, _ in every0}
    noise1 = {d["seed"] for _, _, d, _ in every1}
    assert not noise0 & noise1

    def drawn(every):
        # The points of the drawn pushes (the paper's two and the slides on
        # links 4-5 are fixed points in every draw).
        return {
            tuple(np.round(p["point"], 9))
            for name, _, d, _ in every
            if not name.startswith(("press_paper", "slide_"))
            for p in d["pushes"]
        }

    assert len(drawn(every1)) == len(drawn(every0))
    assert not drawn(every0) & drawn(every1)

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

    assert not redraws(every0) & redraws(every1)
    presses1 = [c for c in every1 if c[1] in ("press_r10", "press_l23")]
    assert len(presses1) == len(presses) == 50
    for _, _, d, _spec in presses1:
        (p,) = d["pushes"]
        assert 20.0 <= p["magnitude"] <= 35.0
        assert 10.0 <= abs(p["direction"]["tilt_deg"]) <= 35.0
