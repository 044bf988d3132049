"""contact-demo: the paper's experiment, in simulation, in one command.

Simulates the paper's two contact scenarios (link 6 and link 3) and the
contact-free run on the LWR4+ model, runs each through the contactd daemon
(replay of the simulated log by default; --live runs it over LCM udpm in
real time), draws the figures of each run and prints the evaluation table
(each run against the targets: of its scenario file), written also as
Markdown and JSON to the output folder.
"""

import argparse
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

from contact_tools import contract, evaluate, plot, sim

ROOT = pathlib.Path(os.environ.get("CONTACT_ROOT", pathlib.Path(__file__).resolve().parents[2]))
SCENARIOS = ("paper_link6", "paper_link3", "contact_free")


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
    log("evaluating")
    # Each log is scored against its scenario's targets: section.
    scenario_args = [a for s in scenarios for a in ("--scenario", str(s))]
    return evaluate.main([str(p) for p in logs] + scenario_args + ["--out", str(out)])


if __name__ == "__main__":
    sys.exit(main())
