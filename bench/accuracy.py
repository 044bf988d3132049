#!/usr/bin/env python3
"""Accuracy benchmark of the localisation issue, on the simulated LWR4+.

Every case goes the product's way: the plant simulator (tools/contact_tools)
writes a log, `contactd --replay` estimates, contact_tools.evaluate scores it
over the last 0.5 s of the full-force plateau (9.3-9.8 s).  Sections:

  paper    the paper's link-6 and link-3 cases and the contact-free run
  random   random touchable surface points: links 4-7 (100) and links 2-3
           (50), 15-40 N tilted 10-35 deg from the inward normal about the
           link's joint axis, fixed in the base frame
  options  each option of the filter off (and the paper's plain filter) on
           the paper cases and a subset of the random ones
  robust   the plant's inertias 5 % and 10 % off the model, and a 0.3 N m
           torque-sensor offset on joint 2 (reported, no target)

  python3 bench/accuracy.py [--quick] [--sections paper random options robust] [--jobs N]
                            [--plant geared|ideal]

The plant is the scenarios' (geared, the default since issue 8); --plant
ideal runs every case on the earlier computed-torque plant (plant.model:
ideal), which reproduces the figures measured before it.

Each case's wall time is split into simulate / replay / score in
accuracy.json (timing). --python-plant --reference-paths runs the cases
the way they ran at issue 13's start (the Python plant; the logs written
and read through the generated LCM classes one message at a time; one
surface_probe process per random point): the same cases, seeds and metrics,
the baseline of bench/run_all.sh's accuracy rows.

The cases are independent and run in --jobs processes (default: the cores
this process may use); the tables are the same for any --jobs.  The wall
time goes to stderr at the end.  A case's targets are its scenario's
(the targets: section of config/scenarios/*.yaml; random cases have none).

Needs the build (build/daemon/contactd, build/tests/surface_probe, or
$CONTACT_BUILD_DIR) and the tools' environment (.venv).  Writes
out/accuracy/accuracy.{md,json}.
"""

import argparse
import copy
import json
import math
import multiprocessing
import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
from contact_tools import evaluate, logdata  # noqa: E402
from contact_tools import scenario as scn  # noqa: E402
from contact_tools import sim as simmod  # noqa: E402

BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR", ROOT / "build"))
CONTACTD = BUILD / "daemon" / "contactd"
PROBE = BUILD / "tests" / "surface_probe"
URDF = ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"
CONFIG = ROOT / "config" / "lwr4plus.yaml"
SCENARIOS = ROOT / "config" / "scenarios"
WINDOW = (9.3, 9.8)

OPTIONS = {  # name -> cpf overrides
    "default": {},
    "paper_mode": {"paper_mode": True},
    "no_window": {"window": 0.0},
    "no_push_only": {"push_only": False},
    "friction_cone_0.5": {"friction_coefficient": 0.5},
    "no_neighbour_links": {"neighbour_links": False},
    "no_uniform_share": {"uniform_share": 0.0},
    "no_structure_hypotheses": {"structure_hypotheses": False},
    "no_mode_preserving": {"mode_preserving": False},
    # Issue 9's options (the filter that follows moving and changing contacts).
    "before_issue9": {
        "force_scale": False,
        "forgetting": False,
        "force_frame": "base",
        "settle_time": 0.0,
        "force_drift": False,
        "scale_challenge": False,
    },
    "no_force_scale": {"force_scale": False},
    "no_forgetting": {"forgetting": False},
    "force_frame_base": {"force_frame": "base"},
    "no_settle_time": {"settle_time": 0.0},
    "force_free": {"force_free": True},
    "no_force_drift": {"force_drift": False},
    "no_scale_challenge": {"scale_challenge": False},
}


def log(msg):
    print("accuracy: " + msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------- cases


#: The plant model of every case ("geared": the scenarios' own; "ideal": --plant
#: ideal), its integrator (python: the reference plant, --python-plant) and
#: the Python paths around it (reference_paths, --reference-paths: the logs
#: written and read through the generated LCM classes one message at a time,
#: one surface_probe process per random point, as at issue 13's start; the
#: same logs, points and tables).
PLANT = {"model": "geared", "python": False, "reference_paths": False}


def on_plant(d):
    """The scenario dict on the plant chosen with --plant (ideal: without
    the geared plant's keys)."""
    if PLANT["model"] == "ideal":
        d.setdefault("plant", {})["model"] = "ideal"
        for key in ("torque_source", "rotor_inertia", "joint_stiffness"):
            d["plant"].pop(key, None)
    return d


def base_scenario():
    with open(SCENARIOS / "paper_link6.yaml") as f:
        return on_plant(yaml.safe_load(f))


def surface_points(link, count, seed):
    out = subprocess.run(
        [str(PROBE), str(URDF), link, str(count), str(seed)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return [[float(x) for x in line.split()[:3]] for line in out.strip().splitlines()]


def probe_points(probes):
    """The first point of `surface_probe URDF LINK 1 SEED` for each (LINK,
    SEED) of probes, from one surface_probe --batch process (the model and
    meshes loaded once, not once per point)."""
    if not probes:
        return []
    text = "".join("%s 1 %d\n" % (link, seed) for link, seed in probes)
    out = subprocess.run(
        [str(PROBE), str(URDF), "--batch"], input=text, capture_output=True, text=True, check=True
    ).stdout
    lines = out.strip().splitlines()
    if len(lines) != len(probes):
        raise RuntimeError("%s --batch: %d points for %d probes" % (PROBE, len(lines), len(probes)))
    return [[float(x) for x in line.split()[:3]] for line in lines]


def random_cases(links, count, seed, pool=None):
    """Scenario dicts: random touchable points, forces and tilts (seeded).
    pool: unused (the surface probe runs once for all points, probe_points);
    kept for callers."""
    rng = np.random.default_rng(seed)
    base = base_scenario()
    probes = [(links[k % len(links)], seed * 1000 + k) for k in range(count)]
    if PLANT["reference_paths"]:
        points = [surface_points(link, 1, s)[0] for link, s in probes]
    else:
        points = probe_points(probes)
    cases = []
    for k in range(count):
        link = links[k % len(links)]
        d = copy.deepcopy(base)
        d["description"] = "random case %d on %s" % (k, link)
        d["seed"] = int(seed * 1000 + k)
        d.pop("targets", None)  # the link-6 targets are not this case's
        d["integration"] = {"substep": 0.001}  # RK4 at 1 kHz: far below the noise here
        d["force"]["link"] = link
        d["force"]["point"] = points[k]
        d["force"]["project_to_surface"] = True
        d["force"]["magnitude"] = float(rng.uniform(15.0, 40.0))
        tilt = float(rng.uniform(10.0, 35.0)) * float(rng.choice([-1.0, 1.0]))
        d["force"]["direction"] = {"type": "normal_tilt", "tilt_deg": tilt}
        cases.append(("rand_%s_%03d" % (link.replace("lwr_", ""), k), d))
    return cases


def paper_cases():
    out = []
    for name in ("paper_link6", "paper_link3", "contact_free"):
        with open(SCENARIOS / (name + ".yaml")) as f:
            out.append((name, on_plant(yaml.safe_load(f))))
    return out


def with_plant(cases, suffix, inertia=1.0, offset_joint=0, offset=0.0):
    out = []
    for name, d in cases:
        d = copy.deepcopy(d)
        d.setdefault("plant", {}).setdefault("mismatch", {})["scale"] = inertia
        if offset_joint:
            bias = [0.0] * 7
            bias[offset_joint - 1] = offset
            d.setdefault("measurement", {})["torque_bias"] = bias
        out.append((name + "_" + suffix, d))
    return out


# ------------------------------------------------------------- running


def write_config(out_dir, option):
    """A contactd config with the option's cpf overrides (URDF path absolute)."""
    path = out_dir / "configs" / ("%s.yaml" % option)
    if path.exists():
        return path
    with open(CONFIG) as f:
        cfg = yaml.safe_load(f)
    cfg["robot"]["urdf"] = str((CONFIG.parent / cfg["robot"]["urdf"]).resolve())
    cfg["cpf"].update(OPTIONS[option])
    path.parent.mkdir(parents=True, exist_ok=True)
    # A name per process: with --jobs several workers may write the same config at once.
    tmp = path.with_suffix(".%d.tmp" % os.getpid())
    with open(tmp, "w") as f:
        yaml.safe_dump(cfg, f, sort_keys=False)
    os.replace(tmp, path)
    return path


def simulate(name, d, sim_dir):
    path = sim_dir / (name + ".lcmlog")
    if path.exists():
        return path
    sim_dir.mkdir(parents=True, exist_ok=True)
    sc = scn.scenario_from_dict(d, str(SCENARIOS), name=name)
    sim = simmod.build_simulation(sc, reference=PLANT["python"])
    return simmod.write_log(sim, path, generated=PLANT["reference_paths"])


def honest_share(data):
    """Share of window samples where the truth lies within max(2 cm, 2 x
    spread) of a reported mode on the true link (estimate or alternative)."""
    truth, est = data.truth, data.cpf
    if truth is None or est is None or len(est) == 0:
        return float("nan")
    mask = evaluate.window_mask(truth.utime, data.t0_utime, WINDOW) & (
        np.linalg.norm(truth.force_base, axis=1) >= 5.0
    )
    rows = np.flatnonzero(mask)
    if rows.size == 0:
        return float("nan")
    idx = evaluate.match_samples(truth.utime[rows], est.utime)
    found = idx >= 0
    ti, ei = rows[found], idx[found]
    link = est.mode_link[ei]  # (r, M)
    on_link = (link == truth.link_index[ti][:, None]) & (link != 0)
    diff = est.mode_point_link[ei] - truth.point_link[ti][:, None, :]
    dist = np.sqrt(np.sum(diff * diff, axis=2))
    reach = 2.0 * est.mode_spread[ei]
    reach = np.where(reach > 0.02, reach, 0.02)  # max(0.02, 2 x spread), NaN -> 0.02
    ok = np.zeros(rows.size, dtype=bool)
    ok[found] = np.any(on_link & (dist <= reach), axis=1)
    return float(np.mean(ok))


def job(task):
    name, d, option, out_dir = task
    out_dir = pathlib.Path(out_dir)
    t0 = time.perf_counter()
    cached = (out_dir / "sim" / (name + ".lcmlog")).exists()
    sim_log = simulate(name, d, out_dir / "sim")
    t1 = time.perf_counter()
    est_dir = out_dir / "est" / option
    est_dir.mkdir(parents=True, exist_ok=True)
    est_log = est_dir / (name + ".lcmlog")
    subprocess.run(
        [
            str(CONTACTD),
            "--config",
            str(write_config(out_dir, option)),
            "--replay",
            str(sim_log),
            "--output",
            str(est_log),
            "--force",
            "--quiet",
        ],
        check=True,
    )
    t2 = time.perf_counter()
    data = logdata.read_log(
        str(est_log), decoder="generated" if PLANT["reference_paths"] else "numpy"
    )
    # The targets are the scenario's (its targets: section; random cases
    # have none), never chosen by the case's name.
    rows = evaluate.evaluate_log(data, window=WINDOW, targets=d.get("targets"))
    out = {
        "name": name,
        "option": option,
        "rows": [evaluate._json_safe(r) for r in rows],
        "honest": honest_share(data),
        # Wall time of this case's parts, s (sim_s 0 when its log was cached).
        "timing": {
            "sim_s": 0.0 if cached else t1 - t0,
            "substeps_per_sample": _substeps(d),
            "replay_s": t2 - t1,
            "score_s": time.perf_counter() - t2,
        },
    }
    os.remove(est_log)  # keep the disk use bounded; the sim logs stay cached
    return out


def _substeps(d):
    """RK4 substeps per sample of a scenario dict (the plant's cost per sample)."""
    dt = d.get("measurement", {}).get("sample_period", 0.001)
    return max(1, math.ceil(dt / d.get("integration", {}).get("substep", dt) - 1e-9))


def default_jobs():
    """The number of cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def run_all(tasks, jobs, pool=None):
    """Results of every task, in the tasks' order (whatever finishes first).

    The cases are independent (each simulates, replays and scores its own
    files), so they run in `jobs` processes; jobs = 1 runs them here, one
    after the other.
    """
    t0 = time.time()
    results = [None] * len(tasks)

    def progress(k):
        if k % 5 == 0 or k == len(tasks):
            log("%d / %d cases (%.0f s)" % (k, len(tasks), time.time() - t0))

    if pool is None:
        for k, task in enumerate(tasks, 1):
            results[k - 1] = job(task)
            progress(k)
        return results
    for k, (i, r) in enumerate(pool.imap_unordered(_indexed_job, enumerate(tasks)), 1):
        results[i] = r
        progress(k)
    return results


def _indexed_job(item):
    i, task = item
    return i, job(task)


# ------------------------------------------------------------- report


def row(res, method):
    for r in res["rows"]:
        if r["method"] == method:
            return r
    return {}


def fmt(x, f="%.2f"):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f % x


def aggregate_distal(results):
    cpf = [row(r, "cpf") for r in results]
    pt = np.array(
        [c.get("point_cm") if c.get("point_cm") is not None else np.nan for c in cpf], float
    )
    fr = np.array(
        [c.get("force_pct") if c.get("force_pct") is not None else np.nan for c in cpf], float
    )
    right = np.array([c.get("link") == c.get("true_link") for c in cpf])
    return {
        "n": len(cpf),
        "median_cm": float(np.nanmedian(pt)),
        "p90_cm": float(np.nanpercentile(pt, 90)),
        "median_force_pct": float(np.nanmedian(fr)),
        "right_link_pct": 100.0 * float(np.mean(right)),
        "missing_cases": int(np.sum(np.isnan(pt))),
    }


def aggregate_proximal(results):
    cpf = [row(r, "cpf") for r in results]
    hon = np.array([r["honest"] for r in results], float)
    spr = np.array(
        [c.get("spread_cm") if c.get("spread_cm") is not None else np.nan for c in cpf], float
    )
    af = np.array(
        [c.get("alt_force_pct") if c.get("alt_force_pct") is not None else np.nan for c in cpf],
        float,
    )
    alt = np.array(
        [c.get("alt_point_cm") if c.get("alt_point_cm") is not None else np.nan for c in cpf], float
    )
    right = np.array([c.get("link") == c.get("true_link") for c in cpf])
    return {
        "n": len(cpf),
        "honest_pct": 100.0 * float(np.mean(np.nan_to_num(hon) >= 0.5)),
        "median_spread_cm": float(np.nanmedian(spr)),
        "median_alt_cm": float(np.nanmedian(alt)),
        "median_alt_force_pct": float(np.nanmedian(af)),
        "right_link_pct": 100.0 * float(np.mean(right)),
    }


def paper_table(results):
    lines = [
        "| case | method | link | delay ms | point cm | est/alt cm | force % | alt force % | p1 | p2 | verdict |",  # noqa: E501 (a table row)
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(results, key=lambda x: x["name"]):
        for m in ("pinv", "cpf"):
            c = row(r, m)
            lines.append(
                "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |"
                % (
                    r["name"],
                    m,
                    c.get("link"),
                    fmt(c.get("delay_ms"), "%.0f"),
                    fmt(c.get("point_cm"), "%.3f"),
                    fmt(c.get("alt_point_cm"), "%.3f"),
                    fmt(c.get("force_pct")),
                    fmt(c.get("alt_force_pct")),
                    fmt(c.get("p1"), "%.2f"),
                    fmt(c.get("p2"), "%.2f"),
                    c.get("verdict", "-"),
                )
            )
    return lines


def build_tasks(args, paper, distal, prox, out):
    """(unique tasks (name, scenario dict, option, out), robust cases) of the
    sections and options of args."""
    tasks = []
    if "paper" in args.sections:
        tasks += [(n, d, "default", out) for n, d in paper]
    if "random" in args.sections:
        tasks += [(n, d, "default", out) for n, d in distal + prox]
    subset = paper[:2] + distal[:8] + prox[:6]
    if "options" in args.sections:
        for opt in args.options:
            if opt != "default":
                tasks += [(n, d, opt, out) for n, d in subset]
        if "paper" not in args.sections or "random" not in args.sections:
            tasks += [(n, d, "default", out) for n, d in subset]
    robust = []
    if "robust" in args.sections:
        base = paper[:2] + distal[:8]
        robust = (
            with_plant(base, "inertia105", inertia=1.05)
            + with_plant(base, "inertia110", inertia=1.10)
            + with_plant(base, "offset03j2", offset_joint=2, offset=0.3)
        )
        tasks += [(n, d, "default", out) for n, d in robust]
    seen, unique = set(), []
    for t in tasks:
        if (t[0], t[2]) not in seen:
            seen.add((t[0], t[2]))
            unique.append(t)
    return unique, robust


def count_tasks(args, n_distal, n_prox):
    """The number of simulations (by RK4 substeps per sample) and replays a
    run with these settings makes (the random points are not probed: the
    counts do not depend on them)."""
    paper = paper_cases()
    if set(args.sections) & {"random", "options", "robust"}:
        fake = random_cases_unprobed
        distal = fake(["lwr_link_4", "lwr_link_5", "lwr_link_6", "lwr_link_7"], n_distal, 11)
        prox = fake(["lwr_link_2", "lwr_link_3"], n_prox, 13)
    else:
        distal, prox = [], []
    unique, _ = build_tasks(args, paper, distal, prox, "")
    sims = {}
    for name, d, _, _ in unique:
        sims[name] = _substeps(d)
    by_substeps = {}
    for k in sims.values():
        by_substeps[str(k)] = by_substeps.get(str(k), 0) + 1
    return {"replays": len(unique), "simulations": len(sims), "by_substeps": by_substeps}


def random_cases_unprobed(links, count, seed):
    """random_cases with a placeholder point (for count_tasks only)."""
    base = base_scenario()
    cases = []
    for k in range(count):
        link = links[k % len(links)]
        d = copy.deepcopy(base)
        d["integration"] = {"substep": 0.001}  # as random_cases
        cases.append(("rand_%s_%03d" % (link.replace("lwr_", ""), k), d))
    return cases


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--quick", action="store_true", help="a few random cases per section (minutes, not tens)"
    )
    ap.add_argument(
        "--sections",
        nargs="+",
        default=["paper", "random", "options", "robust"],
        choices=["paper", "random", "options", "robust"],
    )
    ap.add_argument(
        "--options",
        nargs="+",
        choices=list(OPTIONS),
        default=list(OPTIONS),
        help="options section: which options to run (default all)",
    )
    ap.add_argument(
        "--jobs",
        type=int,
        default=default_jobs(),
        help="cases run at once, in processes (default: the cores this process may use, "
        "%(default)s); the tables do not depend on it",
    )
    ap.add_argument(
        "--plant",
        choices=["geared", "ideal"],
        default="geared",
        help="plant.model of every case (default geared, the scenarios'; ideal: the earlier plant)",
    )
    ap.add_argument(
        "--python-plant",
        action="store_true",
        help="simulate with the Python reference plant (the plant before issue 13's C++ one)",
    )
    ap.add_argument(
        "--reference-paths",
        action="store_true",
        help="the Python paths as at issue 13's start: logs written and read through the "
        "generated LCM classes one message at a time, one surface_probe process per random "
        "point (the same logs, points and tables; the baseline of bench/run_all.sh)",
    )
    ap.add_argument(
        "--count",
        action="store_true",
        help="print the number of simulations and replays of these settings as JSON, run nothing",
    )
    ap.add_argument("--out", default=str(ROOT / "out" / "accuracy"))
    args = ap.parse_args(argv)
    PLANT["model"] = args.plant
    PLANT["python"] = args.python_plant
    PLANT["reference_paths"] = args.reference_paths
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    wall0 = time.monotonic()
    out_dir = pathlib.Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    n_distal, n_prox = (8, 6) if args.quick else (100, 50)
    if args.count:
        print(json.dumps(count_tasks(args, n_distal, n_prox)))
        return 0
    pool = multiprocessing.Pool(args.jobs) if args.jobs > 1 else None
    try:
        return _run(args, out_dir, n_distal, n_prox, pool, wall0)
    finally:
        if pool is not None:
            pool.close()
            pool.join()


def _run(args, out_dir, n_distal, n_prox, pool, wall0):
    paper = paper_cases()
    if set(args.sections) & {"random", "options", "robust"}:
        distal = random_cases(
            ["lwr_link_4", "lwr_link_5", "lwr_link_6", "lwr_link_7"], n_distal, 11, pool
        )
        prox = random_cases(["lwr_link_2", "lwr_link_3"], n_prox, 13, pool)
    else:
        distal, prox = [], []  # not needed: no probe runs
    unique, robust = build_tasks(args, paper, distal, prox, str(out_dir))
    subset = paper[:2] + distal[:8] + prox[:6]  # the options section's cases
    log("%d cases on %d processes" % (len(unique), args.jobs))
    results = run_all(unique, args.jobs, pool)
    by = {(r["name"], r["option"]): r for r in results}
    report = {}
    md = [
        "# Accuracy on the simulated LWR4+ (%s plant, window %.1f-%.1f s)"
        % ((args.plant,) + WINDOW),
        "",
    ]
    if "paper" in args.sections:
        md += ["## Paper cases", ""] + paper_table([by[(n, "default")] for n, _ in paper]) + [""]
        report["paper"] = [by[(n, "default")] for n, _ in paper]
    if "random" in args.sections:
        dr = [by[(n, "default")] for n, _ in distal]
        pr = [by[(n, "default")] for n, _ in prox]
        a, b = aggregate_distal(dr), aggregate_proximal(pr)
        report["random_distal"], report["random_proximal"] = a, b
        md += [
            "## Random cases",
            "",
            "| set | measure | measured | target |",
            "|---|---|---|---|",
            "| links 4-7 (%d) | filter point error, median | %.2f cm | <= 1.5 cm |"
            % (a["n"], a["median_cm"]),
            "| | 90th percentile | %.2f cm | <= 3 cm |" % a["p90_cm"],
            "| | force error, median | %.1f %% | <= 10 %% |" % a["median_force_pct"],
            "| | right link | %.0f %% | >= 95 %% |" % a["right_link_pct"],
            "| links 2-3 (%d) | truth within max(2 cm, 2 x spread) of estimate or alternative | %.0f %% | >= 90 %% |"  # noqa: E501 (a table row)
            % (b["n"], b["honest_pct"]),
            "| | median spread | %.2f cm | (reported) |" % b["median_spread_cm"],
            "| | estimate-or-alternative error, median | %.2f cm | (reported) |"
            % b["median_alt_cm"],
            "| | force error at the matching point, median | %.1f %% | <= 15 %% |"
            % b["median_alt_force_pct"],
            "| | right link | %.0f %% | >= 95 %% |" % b["right_link_pct"],
            "",
        ]
    if "options" in args.sections:
        md += [
            "## Options (paper cases + %d distal + %d proximal random cases)"
            % (min(8, n_distal), min(6, n_prox)),
            "",
            "| option | link 6 cpf cm | link 3 est/alt cm | link 3 p1/p2 | distal median cm | proximal est/alt median cm | proximal honest % |",  # noqa: E501 (a table row)
            "|---|---|---|---|---|---|---|",
        ]
        report["options"] = {}
        for opt in ["default"] + [o for o in args.options if o != "default"]:
            rs = {n: by.get((n, opt)) for n, _ in subset}
            if any(v is None for v in rs.values()):
                continue
            l6, l3 = row(rs["paper_link6"], "cpf"), row(rs["paper_link3"], "cpf")
            a = aggregate_distal([rs[n] for n, _ in distal[:8]])
            b = aggregate_proximal([rs[n] for n, _ in prox[:6]])
            report["options"][opt] = {"link6": l6, "link3": l3, "distal": a, "proximal": b}
            md.append(
                "| %s | %s | %s | %s/%s | %.2f | %.2f | %.0f |"
                % (
                    opt,
                    fmt(l6.get("point_cm"), "%.3f"),
                    fmt(l3.get("alt_point_cm"), "%.3f"),
                    fmt(l3.get("p1")),
                    fmt(l3.get("p2")),
                    a["median_cm"],
                    b["median_alt_cm"],
                    b["honest_pct"],
                )
            )
        md.append("")
    if "robust" in args.sections:
        md += [
            "## Model error (reported, no target)",
            "",
            "| plant | link 6 cpf cm | link 6 force % | link 3 est/alt cm | distal median cm | distal p90 cm |",  # noqa: E501 (a table row)
            "|---|---|---|---|---|---|",
        ]
        report["robust"] = {}
        for suffix in ("", "_inertia105", "_inertia110", "_offset03j2"):
            rs = {n: by.get((n + suffix, "default")) for n, _ in paper[:2] + distal[:8]}
            if any(v is None for v in rs.values()):
                continue
            l6, l3 = row(rs["paper_link6"], "cpf"), row(rs["paper_link3"], "cpf")
            a = aggregate_distal([rs[n] for n, _ in distal[:8]])
            report["robust"][suffix or "nominal"] = {"link6": l6, "link3": l3, "distal": a}
            md.append(
                "| %s | %s | %s | %s | %.2f | %.2f |"
                % (
                    suffix.strip("_") or "nominal",
                    fmt(l6.get("point_cm"), "%.3f"),
                    fmt(l6.get("force_pct")),
                    fmt(l3.get("alt_point_cm"), "%.3f"),
                    a["median_cm"],
                    a["p90_cm"],
                )
            )
        md.append("")
    text = "\n".join(md)
    print(text)
    (out_dir / "accuracy.md").write_text(text + "\n")
    timing = {"wall_s": time.monotonic() - wall0, "jobs": args.jobs, "cases": []}
    timing["python_plant"] = args.python_plant
    timing["reference_paths"] = args.reference_paths
    for r in results:
        timing["cases"].append(dict(name=r["name"], option=r["option"], **r["timing"]))
    report["timing"] = timing
    (out_dir / "accuracy.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    log("wrote %s" % (out_dir / "accuracy.md"))
    log(
        "wall time %.1f s (%d cases, --jobs %d)"
        % (time.monotonic() - wall0, len(unique), args.jobs)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
