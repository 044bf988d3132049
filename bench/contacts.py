#!/usr/bin/env python3
"""Contact families on the MuJoCo plant (issue 9): today's estimator, with the
issue's targets, PASS/FAIL.

Every case goes the product's way: contact-sim's MuJoCo engine (a probe
touches the arm, config/scenarios/mujoco_press_link6.yaml is the base: 1 cm
sphere, 300 N/m across, friction 1.0) writes a log, `contactd --replay`
estimates with the shipped config/lwr4plus.yaml, and the per-sample errors
of the published estimate (CONTACT_CPF contacts[0]) against the MuJoCo truth
are summarised per family:

  press    press and hold, random points, 20-35 N tilted 10-35 deg, paper
           trajectory; last 0.5 s of full force: fingertip radius 2 mm and
           2 cm at 8 points of links 4-7, 1 cm at 50 points of links 2-7
           (the issue's 50 pushes: 34 on links 4-7, press_r10, the first 8
           at the other radii's points, and 16 on links 2-3, press_l23,
           truth within max(2 cm, 2 x spread) of a reported mode)
  slide    links 4-7 along the link at 1, 2, 5 cm/s (links 6 and 7: at most
           6 and 3 cm of path); over the slide after its first 0.5 s
  varying  10-40 N at 0.2 and 1 Hz, links 4-7; over the plateau after 1 s
  taps     four taps per run, 50-200 ms, 20-60 N, rising in 20 ms
  make     make and break: four pushes on links 4-7, each 1.5 s, 1 s apart
  fast     links 4-7 while every joint moves at up to 1 rad/s (the hand
           follows the point), and a contact-free run of the same motion

A case whose MuJoCo contact points lie more than 0.5 mm from the STL surface
is left out and counted. Point errors are link-frame distances where the
published link is right; "right link" counts every evaluated sample. In
taps and make, a push whose fingertip touched a second link (the truth's link
changes during it, at a point next to a joint's crease) is counted apart
(two_link): right_link_pct is over the others, right_link_all_pct over all.

  python3 bench/contacts.py [--quick] [--jobs N] [--families press slide ...]
                            [--set cpf.KEY=VALUE ...] [--config YAML]

The simulated logs are kept in OUT/sim (about 250 MB for the full set) and
reused while a case's scenario is unchanged, so a second run with another
estimator configuration (--set, --config) only replays: that is how each of
the filter's options is measured on and off. Per case the point error over
time (from the push's onset) is kept for the figures (bench/contacts_plot.py).

--draw K (K > 0) measures another draw of the same families, in OUT/draw-K:
every seed (the plant's noise, the points, magnitudes and tilts, the redrawn
points) moved by K x 100000. Draw 0 is the set every stop has measured and
the estimator's choices were made on; another draw tells whether they hold
on pushes nobody looked at. --draws K1 K2 ... runs several draws (each in
its own directory, as --draw K) and prints, after each draw's table, one
table over all their cases pooled (OUT/pooled-K1-K2-.../contacts.{md,json}):
with 4-16 cases a family one push decides a draw's verdict, the pooled one
is over every draw's pushes.

Writes OUT/contacts.{md,json}; needs the build (build/daemon/contactd,
build/tests/surface_probe or $CONTACT_BUILD_DIR) and mujoco (requirements).
"""

import argparse
import hashlib
import json
import multiprocessing
import os
import pathlib
import subprocess
import sys
import time
import types

import numpy as np
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
from contact_tools import logdata  # noqa: E402
from contact_tools import scenario as scn  # noqa: E402
from contact_tools import sim as simmod  # noqa: E402
from contact_tools.plant_mujoco import SURFACE_TOLERANCE  # noqa: E402

BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR", ROOT / "build"))
CONTACTD = BUILD / "daemon" / "contactd"
PROBE = BUILD / "tests" / "surface_probe"
URDF = ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"
CONFIG = ROOT / "config" / "lwr4plus.yaml"
SCENARIOS = ROOT / "config" / "scenarios"
DISTAL = ["lwr_link_4", "lwr_link_5", "lwr_link_6", "lwr_link_7"]
PROXIMAL = ["lwr_link_2", "lwr_link_3"]

#: The issue's targets: family -> metric -> (bound, "<=" or ">=").
TARGETS = {
    "press_r10": {"median_cm": (0.15, "<="), "p90_cm": (0.5, "<="), "force_pct": (2.0, "<=")},
    "press_paper6": {"median_cm": (0.3, "<=")},
    "press_paper3": {"alt_cm": (1.0, "<=")},
    "press_l23": {"within_pct": (90.0, ">=")},
    "slide_1cm/s": {"median_cm": (0.5, "<=")},
    "slide_2cm/s": {"median_cm": (1.0, "<=")},
    "slide_5cm/s": {"median_cm": (2.0, "<=")},
    "varying": {"median_cm": (0.3, "<="), "force_pct": (5.0, "<=")},
    "taps": {"delay_ms": (15.0, "<="), "right_link_pct": (90.0, ">="), "peak_cm": (2.0, "<=")},
    "make": {"right_link_pct": (95.0, ">="), "release_ms": (100.0, "<="), "old_mode": (0, "<=")},
    "fast": {"median_cm": (0.5, "<=")},
    "fast_contact_free": {"false_detections": (0, "<=")},
}


SCORING = 2  # bumped when score() changes what a result holds (2: two-link pushes)


def log(msg):
    print("contacts: " + msg, file=sys.stderr, flush=True)


def _base():
    return yaml.safe_load((SCENARIOS / "mujoco_press_link6.yaml").read_text())


def _surface_point(link, seed):
    out = subprocess.run(
        [str(PROBE), str(URDF), link, "1", str(seed)], capture_output=True, text=True, check=True
    ).stdout
    return [float(x) for x in out.split()[:3]]


def push(link, point, magnitude, onset, end, tilt, ramp=0.2, **extra):
    p = {
        "link": link,
        "point": point,
        "magnitude": float(magnitude),
        "onset": float(onset),
        "ramp": float(ramp),
        "end": float(end),
        "direction": {"type": "normal_tilt", "tilt_deg": float(tilt)},
    }
    p.update(extra)
    return p


#: Seeds of draw K (--draw K): every seed of draw 0 plus K x DRAW_STRIDE.
DRAW_STRIDE = 100000


def cases(quick, draw=0):
    """(name, family, scenario dict, evaluation spec) of every case. Draw 0
    is the set every stop has measured; draw K > 0 is another of the same
    families, every seed (the plant's noise, the points, the magnitudes and
    tilts, the redrawn points) moved by K x DRAW_STRIDE: pushes that no
    choice of the estimator was tuned on."""
    off = DRAW_STRIDE * draw
    rng = np.random.default_rng(9 + off)

    def surface_point(link, seed):
        return _surface_point(link, seed + off)

    def base():
        d = _base()
        d["seed"] = off + d.get("seed", 0)  # the cases that keep the base's noise
        return d

    out = []
    n_press = 2 if quick else 8

    def rand_push(k, seed, links=DISTAL):
        link = links[k % len(links)]
        tilt = float(rng.uniform(10, 35)) * float(rng.choice([-1, 1]))
        return link, surface_point(link, seed), float(rng.uniform(20, 35)), tilt

    for radius, tag in ((0.002, "r2"), (0.01, "r10"), (0.02, "r20")):
        for k in range(n_press):
            d = base()
            d["probe"]["radius"] = radius
            d["seed"] = off + 100 + k
            link, pt, mag, tilt = rand_push(k, 9000 + k)
            d["pushes"] = [push(link, pt, mag, 2.0, 10.0, tilt)]
            spec = {"span": (9.3, 9.8)}
            if tag == "r10":  # the 50 pushes: redrawn points of their own
                spec["redraw_seed"] = off + 10 * (9000 + k)
            out.append((f"press_{tag}_{k}", f"press_{tag}", d, spec))
    for k in range(2 if quick else 8):
        d = base()
        d["seed"] = off + 150 + k
        link, pt, mag, tilt = rand_push(k, 9500 + k, PROXIMAL)
        d["pushes"] = [push(link, pt, mag, 2.0, 10.0, tilt)]
        spec = {"span": (9.3, 9.8), "redraw_seed": off + 10 * (9500 + k)}
        out.append((f"press_l23_{k}", "press_l23", d, spec))
    # The paper's points (its link-6 and link-3 cases, 1 cm fingertip).
    d = base()
    out.append(("press_paper6", "press_paper6", d, {"span": (9.3, 9.8)}))
    d = base()
    d["seed"] = off + 3
    d["pushes"] = [push("lwr_link_3", [-0.032, -0.052, 0.061], 30.0, 2.0, 10.0, 25.0)]
    out.append(("press_paper3", "press_paper3", d, {"span": (9.3, 9.8)}))
    for speed in (0.01, 0.02, 0.05):
        # Links 4 and 5 at fixed points, 6 and 7 at drawn ones; the small
        # wrist links take at most 6 and 3 cm of path.
        for k, link in enumerate(DISTAL[: 1 if quick else 4]):
            d = base()
            d["seed"] = off + 200 + k
            if link == "lwr_link_4":
                pt = [0.06, 0.0, 0.05]
            elif link == "lwr_link_5":
                pt = [0.06, 0.0, 0.03]
            else:
                pt = surface_point(link, 9700 + k)
            cap = {"lwr_link_6": 0.06, "lwr_link_7": 0.03}.get(link, 0.12)
            length = min(cap, speed * 6.0)
            d["pushes"] = [
                push(
                    link,
                    pt,
                    25.0,
                    2.0,
                    10.0,
                    15.0,
                    path={
                        "type": "slide",
                        "speed": speed,
                        # link 7's drawn point is on the flange's face
                        "direction": [1, 0, 0] if link == "lwr_link_7" else [0, 0, 1],
                        "start": 0.5,
                        "length": length,
                    },
                )
            ]
            t0 = 2.2 + 0.5 + 0.5
            out.append(
                (
                    f"slide_{int(speed * 100)}_{k}",
                    f"slide_{int(speed * 100)}cm/s",
                    d,
                    {"span": (t0, 2.7 + length / speed)},
                )
            )
    for freq in (0.2, 1.0):
        for k in range(1 if quick else 4):
            d = base()
            d["seed"] = off + 300 + k
            link, pt, _, tilt = rand_push(k, 9100 + k)
            d["pushes"] = [
                push(
                    link,
                    pt,
                    25.0,
                    2.0,
                    10.0,
                    tilt,
                    modulation={"amplitude": 15.0, "frequency": freq},
                )
            ]
            out.append((f"varying_{freq:g}_{k}", "varying", d, {"span": (3.2, 9.8)}))
    for k in range(1 if quick else 4):
        d = base()
        d["seed"] = off + 400 + k
        d["probe"]["gap"] = 0.0
        link, pt, _, tilt = rand_push(k, 9200 + k)
        taps, t = [], 2.0
        for _ in range(4):
            dur = float(rng.uniform(0.05, 0.2))
            peak = float(rng.uniform(20, 60))
            taps.append(push(link, pt, peak, t, t + dur, tilt, ramp=min(0.02, dur / 2)))
            t += 1.0
        d["pushes"] = taps
        d["duration"] = t + 0.5
        out.append((f"taps_{k}", "taps", d, {}))
    for k in range(1 if quick else 3):
        d = base()
        d["seed"] = off + 500 + k
        pushes, t = [], 2.0
        for j in range(4):
            link = DISTAL[(j * 2 + k) % 4]
            pt = surface_point(link, 9300 + 10 * k + j)
            tilt = float(rng.uniform(10, 35))
            pushes.append(push(link, pt, float(rng.uniform(20, 35)), t, t + 1.5, tilt))
            t += 2.5
        d["pushes"] = pushes
        d["duration"] = t + 0.5
        out.append((f"make_{k}", "make", d, {}))
    # Every joint at up to 1 rad/s (a omega), inside the joint limits (joint 4
    # bends back from pi/2).
    fast_traj = {
        "type": "cosine",
        "q0": list(scn.PAPER_Q0),
        "amplitude": [0.5, 0.5, 0.5, -0.5, 0.5, 0.5, 0.5],
        "omega": 2.0,
    }
    for k in range(1 if quick else 4):
        d = base()
        d["seed"] = off + 600 + k
        d["trajectory"] = fast_traj
        link, pt, mag, tilt = rand_push(k, 9400 + k)
        d["pushes"] = [push(link, pt, mag, 2.0, 10.0, tilt, path={"type": "follow"})]
        out.append((f"fast_{k}", "fast", d, {"span": (3.0, 9.8)}))
    d = base()
    d["trajectory"] = fast_traj
    d["pushes"] = []
    d["duration"] = 10.0 if quick else 60.0
    out.append(("fast_contact_free", "fast_contact_free", d, {}))
    if not quick:
        out += more_presses(off)
    if off:
        # The families without redrawn points of their own redraw from
        # REDRAW_SEED: moved too, so that no point of draw 0 comes back.
        for _, _, _, spec in out:
            if spec.get("redraw_seed") is None:
                spec["redraw_offset"] = off
    return out


#: The issue's probe targets are over 50 pushes of the 1 cm fingertip on
#: links 2-7; cases() draws 8 on links 4-7 and 8 on links 2-3 first (the
#: cases of stops 16-29), more_presses the other 34 after every other case,
#: from a generator of their own, so that no earlier case changes.
PRESS_R10_CASES = 34  # links 4-7 (press_r10), 8.5 per link
PRESS_L23_CASES = 16  # links 2-3 (press_l23), 8 per link


def more_presses(off=0):
    """The press_r10 cases 8-33 and press_l23 cases 8-15: the same draws as
    cases() makes for cases 0-7 (link by case number, point from the seeded
    surface sampler, 20-35 N tilted 10-35 degrees either way), from
    numpy.random.default_rng(90); every seed moved by off (draw K: K x
    DRAW_STRIDE)."""
    rng = np.random.default_rng(90 + off)
    out = []
    for family, links, first, count, seed, point_seed in (
        ("press_r10", DISTAL, 8, PRESS_R10_CASES, 100, 9000),
        ("press_l23", PROXIMAL, 8, PRESS_L23_CASES, 150, 9500),
    ):
        for k in range(first, count):
            d = _base()
            d["probe"]["radius"] = 0.01
            d["seed"] = off + seed + k
            link = links[k % len(links)]
            tilt = float(rng.uniform(10, 35)) * float(rng.choice([-1, 1]))
            magnitude = float(rng.uniform(20, 35))
            pt = _surface_point(link, off + point_seed + k)
            d["pushes"] = [push(link, pt, magnitude, 2.0, 10.0, tilt)]
            # Redrawn points of their own (at most 5 per case), as cases 0-7:
            # two cases on one link must not share a redrawn point.
            spec = {"span": (9.3, 9.8), "redraw_seed": off + 10 * (point_seed + k)}
            out.append((f"{family}_{k}", family, d, spec))
    return out


def _digest(*parts):
    h = hashlib.sha256()
    for p in parts:
        h.update(json.dumps(p, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def not_held(path, pushes, span):
    """Why the fingertip of each push covering the scored span does not hold
    its link there (empty: it does): at 5 N or more in under 90 % of the
    span's truth samples (it slid off or lost the arm), or on the push's own
    link in under 90 % of those (it met a neighbour first)."""
    data = logdata.read_log(str(path))
    truth = data.truth
    f = np.linalg.norm(np.nan_to_num(truth.force_base), axis=1)
    sel = (truth.t >= span[0]) & (truth.t <= span[1])
    why = []
    for p in pushes:
        if not (p["onset"] <= span[0] and span[1] <= p["end"]) or not sel.any():
            continue
        on = sel & (f >= 5.0)
        touching = on.sum() / sel.sum()
        names = [data.link_names.get(int(i), "") for i in truth.link_index[on]]
        own = float(np.mean([n == p["link"] for n in names])) if names else 0.0
        if touching < 0.9 or own < 0.9:
            others = sorted(set(names) - {p["link"]})
            why.append(
                f"fingertip not held ({p['link']} at {p['onset']:g} s): touching in "
                f"{100 * touching:.0f} % of {span[0]:g}-{span[1]:g} s, "
                f"on its link in {100 * own:.0f} %"
                + (f" (also {', '.join(others)})" if others else "")
            )
    return why


#: Seeds of the points a redrawn push gets: 77000 + 1000 x (the redraw) + 10
#: x (the onset, s), the same for every case on a link (so two cases redrawn
#: on one link at one onset got one point), unless the case has its own (spec
#: "redraw_seed": its k-th redraw is that + k), as the 50 pushes of the 1 cm
#: fingertip have since stop 30; the other families keep theirs, so that their
#: logs stay comparable.
REDRAW_SEED = 77000


def redraw_point_seed(redraw_seed, redrawn, onset, offset=0):
    if redraw_seed is None:
        return offset + REDRAW_SEED + 1000 * redrawn + int(onset * 10)
    return redraw_seed + redrawn


def simulate(name, d, out_dir, hold_span=None, redraw_seed=None, redraw_offset=0):
    """The case's log in OUT/sim, simulated unless one of the same scenario
    is there. With hold_span (press and hold), a fingertip that does not hold
    its link over it (not_held) gets another point like an unreachable one.
    Returns (log, surface report, pushes, redrawn)."""
    sim_dir = out_dir / "sim"
    sim_dir.mkdir(parents=True, exist_ok=True)
    path = sim_dir / (name + ".lcmlog")
    meta_path = sim_dir / (name + ".json")
    key = _digest(d, {"hold_span": hold_span}) if hold_span else _digest(d)
    if redraw_seed is not None:
        key = _digest(key, {"redraw_seed": redraw_seed})
    if redraw_offset:
        key = _digest(key, {"redraw_offset": redraw_offset})
    if path.exists() and meta_path.exists():
        meta = json.loads(meta_path.read_text())
        if meta.get("key") == key:
            pushes = [types.SimpleNamespace(**p) for p in meta["pushes"]]
            return path, meta["surface"], pushes, meta["redrawn"]
    redrawn = 0
    while True:
        try:
            sc = scn.scenario_from_dict(d, str(SCENARIOS), name=name)
            s = simmod.build_simulation(sc)
            simmod.write_log(s, path)
            why = not_held(path, d["pushes"], hold_span) if hold_span else []
            if why:
                raise scn.ScenarioError("; ".join(why))
            break
        except scn.ScenarioError as exc:
            # A point the fingertip cannot reach (its start position touches
            # a neighbour, e.g. in the crease at a joint) or, pressing and
            # holding, does not hold: another point on the same link
            # (seeded), at most 5 times, then counted.
            hit = [p for p in d["pushes"] if f"({p['link']} at {p['onset']:g} s)" in str(exc)]
            if not hit or redrawn >= 5:
                raise
            redrawn += 1
            for p in hit:
                seed = redraw_point_seed(redraw_seed, redrawn, p["onset"], redraw_offset)
                p["point"] = _surface_point(p["link"], seed)
    pushes = [
        {"link": p.cfg.link, "onset": p.cfg.onset, "end": p.cfg.end, "ramp": p.cfg.ramp}
        for p in s.pushes
    ]
    meta = {"key": key, "surface": s.surface_report(), "pushes": pushes, "redrawn": redrawn}
    meta_path.write_text(json.dumps(meta, default=float))
    return path, meta["surface"], [types.SimpleNamespace(**p) for p in pushes], redrawn


def job(task):
    name, family, d, spec, out_dir, tag, cfg_key = task
    out_dir = pathlib.Path(out_dir)
    # One result file per case, reused while the scenario, the estimator's
    # configuration and contactd are unchanged.
    hold = spec["span"] if family.startswith("press") else None
    key = _digest(d, cfg_key, {"hold_span": hold}) if hold else _digest(d, cfg_key)
    if spec.get("redraw_seed") is not None:
        key = _digest(key, {"redraw_seed": spec["redraw_seed"]})
    if spec.get("redraw_offset"):
        key = _digest(key, {"redraw_offset": spec["redraw_offset"]})
    cached = out_dir / ("results" + tag) / (name + ".json")
    if cached.exists():
        res = json.loads(cached.read_text())
        if res.get("key") == key:
            return res
    t0 = time.time()
    try:
        sim_log, surface, pushes, redrawn = simulate(
            name, d, out_dir, hold, spec.get("redraw_seed"), spec.get("redraw_offset", 0)
        )
    except scn.ScenarioError as exc:
        log(f"{name}: left out: {exc}")
        return {"name": name, "family": family, "unreachable": str(exc), "key": key}
    est = out_dir / ("est" + tag) / (name + ".lcmlog")
    est.parent.mkdir(parents=True, exist_ok=True)
    cfg = out_dir / f"contactd{tag}.yaml"
    t1 = time.time()
    subprocess.run(
        [
            str(CONTACTD),
            "--config",
            str(cfg),
            "--replay",
            str(sim_log),
            "--output",
            str(est),
            "--force",
            "--quiet",
        ],
        check=True,
    )
    replay_s = time.time() - t1
    data = logdata.read_log(str(est))
    # Every sample must be answered (a rejected sample, e.g. beyond a joint
    # limit, would be scored as a miss).
    unanswered = len(data.truth) - len(data.cpf)
    res = {
        "name": name,
        "family": family,
        "key": key,
        "surface": surface,
        "wall_s": time.time() - t0,
        "replay_s": replay_s,
        "redrawn": redrawn,
        "unanswered": unanswered,
    }
    res.update(score(family, data, spec, pushes))
    os.remove(est)
    cached.parent.mkdir(parents=True, exist_ok=True)
    cached.write_text(json.dumps(res, default=float))
    return res


def _align(data):
    truth, cpf = data.truth, data.cpf
    idx = {int(u): i for i, u in enumerate(cpf.utime)}
    sel = np.array([idx.get(int(u), -1) for u in truth.utime])
    return truth, cpf, sel


def per_sample(data, span):
    """Point error (m, NaN where the link is wrong or no estimate), force error
    (relative), right link (bool) per truth sample in span with force >= 5 N."""
    truth, cpf, sel = _align(data)
    t = truth.t
    f = np.linalg.norm(np.nan_to_num(truth.force_base), axis=1)
    rows = np.flatnonzero((t >= span[0]) & (t <= span[1]) & (f >= 5.0) & (sel >= 0))
    e = sel[rows]
    right = cpf.link_index[e] == truth.link_index[rows]
    err = np.linalg.norm(cpf.point_link[e] - truth.point_link[rows], axis=1)
    err = np.where(right, err, np.nan)
    ferr = np.linalg.norm(cpf.force_base[e] - truth.force_base[rows], axis=1) / f[rows]
    ferr = np.where(right, ferr, np.nan)
    # The reported mode (published or alternative) on the true link closest
    # to the truth; and whether some mode on it holds the truth within
    # max(2 cm, 2 x its spread).
    alt = np.full(rows.size, np.nan)
    within = np.zeros(rows.size, bool)
    for m in range(cpf.num_modes):
        on = cpf.mode_link[e, m] == truth.link_index[rows]
        dm = np.linalg.norm(cpf.mode_point_link[e, m] - truth.point_link[rows], axis=1)
        alt = np.where(on & ~(dm >= alt), dm, alt)
        reach = np.maximum(0.02, 2.0 * np.nan_to_num(cpf.mode_spread[e, m]))
        within |= on & (dm <= reach)
    return err, ferr, right, alt, within


def series(data, pushes, step=10):
    """The published estimate over each push, every `step` samples: time
    from the onset (s), point error (m; NaN: wrong link or none), right
    link, force error (relative), the truth's and the estimate's point in
    the link frame (m)."""
    truth, cpf, sel = _align(data)
    t = truth.t
    out = []
    for p in pushes:
        rows = np.flatnonzero((t >= p.onset) & (t <= p.end + 0.3) & (sel >= 0))[::step]
        e = sel[rows]
        right = cpf.link_index[e] == truth.link_index[rows]
        err = np.linalg.norm(cpf.point_link[e] - truth.point_link[rows], axis=1)
        f = np.linalg.norm(np.nan_to_num(truth.force_base[rows]), axis=1)
        ferr = np.linalg.norm(
            np.nan_to_num(cpf.force_base[e]) - np.nan_to_num(truth.force_base[rows]), axis=1
        )
        ferr = ferr / np.maximum(f, 1e-9)
        out.append(
            {
                "t": np.round(t[rows] - p.onset, 4).tolist(),
                "err": np.where(right, err, np.nan).round(5).tolist(),
                "force": f.round(3).tolist(),
                "ferr": np.where(right & (f >= 5.0), ferr, np.nan).round(4).tolist(),
                "truth_p": np.round(truth.point_link[rows], 5).tolist(),
                "est_p": np.where(right[:, None], cpf.point_link[e], np.nan).round(5).tolist(),
            }
        )
    return out


def score(family, data, spec, pushes):
    truth, cpf, sel = _align(data)
    t = truth.t
    f = np.linalg.norm(np.nan_to_num(truth.force_base), axis=1)
    det = cpf.num_contacts > 0
    if family == "fast_contact_free":
        return {"false_detections": int(np.count_nonzero(det[cpf.t >= 0.5]))}
    if family in ("taps", "make"):
        out = {
            "delays_ms": [],
            "right": [],
            "two_link": [],
            "peak_err": [],
            "release_ms": [],
            "old_mode": 0,
        }
        prev_point = None
        prev_link = None
        for p in pushes:
            inside = (t >= p.onset) & (t <= p.end + 0.2)
            over = np.flatnonzero(inside & (f >= 10.0))
            if over.size == 0:
                continue
            i10 = over[0]
            # The fingertip on a second link during the push (the truth's link
            # changes, e.g. at a point next to a joint's crease): which link is
            # "right" is then the truth's choice of the moment; counted apart.
            on = np.flatnonzero(inside & (f >= 1.0))
            out["two_link"].append(len(set(truth.link_index[on].tolist()) - {0}) > 1)
            after = np.flatnonzero((cpf.utime >= truth.utime[i10]) & det & (cpf.t <= p.end + 0.3))
            if after.size:
                out["delays_ms"].append((cpf.utime[after[0]] - truth.utime[i10]) * 1e-3)
            if family == "taps":
                ipk = np.flatnonzero(inside)[np.argmax(f[inside])]
                e = sel[ipk]
                ok = e >= 0 and cpf.link_index[e] == truth.link_index[ipk]
                out["right"].append(bool(ok))
                if ok:
                    out["peak_err"].append(
                        float(np.linalg.norm(cpf.point_link[e] - truth.point_link[ipk]))
                    )
            else:
                if after.size:
                    j = np.searchsorted(cpf.utime, cpf.utime[after[0]] + 100000)
                    j = min(j, len(cpf.utime) - 1)
                    ti = np.searchsorted(truth.utime, cpf.utime[j])
                    ti = min(ti, len(truth.utime) - 1)
                    out["right"].append(bool(cpf.link_index[j] == truth.link_index[ti]))
                    # A mode near the previous push's point on its link.
                    if prev_point is not None:
                        for m in range(cpf.num_modes):
                            if (
                                cpf.mode_link[j, m] == prev_link
                                and np.linalg.norm(cpf.mode_point_link[j, m] - prev_point) <= 0.02
                            ):
                                out["old_mode"] += 1
                                break
                else:
                    out["right"].append(False)
                # Release: from the truth's force going (< 1 N after end -
                # ramp) to the estimate's end of contact.
                gone = np.flatnonzero((t >= p.end - p.ramp) & (f < 1.0))
                if gone.size:
                    ug = truth.utime[gone[0]]
                    off = np.flatnonzero((cpf.utime >= ug) & ~det)
                    if off.size:
                        out["release_ms"].append((cpf.utime[off[0]] - ug) * 1e-3)
                prev_link = int(truth.link_index[over[0]])
                prev_point = truth.point_link[over[min(len(over) - 1, len(over) // 2)]]
        out["series"] = series(data, pushes, step=5)
        return out
    err, ferr, right, alt, within = per_sample(data, spec["span"])
    return {
        "err": err.tolist(),
        "ferr": ferr.tolist(),
        "right": right.tolist(),
        "alt": alt.tolist(),
        "within": within.tolist(),
        "series": series(data, pushes),
    }


def summarise(results):
    fams = {}
    for r in results:
        fams.setdefault(r["family"], []).append(r)
    table = {}
    for fam, rs in sorted(fams.items()):
        reach = [r for r in rs if "unreachable" not in r]
        ok = [r for r in reach if r["surface"]["over"] == 0]
        row = {
            "cases": len(rs),
            "unreachable": len(rs) - len(reach),
            "left_out": len(reach) - len(ok),
            "max_surface_mm": max((r["surface"]["max_mm"] for r in reach), default=float("nan")),
            "unanswered": sum(r["unanswered"] for r in reach),
        }
        if fam == "fast_contact_free":
            row["false_detections"] = sum(r["false_detections"] for r in ok)
        elif fam in ("taps", "make"):
            delays = [x for r in ok for x in r["delays_ms"]]
            pairs = [(x, tw) for r in ok for x, tw in zip(r["right"], r["two_link"])]
            right = [x for x, tw in pairs if not tw]
            row["delay_ms"] = float(np.median(delays)) if delays else float("nan")
            row["delay_p90_ms"] = float(np.percentile(delays, 90)) if delays else float("nan")
            row["right_link_pct"] = 100.0 * float(np.mean(right)) if right else float("nan")
            row["two_link"] = len(pairs) - len(right)
            row["right_link_all_pct"] = (
                100.0 * float(np.mean([x for x, _ in pairs])) if pairs else float("nan")
            )
            if fam == "taps":
                pk = [x for r in ok for x in r["peak_err"]]
                row["peak_cm"] = 100.0 * float(np.median(pk)) if pk else float("nan")
                row["taps"] = len(right)
            else:
                rel = [x for r in ok for x in r["release_ms"]]
                row["release_ms"] = float(np.median(rel)) if rel else float("nan")
                row["release_max_ms"] = float(np.max(rel)) if rel else float("nan")
                row["old_mode"] = sum(r["old_mode"] for r in ok)
                row["contacts"] = len(right)
        else:
            err = np.array([x for r in ok for x in r["err"]], float)
            ferr = np.array([x for r in ok for x in r["ferr"]], float)
            right = np.array([x for r in ok for x in r["right"]], bool)
            per_case = [np.nanmedian(np.array(r["err"], float)) for r in ok if r["err"]]
            row["median_cm"] = 100.0 * float(np.nanmedian(err)) if err.size else float("nan")
            row["p90_cm"] = 100.0 * float(np.nanpercentile(err, 90)) if err.size else float("nan")
            row["force_pct"] = 100.0 * float(np.nanmedian(ferr)) if ferr.size else float("nan")
            row["right_link_pct"] = 100.0 * float(np.mean(right)) if right.size else float("nan")
            alt = np.array([x for r in ok for x in r["alt"]], float)
            row["alt_cm"] = (
                100.0 * float(np.nanmedian(alt)) if np.any(np.isfinite(alt)) else float("nan")
            )
            within = np.array([x for r in ok for x in r.get("within", [])], bool)
            row["within_pct"] = 100.0 * float(np.mean(within)) if within.size else float("nan")
            row["case_medians_cm"] = [round(100.0 * x, 3) for x in per_case]
            # Per link of the push (the case's first push: a family's median
            # pools its samples, so the links with the longest paths weigh most).
            by_link = {}
            for r in ok:
                if r.get("link"):
                    by_link.setdefault(r["link"], []).append(r)
            row["by_link"] = {}
            for link, rs_link in sorted(by_link.items()):
                e = np.array([x for r in rs_link for x in r["err"]], float)
                rt = np.array([x for r in rs_link for x in r["right"]], bool)
                row["by_link"][link] = {
                    "median_cm": 100.0 * float(np.nanmedian(e))
                    if np.any(np.isfinite(e))
                    else float("nan"),
                    "right_link_pct": 100.0 * float(np.mean(rt)),
                }
        verdicts = []
        for metric, (bound, op) in TARGETS.get(fam, {}).items():
            v = row.get(metric)
            passed = (
                v is not None and not np.isnan(v) and (v <= bound if op == "<=" else v >= bound)
            )
            verdicts.append(f"{metric} {op} {bound:g}: {'PASS' if passed else 'FAIL'}")
        row["verdict"] = "; ".join(verdicts) if verdicts else "(reported)"
        table[fam] = row
    return table


def markdown(table):
    keys = [
        "median_cm",
        "p90_cm",
        "alt_cm",
        "within_pct",
        "force_pct",
        "right_link_pct",
        "two_link",
        "right_link_all_pct",
        "delay_ms",
        "peak_cm",
        "release_ms",
        "old_mode",
        "false_detections",
    ]
    lines = [
        "| family | cases (unreachable, left out) | "
        + " | ".join(keys)
        + " | surface max mm | verdict |",
        "|" + "---|" * (len(keys) + 4),
    ]
    for fam, row in table.items():
        cells = []
        for k in keys:
            v = row.get(k)
            cells.append("" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v)))
        lines.append(
            f"| {fam} | {row['cases']} ({row['unreachable']}, {row['left_out']}) | "
            + " | ".join(cells)
            + f" | {row['max_surface_mm']:.3f} | {row['verdict']} |"
        )
    links = sorted({link for row in table.values() for link in row.get("by_link", {})})
    if links:
        lines += [
            "",
            "| family: median_cm (right_link_pct) per link | " + " | ".join(links) + " |",
            "|" + "---|" * (len(links) + 1),
        ]
        for fam, row in table.items():
            per = row.get("by_link")
            if not per:
                continue
            cells = [
                f"{per[k]['median_cm']:.2f} ({per[k]['right_link_pct']:.0f})" if k in per else ""
                for k in links
            ]
            lines.append(f"| {fam} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="one or two cases per family")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument(
        "--families", nargs="+", default=None, help="prefixes: press slide varying taps make fast"
    )
    ap.add_argument(
        "--draw",
        type=int,
        default=0,
        help="0: the cases every stop has measured; K > 0: another draw of the same families "
        "(every seed moved by K x 100000), in OUT/draw-K unless --out is given",
    )
    ap.add_argument(
        "--draws",
        type=int,
        nargs="+",
        default=None,
        metavar="K",
        help="several draws, each as --draw K (in OUT/draw-K), then one table over all their "
        "cases pooled (in OUT/pooled-K1-K2-...)",
    )
    ap.add_argument("--out", default=None, help="default out/contacts")
    ap.add_argument(
        "--config", default=str(CONFIG), help="contactd configuration (default: the shipped one)"
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a configuration key (dotted, value in YAML), e.g. cpf.forgetting=false",
    )
    ap.add_argument(
        "--tag",
        default="",
        help="name of this configuration: results in OUT/results-TAG, table OUT/contacts-TAG.md",
    )
    ap.add_argument(
        "--report-only",
        action="store_true",
        help="summarise the cases already measured in --out (results/*.json), run none",
    )
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    if args.draws is not None and args.draw:
        ap.error("--draws goes without --draw")
    draws = args.draws if args.draws is not None else [args.draw]
    for k in draws:
        if k < 0 or k > 20000:
            ap.error("--draw must be 0-20000")
    if len(set(draws)) != len(draws):
        ap.error("--draws: a draw given twice")
    base_dir = pathlib.Path(args.out) if args.out is not None else ROOT / "out" / "contacts"
    # Draw K's directory: base/draw-K (draw 0: base itself; --draw K --out DIR: DIR).
    one = args.draws is None and args.out is not None
    out_dirs = [base_dir / f"draw-{k}" if k and not one else base_dir for k in draws]
    tag = "-" + args.tag if args.tag else ""
    config = pathlib.Path(args.config)
    cfg = yaml.safe_load(config.read_text())
    cfg["robot"]["urdf"] = str((config.parent / cfg["robot"]["urdf"]).resolve())
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            ap.error(f"--set {item}: expected KEY=VALUE")
        node = cfg
        *parents, leaf = key.split(".")
        for k in parents:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                ap.error(f"--set {item}: {k} is not a section")
        node[leaf] = yaml.safe_load(value)
    st = CONTACTD.stat()
    # A result is reused while the scenario, the configuration, contactd and
    # the scoring (SCORING) are unchanged.
    cfg_key = [cfg, st.st_size, st.st_mtime_ns, SCORING]
    tasks = []  # every draw's, run in one pool
    owner = []  # the index of each task's draw
    for d, (k, out_dir) in enumerate(zip(draws, out_dirs)):
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f"contactd{tag}.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
        all_cases = cases(args.quick, k)
        if args.families:
            all_cases = [c for c in all_cases if any(c[1].startswith(f) for f in args.families)]
        tasks += [(n, f, dd, sp, str(out_dir), tag, cfg_key) for n, f, dd, sp in all_cases]
        owner += [d] * len(all_cases)
    t0 = time.time()
    if args.report_only:
        results = []
        for t in tasks:
            have = pathlib.Path(t[4]) / ("results" + tag) / (t[0] + ".json")
            results.append(json.loads(have.read_text()) if have.exists() else None)
        log(f"{sum(r is not None for r in results)} of {len(tasks)} cases measured")
    elif args.jobs > 1:
        with multiprocessing.Pool(args.jobs) as pool:
            results = pool.map(job, tasks, chunksize=1)
    else:
        results = [job(t) for t in tasks]
    if not args.report_only:
        log(f"{len(tasks)} cases on {args.jobs} processes")
    for r, t in zip(results, tasks):
        if r is not None and t[2].get("pushes"):
            r["link"] = t[2]["pushes"][0]["link"]  # redrawn points stay on it

    def write(out_dir, rs, title):
        table = summarise(rs)
        text = markdown(table)
        if title:
            print(title)
        print(text)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f"contacts{tag}.md").write_text(text + "\n")
        js = json.dumps(table, indent=1, default=str)
        (out_dir / f"contacts{tag}.json").write_text(js + "\n")

    for d, (k, out_dir) in enumerate(zip(draws, out_dirs)):
        rs = [r for r, o in zip(results, owner) if o == d and r is not None]
        write(out_dir, rs, f"draw {k} ({len(rs)} cases)" if len(draws) > 1 else "")
    if len(draws) > 1:
        pooled = [r for r in results if r is not None]
        write(
            base_dir / ("pooled-" + "-".join(str(k) for k in draws)),
            pooled,
            f"draws {' '.join(str(k) for k in draws)} pooled ({len(pooled)} cases)",
        )
    log(f"wall {time.time() - t0:.0f} s; surface tolerance {SURFACE_TOLERANCE * 1e3:g} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
