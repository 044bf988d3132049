#!/usr/bin/env python3
"""contact-sim's speed: the C++ plant (fastplant) against the Python
reference path (plant.Plant), same scenario, same run, interleaved.

Times two things per path, each `--runs` times (reference, fast,
reference, fast, ...), and prints the medians and the ratio reference /
fast (target >= 3x, issue 13):

- simulation: build_simulation + every sample (sim.collect), what
  bench/accuracy.py, bench/contacts.py and contact-eval run;
- contact-sim: the command (`contact-sim SCENARIO -o LOG -q`, in this
  process), which also encodes and writes two LCM messages per sample.

Also checks that the two paths give the same run (max |difference| over q,
v, tau and the truth, bound 1e-9) and prints the machine's steal over the
timing (/proc/stat). --json writes the figures.

usage: bench/sim_speed.py [--scenario YAML] [--runs N] [--duration S] [--json FILE]
"""

import argparse
import json
import os
import pathlib
import statistics
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from contact_tools import sim  # noqa: E402

FIELDS = ("q", "v", "tau_meas", "q_true", "v_true", "tau_cmd", "tau_ext_true", "force_base")


def cpu_jiffies():
    """(steal, total) jiffies of the aggregate cpu line of /proc/stat."""
    with open("/proc/stat") as f:
        values = [int(x) for x in f.readline().split()[1:]]
    steal = values[7] if len(values) > 7 else 0
    return steal, sum(values[:8])


def time_simulation(scenario, duration, reference):
    t0 = time.perf_counter()
    s = sim.build_simulation(scenario, duration=duration, reference=reference)
    result = sim.collect(s, s.samples())
    return time.perf_counter() - t0, result, s.num_samples


def time_command(scenario, duration, reference, out_dir):
    log = pathlib.Path(out_dir) / ("ref.lcmlog" if reference else "fast.lcmlog")
    argv = [str(scenario), "-o", str(log), "-q", "--source-id", "1"]
    if duration is not None:
        argv += ["--duration", str(duration)]
    if reference:
        argv.append("--python-plant")
    t0 = time.perf_counter()
    status = sim.main(argv)
    wall = time.perf_counter() - t0
    if status != 0:
        raise SystemExit(f"sim_speed: contact-sim {' '.join(argv)} failed ({status})")
    return wall, log


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--scenario", default=str(ROOT / "config" / "scenarios" / "paper_link6.yaml")
    )
    parser.add_argument("--runs", type=int, default=3, help="runs per path (>= 3, default 3)")
    parser.add_argument(
        "--duration", type=float, help="simulated time, s (default: the scenario's)"
    )
    parser.add_argument("--json", help="write the figures to this file")
    parser.add_argument(
        "--no-command", action="store_true", help="time the simulation only (not contact-sim)"
    )
    args = parser.parse_args(argv)
    if args.runs < 3:
        parser.error("--runs must be >= 3 (medians of at least 3 runs)")

    # Build (or find) the C++ plant before timing, so no run pays the compile.
    warm = sim.build_simulation(args.scenario, duration=0.01)
    if warm.fast_plant is None:
        raise SystemExit("sim_speed: the C++ plant is unavailable (see the message above)")

    steal0, total0 = cpu_jiffies()
    times = {
        "simulation": {"reference": [], "fast": []},
        "contact-sim": {"reference": [], "fast": []},
    }
    diff = None
    samples = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            results = {}
            for path in ("reference", "fast"):
                wall, results[path], samples = time_simulation(
                    args.scenario, args.duration, path == "reference"
                )
                times["simulation"][path].append(wall)
                print(f"  run {i + 1}/{args.runs} simulation {path:9s} {wall:7.3f} s", flush=True)
            if diff is None:
                diff = max(
                    float(abs(getattr(results["reference"], f) - getattr(results["fast"], f)).max())
                    for f in FIELDS
                )
            if not args.no_command:
                sizes = {}
                for path in ("reference", "fast"):
                    wall, log = time_command(args.scenario, args.duration, path == "reference", tmp)
                    times["contact-sim"][path].append(wall)
                    sizes[path] = os.path.getsize(log)
                    print(
                        f"  run {i + 1}/{args.runs} contact-sim {path:9s} {wall:7.3f} s", flush=True
                    )
                if sizes["reference"] != sizes["fast"]:
                    raise SystemExit(f"sim_speed: the two logs differ in size: {sizes}")
    steal1, total1 = cpu_jiffies()
    steal_pct = 100.0 * (steal1 - steal0) / max(1, total1 - total0)

    figures = {
        "scenario": str(args.scenario),
        "samples": samples,
        "runs": args.runs,
        "max_abs_difference": diff,
        "steal_pct": steal_pct,
    }
    print(
        f"\ncontact-sim speed on {pathlib.Path(args.scenario).name}: {samples} samples, "
        f"median of {args.runs} runs each, steal {steal_pct:.2f} %"
    )
    print(
        f"  same run: max |fast - reference| = {diff:.2e} (bound 1e-9: "
        f"{'ok' if diff <= 1e-9 else 'FAIL'})"
    )
    for what, per in times.items():
        if not per["fast"]:
            continue
        ref, fast = statistics.median(per["reference"]), statistics.median(per["fast"])
        ratio = ref / fast
        figures[what] = {
            "reference_s": ref,
            "fast_s": fast,
            "reference_runs_s": per["reference"],
            "fast_runs_s": per["fast"],
            "ratio": ratio,
            "us_per_sample_reference": 1e6 * ref / samples,
            "us_per_sample_fast": 1e6 * fast / samples,
        }
        verdict = "PASS" if ratio >= 3.0 else "FAIL"
        print(
            f"  {what:12s} reference {ref:6.3f} s ({1e6 * ref / samples:5.1f} us/sample), "
            f"fast {fast:6.3f} s ({1e6 * fast / samples:5.1f} us/sample): "
            f"{ratio:4.2f}x (target >= 3x: {verdict})"
        )
    if args.json:
        pathlib.Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    return 0 if diff <= 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
