"""The detector's model-error term and release rule, on and off (issue 8, section 4).

On the geared plant of config/scenarios/geared_contact_free.yaml (seeded
per-link mismatch, torque-sensor offsets and their drift), for each mismatch
seed:

1. a contact-excite trajectory (10 s period, 5 harmonics, a short
   optimisation: 2 starts of 3 iterations, condition number about 80), played by the
   geared plant for 60 s (6 periods); the first 10 s of the same run are the
   short excitation;
2. contact-identify (--offsets) on the 60 s and on the 10 s log, and on a
   separate 3 s run (the least data identify accepts), validated on
   a contact-free motion that differs from the excitation: the paper's
   trajectory (13) for 30 s;
3. contactd --replay (particle filter off: only detection is measured) of
   that contact-free motion and of the paper's link-6 push (20 N, 2.0-10.0 s,
   ramps 0.2 s) on the same plant, with: the nominal model (defaults), the
   exact model (the plant's own inertias and offsets at t = 0, threshold from
   the same recommendation procedure), and each identified model with the
   model-error term off (detector.model_error "") and on (k_model 3).

Printed per seed and configuration: samples and onsets of false detection on
the contact-free motion, the push's detection delay (first contact sample
after the onset) and release delay (end of the last contact after the end of
the ramp-down), the largest threshold and the largest k_model * sigma_model
on joints 1-7. Logs and identified models are kept under --out (reused when
present: delete the folder to start afresh).

    python bench/model_error.py [--seeds 7 8 9] [--out out/model_error]

Finding (seeds 7-9): after 60 s and 10 s sigma_model is far below the
noise (<= 0.003 N m), so the term changes nothing measurable. After 3 s the
least-squares base parameters with their offsets predict the validation
motion to 0.038 N m RMS on joint 2, which sigma_model (0.039 N m at most)
describes, but the written physically consistent model is off by 0.59-0.66
N m there: identify.consistent_parameters weights each base parameter by
its own std, not by the covariance, and the offsets are not re-fitted
after it, so the projection leaves combinations the data fix well (joint 2's
gravity terms against its offset). The recommended threshold (0.77-0.87 N m
on joint 2) then covers that error; sigma_model does not. That was the
rule before (--projection diagonal --no-refit reproduce it). Now the
projection is whitened by the base-parameter covariance and friction /
offsets are refitted after it: after 3 s joint 2's validation RMS is
0.039 / 0.041 / 0.038 N m (seeds 7 / 8 / 9), 1.04 / 1.10 / 1.04 x the
least-squares fit's on the worst joint, and the recommended threshold is
0.05 N m on every joint (the exact model's). Seed 7, 3 s, the ratio with
each part alone: covariance without refit 16.2, own std with refit 3.8.
"""

import argparse
import dataclasses
import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from contact_tools import contract, excite, identify, logdata, scenario, sim  # noqa: E402

CONFIG = ROOT / "config" / "lwr4plus.yaml"
URDF = ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"
GEARED = ROOT / "config" / "scenarios" / "geared_contact_free.yaml"
PUSH = ROOT / "config" / "scenarios" / "paper_link6.yaml"
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR") or ROOT / "build")


class Periodic:
    """A FourierTrajectory as contact-sim's trajectory interface (evaluate(t) -> (n,) x 3)."""

    def __init__(self, traj):
        self.traj = traj

    def evaluate(self, t):
        q, qd, qdd = self.traj.evaluate(np.array([t % self.traj.period]))
        return q[0], qd[0], qdd[0]

    def position(self, t):
        return self.traj.evaluate(np.asarray(t, dtype=float) % self.traj.period)[0]


def write_samples(path, samples, t_end=None):
    w = logdata.LogWriter(path)
    for s in samples:
        if t_end is not None and s.t > t_end + 1e-9:
            break
        u = 1_000_000 + int(round(s.t * 1e6))
        w.publish(
            contract.JOINT_STATE,
            u,
            contract.encode_joint_state_v2(u, s.q, s.v, s.tau_meas, 3, s.index + 1),
        )
    w.close()


def geared(seed, duration=None, force_from=None):
    sc = scenario.load_scenario(GEARED)
    mis = dataclasses.replace(sc.plant.mismatch, seed=seed)
    sc = dataclasses.replace(sc, plant=dataclasses.replace(sc.plant, mismatch=mis))
    if force_from is not None:
        push = scenario.load_scenario(force_from)
        sc = dataclasses.replace(
            sc, force=push.force, duration=push.duration, trajectory=push.trajectory
        )
    if duration is not None:
        sc = dataclasses.replace(sc, duration=duration)
    return sc


def simulate(path, sc, trajectory=None, also=None):
    """Run sc (optionally with another trajectory) and write its JOINT_STATE log."""
    s = sim.Simulation(sc)
    if trajectory is not None:
        s.trajectory = trajectory
        s.controller.trajectory = trajectory
    samples = list(s.samples())
    write_samples(path, samples)
    if also:
        for p, t_end in also:
            write_samples(p, samples, t_end)
    return s


def contactd_config(base_cfg_path, out_path, changes):
    """A copy of a config with key changes {(section, key): value}, paths absolute."""
    base_cfg_path = pathlib.Path(base_cfg_path)
    cfg = yaml.safe_load(base_cfg_path.read_text())
    cfg["robot"]["urdf"] = str((base_cfg_path.parent / cfg["robot"]["urdf"]).resolve())
    me = (cfg.get("detector") or {}).get("model_error")
    if me:
        cfg["detector"]["model_error"] = str((base_cfg_path.parent / me).resolve())
    cfg["cpf"]["enabled"] = False
    for (sec, key), v in changes.items():
        cfg.setdefault(sec, {})[key] = v
    pathlib.Path(out_path).write_text(yaml.safe_dump(cfg, sort_keys=False))
    return out_path


def replay(cfg, log, out):
    subprocess.run(
        [
            str(BUILD / "daemon" / "contactd"),
            "--config",
            str(cfg),
            "--replay",
            str(log),
            "--output",
            str(out),
            "--no-copy-input",
            "--force",
        ],
        check=True,
        capture_output=True,
        timeout=1800,
    )
    return logdata.read_log(out).residual


def intervals(flag, t):
    """[(t_start, t_end)] of the runs of True."""
    d = np.diff(np.concatenate([[0], flag.astype(int), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return [(t[a], t[b]) for a, b in zip(starts, ends)]


def measure(res_free, res_push, force):
    t0 = res_free.utime[0]
    tf = (res_free.utime - t0) * 1e-6
    free = res_free.in_contact.astype(bool)
    tp = (res_push.utime - res_push.utime[0]) * 1e-6
    push = res_push.in_contact.astype(bool)
    runs = intervals(push, tp)
    after = [r for r in runs if r[1] >= force.onset]
    delay = (after[0][0] - force.onset) * 1e3 if after else float("nan")
    release = (after[-1][1] - force.end) * 1e3 if after else float("nan")
    before = sum(1 for r in runs if r[1] < force.onset)
    return {
        "false_samples": int(free.sum()),
        "false_onsets": len(intervals(free, tf)),
        "push_onsets": len(after),
        "push_false_onsets_before": before,
        "delay_ms": delay,
        "release_ms": release,
        "thr_max": np.max(res_free.threshold, axis=0).round(3).tolist(),
    }


def run_seed(seed, out, log, projection="covariance", refit=True):
    import pinocchio as pin

    d = out / f"seed{seed}"
    d.mkdir(parents=True, exist_ok=True)
    model = pin.buildModelFromUrdf(str(URDF))
    exc_yaml = out / "excitation.yaml"
    if not exc_yaml.exists():
        log("optimising the excitation (contact-excite, 2 short starts)")
        traj, cond = excite.optimise(model, period=10.0, harmonics=5, restarts=2, maxiter=3, seed=3)
        exc_yaml.write_text(yaml.safe_dump(traj.to_dict()))
        log(f"  condition number {cond:.1f}")
    traj = excite.FourierTrajectory.from_yaml(exc_yaml)
    exc60, exc10, exc3 = d / "excite60.lcm", d / "excite10.lcm", d / "excite3.lcm"
    free, push = d / "free_paper30.lcm", d / "push_link6.lcm"
    t_sim = time.perf_counter()
    if not exc60.exists():
        log(f"seed {seed}: simulating 60 s of excitation")
        s = simulate(exc60, geared(seed, 60.0), Periodic(traj), also=[(exc10, 10.0)])
    else:
        s = sim.Simulation(geared(seed, 1.0))
    if not exc3.exists():
        log(f"seed {seed}: simulating 3 s of excitation")
        simulate(exc3, geared(seed, 3.0), Periodic(traj))
    if not free.exists():
        log(f"seed {seed}: simulating 30 s of the paper's trajectory, contact-free")
        simulate(free, geared(seed, 30.0))
    push_sc = geared(seed, force_from=PUSH)
    if not push.exists():
        log(f"seed {seed}: simulating the link-6 push")
        simulate(push, push_sc)
    log(f"  simulation {time.perf_counter() - t_sim:.0f} s")

    # Exact model: the plant's inertias and its offsets at t = 0.
    pi_true = np.concatenate(
        [s.plant.model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    )
    exact_dir = d / "exact"
    exact_dir.mkdir(exist_ok=True)
    identify.write_urdf(URDF, exact_dir / "exact.urdf", model, pi_true)
    cfg0 = yaml.safe_load(CONFIG.read_text())
    bias = s.torque_bias(0.0)
    exact_params = identify.Params(pi_true, np.zeros(7), np.zeros(7), bias, 0.01)
    t, q, qd, tau = identify.read_joint_log(free, 7, cfg0)
    thr_exact, _ = identify.recommended_threshold(model, exact_params, cfg0, [(t, q, qd, tau)])

    ident = {}
    old_thr = {}
    for name, logs in (("id60", [exc60]), ("id10", [exc10]), ("id3", [exc3])):
        od = d / name
        if not (od / "report.json").exists():
            log(f"seed {seed}: contact-identify {name}")
            identify.run(
                [str(x) for x in logs],
                str(CONFIG),
                str(od),
                validate=[str(free)],
                offsets=True,
                log=lambda *_: None,
                projection=projection,
                refit=refit,
            )
        ident[name] = json.loads((od / "report.json").read_text())
        # The recommendation before issue 8: 1.5 x max |tau_pred - tau_meas| of the
        # filtered validation torques, with the identified parameters.
        idm = pin.buildModelFromUrdf(str(od / "identified.urdf"))
        prm = identify.Params(
            identify.nominal_parameters(idm),
            np.zeros(7),
            np.zeros(7),
            np.array(ident[name]["torque_offsets"]["value"]),
            0.01,
        )
        sv = identify.preprocess(t, q, qd, tau)
        err = identify.predict(model, prm, sv.q, sv.qd, sv.qdd) - sv.tau
        old_thr[name] = np.round(1.5 * np.max(np.abs(err), axis=0), 3).tolist()

    configs = {
        "nominal": contactd_config(CONFIG, d / "nominal.yaml", {}),
        "exact": contactd_config(
            CONFIG,
            d / "exact.yaml",
            {
                ("robot", "urdf"): str(exact_dir / "exact.urdf"),
                ("robot", "torque_offset"): [float(x) for x in bias],
                ("detector", "base_threshold"): [float(x) for x in thr_exact],
            },
        ),
    }
    for name in ("id60", "id10", "id3"):
        gen = d / name / "contactd.yaml"
        configs[f"{name} off"] = contactd_config(
            gen, d / f"{name}_off.yaml", {("detector", "model_error"): ""}
        )
        configs[f"{name} on"] = contactd_config(gen, d / f"{name}_on.yaml", {})
    rows = {}
    for name, cfg in configs.items():
        tag = name.replace(" ", "_")
        rf = replay(cfg, free, d / f"out_free_{tag}.lcm")
        rp = replay(cfg, push, d / f"out_push_{tag}.lcm")
        m = measure(rf, rp, push_sc.force)
        c = yaml.safe_load(pathlib.Path(cfg).read_text())
        m["base"] = np.round(np.broadcast_to(c["detector"]["base_threshold"], (7,)), 3).tolist()
        rows[name] = m
    model_term = {}
    for name in ("id60", "id10", "id3"):
        me = identify.read_model_error(d / name / "model_error.yaml")
        # Unfiltered sigma_model along the contact-free motion (filtered qdd from identify's
        # preprocessing): how large the term is at all.
        smp = identify.preprocess(t, q, qd, tau, rate=100.0)
        sm = identify.model_error_sigma(model, me, smp.q, smp.qd, smp.qdd)
        model_term[name] = np.max(sm, axis=0).round(4).tolist()
    return {
        "rows": rows,
        "thr_exact": np.round(thr_exact, 3).tolist(),
        "recommended": {
            k: np.round(v["recommended_base_threshold"], 3).tolist() for k, v in ident.items()
        },
        "old_recommendation": old_thr,
        "sigma_model_max": model_term,
        "rms_validation_after": {
            k: np.round(v["rms_error_validation"]["after"], 4).tolist() for k, v in ident.items()
        },
        "rms_validation_ls": {
            k: np.round(v["rms_error_validation"]["after_ls"], 4).tolist() for k, v in ident.items()
        },
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[7])
    p.add_argument("--out", default=str(ROOT / "out" / "model_error"))
    p.add_argument(
        "--projection",
        choices=("covariance", "diagonal"),
        default="covariance",
        help="consistent set weighted by the base-parameter covariance (default) or by each"
        " parameter's own std (before: with --no-refit the figures of the note above)",
    )
    p.add_argument(
        "--no-refit", action="store_true", help="keep friction / offsets of the joint fit"
    )
    a = p.parse_args(argv)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for seed in a.seeds:
        results[seed] = run_seed(
            seed, out, lambda m: print(m, flush=True), a.projection, not a.no_refit
        )
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    print()
    print(
        "| seed | model | false samples / onsets (30 s contact-free) | push delay | release |"
        " push onsets | base_threshold (max) | threshold max (free run) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for seed, r in results.items():
        for name, m in r["rows"].items():
            print(
                f"| {seed} | {name} | {m['false_samples']} / {m['false_onsets']} |"
                f" {m['delay_ms']:.0f} ms | {m['release_ms']:.0f} ms | {m['push_onsets']} |"
                f" {max(m['base']):.3f} | {max(m['thr_max']):.3f} |"
            )
    print()
    for seed, r in results.items():
        print(f"seed {seed}: base_threshold the exact model needs {r['thr_exact']}")
        for k, v in r["recommended"].items():
            ratio = np.max(np.array(v) / np.array(r["thr_exact"]))
            print(f"  {k}: recommended {v} (max ratio to exact {ratio:.2f})")
            print(
                f"  {k}: the old recommendation (1.5 x max |tau_pred - tau_meas|)"
                f" {r['old_recommendation'][k]}"
            )
        for k, v in r["sigma_model_max"].items():
            print(f"  {k}: max sigma_model per joint (unfiltered) {v} N m")
        for k, v in r["rms_validation_after"].items():
            ls = np.array(r["rms_validation_ls"][k])
            print(f"  {k}: validation RMS torque error {v} N m (least-squares fit {ls.tolist()})")
            print(f"  {k}: consistent / least-squares RMS, worst joint {np.max(v / ls):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
