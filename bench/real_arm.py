#!/usr/bin/env python3
"""Real-arm benchmark (issue 8's targets): identification from contact-free
motion on an arm like the LWR4+, and the estimator with three models.

Per mismatch seed (each seed its own rows, never only the best):

1. The arm: config/scenarios/lwr4plus_like.yaml with plant.mismatch.seed and
   measurement.torque_bias_random.seed set to the seed (the geared plant,
   link-side torque sensors, per-link mass +-15 %, COM +-1 cm, principal
   moments +-15 % turned by up to 5 deg, offsets +-0.4 N m drifting up to
   0.1 N m/min).
2. 60 s of the contact-excite trajectory (config/excitation/lwr4plus.yaml,
   written by `contact-excite config/lwr4plus/lwr4plus.urdf`) simulated on
   it, and 20 s of a different contact-free motion (per-joint cosines) for
   `contact-identify --validate`; identify.run(..., offsets=True) writes
   DIR/contactd.yaml (its wall time is the identification time).
3. Four contactd configurations, each replaying the same simulated logs (the
   fourth, "rezeroed", is described below):
   nominal   config/lwr4plus.yaml (the URDF's model, no offsets);
   identified  DIR/contactd.yaml;
   exact     the plant's true inertials as a URDF (identify.write_urdf) and
             its true sensor offsets at the run's start in robot.torque_offset, with
             detector.base_threshold from the same recommendation rule as
             contact-identify's (identify.THRESHOLD_MARGIN x the max
             filtered |tau_pred - tau_meas| on the validation log) applied
             to the true model. Exact does not know the offsets' drift
             (up to 0.1 N m/min: 0.1 N m after 60 s), nor the noise.
4. Evaluation on motions that differ from the excitation: contact-free 60 s
   of trajectory (13) and 60 s of other per-joint cosines (residual RMS per
   joint, false detections); the paper's link-6 and link-3 pushes; random
   pushes (bench/accuracy.py's generator, 30 on links 4-7, 20 on links 2-3)
   on this arm; detection delay, release time (contact_tools.evaluate
   release_ms: from the end of the force's ramp-down to the reported end of
   the contact) and the recommended thresholds identified / exact.

The sensors' time line (measurement.sensor_clock_start): the excitation is
its first minute (clock 0-60 s; the identified offsets are their mean over
that minute, i.e. their value at 30 s), the validation log is recorded on
its own at clock 0; every evaluation run is what a user does next: the arm
holds the run's start pose for REST = 2 s (clock 60-62 s, a separate
contact-free "hold" log of the same arm, noise seed 5000 + seed + 1000 x
case, logged after SETTLE = 0.5 s of settling from the simulation's start), then
the run starts at clock 62 s (each run as if it were the first after the
identification). Four configurations replay each run:
   identified  DIR/contactd.yaml as contact-identify wrote it (offsets of
             clock 30 s, drifted by up to 0.1 N m/min x 32 s at the start);
   rezeroed  that config after `contact-identify --rezero REST_LOG` of the
             run's own rest log (offsets of clock 61 s);
   exact     the true offsets at the run's start (clock 62 s).

  python3 bench/real_arm.py [--seeds 1 2 3] [--jobs N] [--quick] [--out DIR]

--quick: one seed, 8 + 4 random pushes, 30 s contact-free runs. --tiny (for
the test): 12 s excitation, 4 s runs, 1 + 1 pushes, paper pushes shortened.
Writes DIR/real_arm.{md,json} (default out/real_arm); takes contactd from
$CONTACT_BUILD_DIR (default build/).
"""

import argparse
import json
import math
import multiprocessing
import os
import pathlib
import shutil
import subprocess
import sys
import time

import numpy as np
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
sys.path.insert(0, str(ROOT / "bench"))
import accuracy  # noqa: E402

from contact_tools import evaluate, identify, logdata, realarm  # noqa: E402

BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR", ROOT / "build")).resolve()
CONTACTD = BUILD / "daemon" / "contactd"
SCENARIOS = ROOT / "config" / "scenarios"
EXCITATION = realarm.EXCITATION
#: The excitation played (--excitation).
EXCITATION_FILE = [EXCITATION]
CONFIG = ROOT / "config" / "lwr4plus.yaml"
URDF = ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"
CONFIGS = ("nominal", "identified", "rezeroed", "exact")
#: s, the rest before every evaluation run (contact-identify --rezero) ...
REST = 2.0
#: ... logged after this settling time (s) of the simulated arm placed at rest.
SETTLE = 0.5

#: The second contact-free evaluation motion (the first is trajectory (13)).
OTHER_MOTION = {
    "type": "cosine",
    "q0": [0.3, 0.4, -0.2, 1.2, 0.3, -0.4, 0.5],
    "amplitude": [0.25, 0.2, 0.3, 0.2, 0.35, 0.3, 0.4],
    "omega": [0.6, 0.8, 1.0, 0.7, 1.2, 0.9, 1.1],
}


def log(msg):
    print("real_arm: " + msg, file=sys.stderr, flush=True)


# ------------------------------------------------------------------ sizes


def sizes(args):
    if args.tiny:
        return {
            "excite": 12.0,
            "validate": 4.0,
            "free": 4.0,
            "distal": 1,
            "prox": 1,
            "short": True,
            "window": [2.0, 2.3],
        }
    if args.quick:
        return {"excite": 60.0, "validate": 20.0, "free": 30.0, "distal": 8, "prox": 4}
    return {"excite": 60.0, "validate": 20.0, "free": 60.0, "distal": 30, "prox": 20}


# ------------------------------------------------------------------ cases


like_dict = realarm.like_dict
arm = realarm.arm
motion_case = realarm.motion


def eval_cases(seed, size, distal, prox):
    """(name, kind, dict) of one seed: contact-free, paper and random pushes.
    Each run's sensor clock starts at the excitation's end + REST."""
    cases = [
        ("free_paper", "free", motion_case(seed, {"type": "paper"}, size["free"], 2000 + seed)),
        ("free_other", "free", motion_case(seed, OTHER_MOTION, size["free"], 3000 + seed)),
    ]
    for name in ("paper_link6", "paper_link3"):
        d = arm(yaml.safe_load((SCENARIOS / (name + ".yaml")).read_text()), seed)
        if size.get("short"):
            d["force"].update(onset=0.5, ramp=0.2, end=2.5)
            d["duration"] = 3.5
        cases.append((name, "push", d))
    for name, d in distal + prox:
        d = arm(d, seed)
        d["seed"] = int(d["seed"]) + 100000 * seed
        if size.get("short"):
            d["force"].update(onset=0.5, ramp=0.2, end=2.5)
            d["duration"] = 3.5
        cases.append((name, "push", d))
    for _, _, d in cases:
        d["measurement"]["sensor_clock_start"] = float(size["excite"]) + REST
    return cases


def rest_case(seed, size, d, index):
    """The rest before run d: the same arm holding d's start pose for REST s,
    contact-free, on the sensor clock just before d's start."""
    sc = realarm.scn.scenario_from_dict(d, str(SCENARIOS), name="run")
    q0 = realarm.scn.build_trajectory(sc.trajectory, len(sc.trajectory.q0) or 7).evaluate(0.0)[0]
    r = realarm.motion(seed, {"type": "hold", "q0": [float(v) for v in q0]}, SETTLE + REST, 0)
    r["seed"] = 5000 + seed + 1000 * index
    r["measurement"]["sensor_clock_start"] = float(size["excite"]) - SETTLE
    return r


# ------------------------------------------------------------------ running


simulate = realarm.simulate


def replay(config, sim_log, est_log):
    subprocess.run(
        [
            str(CONTACTD),
            "--config",
            str(config),
            "--replay",
            str(sim_log),
            "--output",
            str(est_log),
            "--force",
            "--quiet",
        ],
        check=True,
    )


def exact_threshold(model, pi_true, offset, val_log, cfg):
    """contact-identify's recommendation rule (identify.recommended_threshold:
    contactd's residual on the raw validation log, less the noise k_sigma
    covers, with the margin and floor) applied to the true model; and the
    RMS torque prediction error of the true model on the filtered log."""
    n = model.nv
    v_s = float(((cfg.get("observer") or {}).get("friction") or {}).get("smoothing_velocity", 0.01))
    t, q, qd, tau = identify.read_joint_log(val_log, n, cfg)
    s = identify.preprocess(
        t,
        q,
        qd,
        tau,
        identify.DEFAULT_CUTOFF,
        identify.DEFAULT_RATE,
        log_index=0,
        smoothing_velocity=v_s,
    )
    z = np.zeros(n)
    params = identify.Params(pi_true, z, z.copy(), np.asarray(offset, float), v_s)
    err = identify.predict(model, params, s.q, s.qd, s.qdd, s.coulomb) - s.tau
    thr, _ = identify.recommended_threshold(model, params, cfg, [(t, q, qd, tau)])
    return thr, identify.rms(err)


def prepare_seed(task):
    """Phase 1 of a seed: excitation and validation logs, identification,
    the exact model's URDF and config. Returns a dict (JSON-safe)."""
    seed, size, out_dir = task
    out_dir = pathlib.Path(out_dir)
    clock = float(size["excite"]) + REST  # the sensor clock at each run's start
    sd = out_dir / ("seed%d" % seed)
    sd.mkdir(parents=True, exist_ok=True)
    exc = simulate(
        "excite",
        realarm.excitation(seed, size["excite"], EXCITATION_FILE[0]),
        sd / "sim" / "excite.lcmlog",
    )
    val = simulate(
        "validate", realarm.validation(seed, size["validate"]), sd / "sim" / "validate.lcmlog"
    )
    id_dir = sd / "identified"
    report, id_wall = realarm.identify_arm(exc, val, id_dir, CONFIG)

    # The exact model: the plant's bodies and its offsets at the runs' start.
    sim, pi_true, _ = realarm.true_model(seed)
    true_start = sim.bias + sim.bias_drift * clock
    _, cfg = identify.load_config(CONFIG)
    model = identify.build_model(URDF, cfg)
    ex_dir = sd / "exact"
    ex_dir.mkdir(exist_ok=True)
    identify.write_urdf(URDF, ex_dir / "exact.urdf", model, pi_true)
    # The validation log is at clock 0: its threshold with the offsets of then.
    thr_exact, rms_exact = exact_threshold(model, pi_true, sim.bias, val, cfg)
    edits = {
        ("robot", "urdf"): str((ex_dir / "exact.urdf").resolve()),
        ("robot", "torque_offset"): [round(float(v), 6) for v in true_start],
        ("detector", "base_threshold"): [round(float(v), 4) for v in thr_exact],
    }
    text, missing = identify.edit_yaml_text(CONFIG.read_text(), edits)
    if missing:
        raise RuntimeError("config/lwr4plus.yaml: keys not found: %s" % missing)
    header = (
        "# contactd configuration of the EXACT model (bench/real_arm.py): the plant's true\n"
        "# inertials, its torque offsets at the runs' start (not their drift),\n"
        "# base_threshold from contact-identify's rule on the true model.\n"
    )
    (ex_dir / "contactd.yaml").write_text(header + text)
    return {
        "seed": seed,
        "identification_s": id_wall,
        "identify_elapsed_s": report["elapsed_s"],
        "identification_cpu_s": report["cpu_s"],
        "configs": {
            "nominal": str(CONFIG),
            "identified": str(id_dir / "contactd.yaml"),
            "exact": str(ex_dir / "contactd.yaml"),
        },
        "thresholds": {
            "identified": report["recommended_base_threshold"],
            "exact": thr_exact.tolist(),
        },
        "validation_rms": {
            "nominal": report.get("rms_error_validation", {}).get("before"),
            "identified": report.get("rms_error_validation", {}).get("after"),
            "exact": rms_exact.tolist(),
        },
        "offsets": {
            "true_t0": sim.bias.tolist(),
            "true_run_start": true_start.tolist(),
            "run_start_clock_s": clock,
            "true_drift_per_min": (sim.bias_drift * 60.0).tolist(),
            "identified": report["torque_offsets"]["value"],
        },
        "condition_number": report["condition_number"],
        "outlier_spans": report["outlier_spans_excluded"],
    }


def detection_episodes(detected):
    d = np.asarray(detected, dtype=bool).astype(int)
    return int(np.count_nonzero(np.diff(np.concatenate([[0], d])) == 1))


def score(kind, data):
    """Metrics of one estimated log."""
    if kind == "free":
        cpf = data.cpf
        det = cpf.num_contacts > 0 if cpf is not None else np.zeros(0, bool)
        res = data.residual
        return {
            "detections": int(np.count_nonzero(det)),
            "episodes": detection_episodes(det),
            "residual_in_contact": int(np.count_nonzero(res.in_contact)),
            "residual_rms": np.sqrt(np.mean(res.residual**2, axis=0)).tolist(),
            "residual_max": np.max(np.abs(res.residual), axis=0).tolist(),
            "samples": int(len(res)),
        }
    rows = evaluate.evaluate_log(data, window=tuple(accuracy.WINDOW))
    out = {m: evaluate._json_safe(r) for m, r in zip(evaluate.METHODS, rows)}
    for m, r in zip(evaluate.METHODS, rows):
        rel = r.get("release_ms")
        out[m]["latched"] = bool(rel is not None and math.isinf(rel))
    out["honest"] = accuracy.honest_share(data)
    return out


def eval_job(task):
    """Phase 2: one case of one seed: its rest log, the re-zeroed config, the four
    configurations."""
    seed, name, kind, d, rest, configs, out_dir = task
    sd = pathlib.Path(out_dir) / ("seed%d" % seed)
    sim_log = simulate(name, d, sd / "sim" / (name + ".lcmlog"))
    rest_log = simulate(name + "_rest", rest, sd / "sim" / (name + "_rest.lcmlog"), SETTLE)
    rz_dir = sd / "rezero" / name
    rz = identify.rezero([rest_log], configs["identified"], rz_dir, log=lambda m: None)
    configs = {**configs, "rezeroed": str(rz_dir / "contactd.yaml")}
    result = {
        "seed": seed,
        "name": name,
        "kind": kind,
        "by_config": {},
        "rezero_offset": rz["offset"],
        "rezero_std": rz["offset_std"],
    }
    for cfg_name in CONFIGS:
        est = sd / "est" / cfg_name / (name + ".lcmlog")
        est.parent.mkdir(parents=True, exist_ok=True)
        replay(configs[cfg_name], sim_log, est)
        data = logdata.read_log(str(est))
        result["by_config"][cfg_name] = score(kind, data)
        os.remove(est)
    if name.startswith("rand_") or name.startswith("free_"):
        os.remove(sim_log)  # bounded disk use; the excitation and paper logs stay
        os.remove(rest_log)
    return result


def _eval_indexed(item):
    i, task = item
    return i, eval_job(task)


def _prep_indexed(item):
    i, task = item
    return i, prepare_seed(task)


def run_tasks(fn_indexed, tasks, pool, what):
    t0 = time.time()
    results = [None] * len(tasks)
    it = (
        pool.imap_unordered(fn_indexed, enumerate(tasks))
        if pool is not None
        else map(fn_indexed, enumerate(tasks))
    )
    for k, (i, r) in enumerate(it, 1):
        results[i] = r
        if k % 10 == 0 or k == len(tasks):
            log("%s: %d / %d (%.0f s)" % (what, k, len(tasks), time.time() - t0))
    return results


# ------------------------------------------------------------------ aggregation


def _nan(x):
    return np.nan if x is None else float(x)


def aggregate(prep, results, n_distal):
    """Per configuration: the figures of the targets."""
    frees = [r for r in results if r["kind"] == "free"]
    pushes = [r for r in results if r["kind"] == "push"]
    by = {r["name"]: r for r in results}
    out = {}
    for c in CONFIGS:
        f = [r["by_config"][c] for r in frees]
        rms = np.sqrt(
            np.sum([np.array(x["residual_rms"]) ** 2 * x["samples"] for x in f], axis=0)
            / sum(x["samples"] for x in f)
        )
        a = {
            "free_detections": int(sum(x["detections"] for x in f)),
            "free_episodes": int(sum(x["episodes"] for x in f)),
            "free_detections_by_run": {r["name"]: r["by_config"][c]["detections"] for r in frees},
            "free_residual_rms": rms.tolist(),
            "free_residual_max": np.max([x["residual_max"] for x in f], axis=0).tolist(),
        }
        l6 = by["paper_link6"]["by_config"][c]["cpf"]
        l3 = by["paper_link3"]["by_config"][c]["cpf"]
        a["link6_point_cm"] = l6.get("point_cm")
        a["link6_force_pct"] = l6.get("force_pct")
        a["link3_alt_cm"] = l3.get("alt_point_cm")
        a["link3_alt_force_pct"] = l3.get("alt_force_pct")
        distal = [r for r in pushes if r["name"].startswith("rand_") and _distal(r["name"])]
        prox = [r for r in pushes if r["name"].startswith("rand_") and not _distal(r["name"])]
        pt = np.array([_nan(r["by_config"][c]["cpf"].get("point_cm")) for r in distal])
        right = [
            r["by_config"][c]["cpf"].get("link") == r["by_config"][c]["cpf"].get("true_link")
            for r in distal
        ]
        a["distal_n"] = len(distal)
        a["distal_median_cm"] = float(np.nanmedian(pt)) if np.any(np.isfinite(pt)) else None
        a["distal_p90_cm"] = float(np.nanpercentile(pt, 90)) if np.any(np.isfinite(pt)) else None
        a["distal_right_link_pct"] = 100.0 * float(np.mean(right)) if right else None
        hon = [r["by_config"][c]["honest"] for r in prox]
        a["proximal_n"] = len(prox)
        a["proximal_honest_pct"] = (
            100.0 * float(np.mean(np.nan_to_num(hon) >= 0.5)) if hon else None
        )
        delays = [_nan(r["by_config"][c]["cpf"].get("delay_ms")) for r in pushes]
        rel = []
        latched = 0
        undetected = 0
        for r in pushes:
            row = r["by_config"][c]["cpf"]
            if row.get("latched"):
                latched += 1
                rel.append(np.inf)
            elif row.get("release_ms") is None:
                undetected += 1
            else:
                rel.append(float(row["release_ms"]))
        a["delays_ms"] = delays
        a["delay_mean_ms"] = float(np.nanmean(delays)) if np.any(np.isfinite(delays)) else None
        a["delay_max_ms"] = float(np.nanmax(delays)) if np.any(np.isfinite(delays)) else None
        a["undetected_pushes"] = int(np.count_nonzero(~np.isfinite(delays)))
        a["release_max_ms"] = float(np.max(rel)) if rel else None
        a["release_median_ms"] = float(np.median(rel)) if rel else None
        a["latched_pushes"] = latched
        a["pushes"] = len(pushes)
        out[c] = a
    return out


def _distal(name):
    return any(name.startswith("rand_link_%d" % k) for k in (4, 5, 6, 7))


def targets(prep, agg):
    """Rows: name, target text, values (per configuration), pass (of the
    re-zeroed identified model, the user's workflow) and pass_identified
    (without re-zeroing)."""
    rows = []
    ex = agg["exact"]

    def add(name, text, key, ok, fmt="%.3f", values=None):
        vals = values or {c: agg[c].get(key) for c in CONFIGS}

        def ok_of(c):
            return bool(ok(vals[c])) if vals.get(c) is not None else False

        rows.append(
            {
                "name": name,
                "target": text,
                "values": vals,
                "fmt": fmt,
                "pass": ok_of("rezeroed"),
                "pass_identified": ok_of("identified"),
            }
        )

    add("contact-free detections", "0 samples", "free_detections", lambda v: v == 0, "%d")
    rr = {
        c: float(np.max(np.array(agg[c]["free_residual_rms"]) / np.array(ex["free_residual_rms"])))
        for c in CONFIGS
    }
    add("residual RMS / exact, worst joint", "<= 1.2", None, lambda v: v <= 1.2, "%.2f", rr)
    add("link 6 point", "<= 0.2 cm", "link6_point_cm", lambda v: v <= 0.2)
    add("link 6 force", "<= 2 %", "link6_force_pct", lambda v: v <= 2.0, "%.2f")
    add("link 3 truth to nearest mode", "<= 1 cm", "link3_alt_cm", lambda v: v <= 1.0)
    add("link 3 force", "<= 10 %", "link3_alt_force_pct", lambda v: v <= 10.0, "%.2f")
    med_t = None if ex["distal_median_cm"] is None else 1.2 * ex["distal_median_cm"]
    p90_t = None if ex["distal_p90_cm"] is None else 1.5 * ex["distal_p90_cm"]
    add(
        "links 4-7 median (%d)" % ex["distal_n"],
        "<= 1.2 x exact = %s cm" % ("n/a" if med_t is None else "%.3f" % med_t),
        "distal_median_cm",
        lambda v: med_t is not None and v <= med_t + 1e-12,
    )
    add(
        "links 4-7 p90",
        "<= 1.5 x exact = %s cm" % ("n/a" if p90_t is None else "%.3f" % p90_t),
        "distal_p90_cm",
        lambda v: p90_t is not None and v <= p90_t + 1e-12,
    )
    add("links 4-7 right link", ">= 98 %", "distal_right_link_pct", lambda v: v >= 98.0, "%.0f")
    add(
        "links 2-3 truth within max(2 cm, 2 spread) (%d)" % ex["proximal_n"],
        ">= 90 %",
        "proximal_honest_pct",
        lambda v: v >= 90.0,
        "%.0f",
    )
    add(
        "release, worst of %d pushes" % ex["pushes"],
        "<= 100 ms",
        "release_max_ms",
        lambda v: v <= 100.0,
        "%.0f",
    )
    d_t = None if ex["delay_mean_ms"] is None else ex["delay_mean_ms"] + 10.0
    add(
        "detection delay, mean",
        "<= exact + 10 = %s ms" % ("n/a" if d_t is None else "%.1f" % d_t),
        "delay_mean_ms",
        lambda v: d_t is not None and v <= d_t,
        "%.1f",
    )
    thr_id = np.array(prep["thresholds"]["identified"])
    thr_ex = np.array(prep["thresholds"]["exact"])
    add(
        "recommended threshold / exact, worst joint",
        "<= 1.5",
        None,
        lambda v: v <= 1.5,
        "%.2f",
        {
            "nominal": None,
            "identified": float(np.max(thr_id / thr_ex)),
            "rezeroed": float(np.max(thr_id / thr_ex)),
            "exact": 1.0,
        },
    )
    add(
        "identification wall time",
        "<= 60 s",
        None,
        lambda v: v <= 60.0,
        "%.1f",
        {
            "nominal": None,
            "identified": prep["identification_s"],
            "rezeroed": prep["identification_s"],
            "exact": None,
        },
    )
    return rows


def _f(v, fmt):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    if isinstance(v, float) and math.isinf(v):
        return "never"
    return fmt % v


def seed_table(seed, prep, agg, rows, markdown, rezero_example):
    head = [
        "target",
        "bound",
        "nominal",
        "identified",
        "id. + re-zero",
        "exact",
        "identified",
        "id. + re-zero",
    ]
    cells = [
        [
            r["name"],
            r["target"],
            *(_f(r["values"][c], r["fmt"]) for c in CONFIGS),
            "PASS" if r["pass_identified"] else "FAIL",
            "PASS" if r["pass"] else "FAIL",
        ]
        for r in rows
    ]
    title = "seed %d (mismatch and offset draw %d)" % (seed, seed)
    if markdown:
        lines = ["## " + title, "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(c) + " |" for c in cells]
    else:
        widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(head)]
        lines = [title, "  ".join(h.ljust(w) for h, w in zip(head, widths))]
        lines.append("  ".join("-" * w for w in widths))
        lines += ["  ".join(x.ljust(w) for x, w in zip(c, widths)) for c in cells]
    lines.append("")
    j = ", ".join
    lines.append(
        "per joint: residual RMS contact-free [N m] nominal %s; identified %s;"
        " identified + re-zero %s; exact %s"
        % tuple(j("%.3f" % v for v in agg[c]["free_residual_rms"]) for c in CONFIGS)
    )
    lines.append(
        "recommended base_threshold [N m] identified %s; exact %s"
        % (
            j("%.3f" % v for v in prep["thresholds"]["identified"]),
            j("%.3f" % v for v in prep["thresholds"]["exact"]),
        )
    )
    lines.append(
        "torque offsets [N m] true at clock 0 %s; identified %s; true at the runs' start"
        " (clock %.0f s) %s; re-zeroed (paper link-6 run) %s; true drift %s N m/min"
        % (
            j("%.3f" % v for v in prep["offsets"]["true_t0"]),
            j("%.3f" % v for v in prep["offsets"]["identified"]),
            prep["offsets"]["run_start_clock_s"],
            j("%.3f" % v for v in prep["offsets"]["true_run_start"]),
            j("%.3f" % v for v in rezero_example),
            j("%.3f" % v for v in prep["offsets"]["true_drift_per_min"]),
        )
    )
    lines.append(
        "contact-free detections by run (nominal / identified / re-zeroed / exact): "
        + "; ".join(
            "%s %s"
            % (
                name,
                " / ".join(str(agg[c]["free_detections_by_run"][name]) for c in CONFIGS),
            )
            for name in agg["exact"]["free_detections_by_run"]
        )
    )
    lines.append(
        "pushes: latched (never released) nominal / identified / re-zeroed / exact %s;"
        " undetected %s; "
        "release median %s ms; delay max %s ms"
        % (
            " / ".join(str(agg[c]["latched_pushes"]) for c in CONFIGS),
            " / ".join(str(agg[c]["undetected_pushes"]) for c in CONFIGS),
            " / ".join(_f(agg[c]["release_median_ms"], "%.0f") for c in CONFIGS),
            " / ".join(_f(agg[c]["delay_max_ms"], "%.0f") for c in CONFIGS),
        )
    )
    lines.append(
        "identification: %.1f s wall (contact-identify's own %.1f s), %.1f s CPU, "
        "condition number %.1f"
        % (
            prep["identification_s"],
            prep["identify_elapsed_s"],
            prep["identification_cpu_s"],
            prep["condition_number"],
        )
    )
    if markdown:
        lines = lines[:-6] + ["- " + x for x in lines[-6:]]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ main


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="mismatch seeds")
    ap.add_argument("--quick", action="store_true", help="one seed, 8 + 4 random pushes")
    ap.add_argument("--tiny", action="store_true", help="the test's size (seconds, not minutes)")
    ap.add_argument("--jobs", type=int, default=accuracy.default_jobs(), help="processes")
    ap.add_argument(
        "--excitation",
        default=str(EXCITATION),
        help="contact-excite coefficients YAML (default config/excitation/lwr4plus.yaml)",
    )
    ap.add_argument("--out", default=str(ROOT / "out" / "real_arm"))
    args = ap.parse_args(argv)
    EXCITATION_FILE[0] = pathlib.Path(args.excitation).resolve()
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    for path, what in ((CONTACTD, "contactd"), (accuracy.PROBE, "surface_probe")):
        if not path.is_file():
            ap.error("%s not found at %s (build, or set CONTACT_BUILD_DIR)" % (what, path))
    seeds = args.seeds[:1] if (args.quick or args.tiny) else args.seeds
    size = sizes(args)
    if "window" in size:  # the short pushes of --tiny end at 2.5 s
        accuracy.WINDOW = tuple(size["window"])
    out_dir = pathlib.Path(args.out)
    if out_dir.exists():
        shutil.rmtree(out_dir / "est", ignore_errors=True)
    out_dir.mkdir(parents=True, exist_ok=True)
    wall0 = time.monotonic()
    pool = multiprocessing.Pool(args.jobs) if args.jobs > 1 else None
    try:
        log("seeds %s: excitation, validation, identification" % seeds)
        preps = run_tasks(
            _prep_indexed, [(s, size, str(out_dir)) for s in seeds], pool, "identification"
        )
        distal = accuracy.random_cases(
            ["lwr_link_4", "lwr_link_5", "lwr_link_6", "lwr_link_7"], size["distal"], 11, pool
        )
        prox = accuracy.random_cases(["lwr_link_2", "lwr_link_3"], size["prox"], 13, pool)
        tasks = []
        for prep in preps:
            for i, (name, kind, d) in enumerate(eval_cases(prep["seed"], size, distal, prox)):
                rest = rest_case(prep["seed"], size, d, i)
                tasks.append((prep["seed"], name, kind, d, rest, prep["configs"], str(out_dir)))
        log("%d cases x %d configurations on %d processes" % (len(tasks), len(CONFIGS), args.jobs))
        results = run_tasks(_eval_indexed, tasks, pool, "cases")
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    report = {"seeds": seeds, "size": size, "per_seed": {}}
    md = [
        "# Real arm: identification on an arm like the LWR4+",
        "",
        "bench/real_arm.py: per seed, 60 s contact-excite trajectory -> contact-identify "
        "--offsets --validate (20 s other motion) -> before every run a 2 s rest at its start "
        "pose -> contactd with the nominal, the identified (as identified: offsets of the "
        "excitation's mid-minute), the identified re-zeroed on the run's rest log "
        "(contact-identify --rezero) and the exact model (true offsets at the run's start). "
        "Every run starts 62 s into the sensors' time line (the excitation is its first minute). "
        "PASS/FAIL columns: identified without and with re-zeroing.",
        "",
    ]
    text = []
    for prep in preps:
        seed = prep["seed"]
        rs = [r for r in results if r["seed"] == seed]
        agg = aggregate(prep, rs, size["distal"])
        rows = targets(prep, agg)
        report["per_seed"][str(seed)] = {
            **prep,
            "configs": {
                c: {
                    **agg[c],
                    "file": prep["configs"].get(
                        c, "per run: seed%d/rezero/RUN/contactd.yaml" % seed
                    ),
                }
                for c in CONFIGS
            },
            "targets": rows,
            "cases": rs,
        }
        ex = next((r["rezero_offset"] for r in rs if r["name"] == "paper_link6"), [])
        text.append(seed_table(seed, prep, agg, rows, False, ex))
        md.append(seed_table(seed, prep, agg, rows, True, ex))
    wall = time.monotonic() - wall0
    md.append("Wall time %.0f s (--jobs %d)." % (wall, args.jobs))
    print("\n".join(text))
    (out_dir / "real_arm.md").write_text("\n".join(md) + "\n")
    (out_dir / "real_arm.json").write_text(
        json.dumps(evaluate._json_safe(report), indent=1, default=str) + "\n"
    )
    log("wrote %s (%.0f s wall, --jobs %d)" % (out_dir / "real_arm.md", wall, args.jobs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
