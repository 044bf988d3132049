"""contact-demo: the paper's experiment, in simulation, in one command.

Simulates the paper's two contact scenarios (link 6 and link 3) and the
contact-free run on the LWR4+ model, runs each through the contactd daemon
(replay of the simulated log by default; --live runs it over LCM udpm in
real time), draws the figures of each run and prints the evaluation table
(each run against the targets: of its scenario file), written also as
Markdown and JSON to the output folder.

After the paper's cases, the real-arm case (--no-real-arm skips it): an arm
"like the LWR4+" (config/scenarios/lwr4plus_like.yaml, seed 1: per-link
mismatch, sensor offsets and drift), 60 s of contact-free excitation
(config/excitation/lwr4plus.yaml), contact-identify on it (validated on 20 s
of another motion), then the paper's two pushes on that arm estimated by
contactd with the nominal configuration and with the identified one
(out/demo/real_arm/identified/contactd.yaml), side by side in the table
(rows like_paper_link6_nominal, like_paper_link6_identified, ...). The
identified rows carry issue 8's targets (link 6: point <= 0.2 cm, force
<= 2 %; link 3: truth <= 1 cm from a mode, force <= 10 %; released within
100 ms of the force's end); the nominal rows none. This case always replays
(the identification needs the log), also with --live.
"""

import argparse
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import yaml

from contact_tools import contract, evaluate, plot, realarm, sim

ROOT = pathlib.Path(os.environ.get("CONTACT_ROOT", pathlib.Path(__file__).resolve().parents[2]))
SCENARIOS = ("paper_link6", "paper_link3", "contact_free")
#: The like-LWR4+ arm of the real-arm case (plant.mismatch and offset seed).
REAL_ARM_SEED = 1
#: Issue 8's targets for the identified model on the paper's pushes.
REAL_ARM_TARGETS = {
    "paper_link6": {"cpf": {"link": 6, "point_cm": 0.2, "force_pct": 2.0, "release_ms": 100.0}},
    "paper_link3": {
        "cpf": {"link": 3, "alt_point_cm": 1.0, "alt_force_pct": 10.0, "release_ms": 100.0}
    },
}


def log(msg):
    print("contact-demo: " + msg, file=sys.stderr, flush=True)


def find_contactd(given):
    for cand in (
        given,
        os.environ.get("CONTACTD"),
        ROOT / "build" / "daemon" / "contactd",
        shutil.which("contactd"),
    ):
        if cand and pathlib.Path(cand).is_file() and os.access(cand, os.X_OK):
            return str(cand)
    raise SystemExit(
        "contact-demo: contactd not found (build it: bash scripts/setup.sh, or pass --contactd)"
    )


def run(cmd, **kw):
    log("$ " + " ".join(str(c) for c in cmd))
    subprocess.run([str(c) for c in cmd], check=True, **kw)


def estimate_replay(contactd, config, sim_log, out_log):
    run(
        [
            contactd,
            "--config",
            config,
            "--replay",
            sim_log,
            "--output",
            out_log,
            "--force",
            "--quiet",
        ]
    )


def estimate_live(contactd, config, scenario, out_log, url):
    """contactd live, the simulator publishing in real time, contact-record
    writing every channel; all on `url`."""
    daemon = subprocess.Popen([contactd, "--config", str(config), "--lcm-url", url, "--quiet"])
    recorder = subprocess.Popen(
        [sys.executable, "-m", "contact_tools.record", "--lcm-url", url, "--output", str(out_log)]
    )
    try:
        time.sleep(1.0)  # let both subscribe
        run(
            [
                sys.executable,
                "-m",
                "contact_tools.sim",
                scenario,
                "--live",
                "--lcm-url",
                url,
                "--quiet",
            ]
        )
        time.sleep(0.5)  # the last outputs
    finally:
        for p in (recorder, daemon):
            p.send_signal(signal.SIGINT)
        for p in (recorder, daemon):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def _absolute_paths(d, base):
    d["model"]["urdf"] = str((pathlib.Path(base) / d["model"]["urdf"]).resolve())
    return d


def real_arm_case(out, contactd, nominal_config):
    """The real-arm case (see the module doc): returns (logs, scenario files)
    in the table's order, nominal and identified side by side."""
    d = out / "real_arm"
    d.mkdir(parents=True, exist_ok=True)
    seed = REAL_ARM_SEED
    log("real arm (lwr4plus_like, seed %d): 60 s contact-free excitation" % seed)
    exc = realarm.simulate("excite", realarm.excitation(seed), d / "excite.sim.lcmlog")
    val = realarm.simulate("validate", realarm.validation(seed), d / "validate.sim.lcmlog")
    log("real arm: contact-identify (--offsets, validated on another motion)")
    report, wall = realarm.identify_arm(exc, val, d / "identified", nominal_config)
    log(
        "real arm: identified in %.1f s, report %s; validation RMS torque error [N m] "
        "%s -> %s"
        % (
            wall,
            d / "identified" / "report.md",
            ", ".join("%.3f" % v for v in report["rms_error_validation"]["before"]),
            ", ".join("%.3f" % v for v in report["rms_error_validation"]["after"]),
        )
    )
    logs, scenarios = [], []
    for name in ("paper_link6", "paper_link3"):
        base = yaml.safe_load((realarm.SCENARIOS / (name + ".yaml")).read_text())
        case = _absolute_paths(realarm.arm(base, seed), realarm.SCENARIOS)
        case["description"] = "the paper's %s push on an arm like the LWR4+ (seed %d)" % (
            name,
            seed,
        )
        sim_log = realarm.simulate(name, case, d / ("%s.sim.lcmlog" % name))
        for model, cfg, targets in (
            ("nominal", nominal_config, None),
            ("identified", d / "identified" / "contactd.yaml", REAL_ARM_TARGETS[name]),
        ):
            stem = "like_%s_%s" % (name, model)
            scenario = dict(case, targets=targets) if targets else case
            scenario_file = d / (stem + ".yaml")
            scenario_file.write_text(
                "# written by contact-demo: the real-arm case (contact-sim runs it as it is)\n"
                + yaml.safe_dump(scenario, sort_keys=False)
            )
            est_log = out / (stem + ".lcmlog")
            log("real arm: %s estimated with the %s model" % (name, model))
            estimate_replay(contactd, cfg, sim_log, est_log)
            logs.append(est_log)
            scenarios.append(scenario_file)
    return logs, scenarios


def parse_args(argv=None):
    ap = argparse.ArgumentParser(
        prog="contact-demo",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--out", default=str(ROOT / "out" / "demo"), help="output folder (default: out/demo)"
    )
    ap.add_argument(
        "--config", default=str(ROOT / "config" / "lwr4plus.yaml"), help="contactd configuration"
    )
    ap.add_argument("--contactd", help="contactd executable (default: build/daemon/contactd)")
    ap.add_argument(
        "--live",
        action="store_true",
        help="run the daemon live over LCM udpm instead of replaying the simulated logs",
    )
    ap.add_argument(
        "--lcm-url", default=contract.DEFAULT_LCM_URL_BIG_BUFFER, help="LCM URL for --live"
    )
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument(
        "--no-real-arm",
        action="store_true",
        help="skip the real-arm case (like-LWR4+ arm, identification, nominal vs identified)",
    )
    return ap.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    contactd = find_contactd(args.contactd)
    logs, scenarios = [], []
    for name in args.scenarios:
        scenario = ROOT / "config" / "scenarios" / (name + ".yaml")
        est_log = out / (name + ".lcmlog")
        if args.live:
            log("%s: live over %s" % (name, args.lcm_url))
            estimate_live(contactd, args.config, scenario, est_log, args.lcm_url)
        else:
            sim_log = out / (name + ".sim.lcmlog")
            log("%s: simulating" % name)
            sim.main([str(scenario), "--output", str(sim_log), "--quiet"])
            log("%s: estimating (contactd replay)" % name)
            estimate_replay(contactd, args.config, sim_log, est_log)
        logs.append(est_log)
        scenarios.append(scenario)
        if not args.no_plots:
            log("%s: figures -> %s" % (name, out / name))
            plot.main([str(est_log), "--out", str(out / name)])
    if not args.no_real_arm:
        arm_logs, arm_scenarios = real_arm_case(out, contactd, pathlib.Path(args.config))
        logs += arm_logs
        scenarios += arm_scenarios
    log("evaluating")
    # Each log is scored against its scenario's targets: section.
    scenario_args = [a for s in scenarios for a in ("--scenario", str(s))]
    return evaluate.main([str(p) for p in logs] + scenario_args + ["--out", str(out)])


if __name__ == "__main__":
    sys.exit(main())
