#!/usr/bin/env python3
"""The table of bench/run_all.sh: every figure of issue 13 beside its
baseline of the same run, the ratio and the target's verdict.

Reads the raw outputs run_all.sh leaves in DIR (e2e.json, daemon.txt,
replay*.txt/json, sim.json, dynamics.txt, accuracy_*.json, steps.txt and
the /proc/stat lines around each step), prints one table and writes
DIR/summary.json. A step that did not run (SKIP) gives "not run" rows.

usage: bench/run_all_summary.py DIR [--daemon-seconds S] [--e2e-seconds S]
"""

import argparse
import json
import pathlib
import re
import statistics
import sys

FULL_DAEMON_SECONDS = 60.0
BUDGET_S = 15 * 60


class Missing(Exception):
    pass


def steal(directory, step):
    """Steal %, /proc/stat over a step (None if not recorded)."""
    try:
        a = [int(x) for x in (directory / f"{step}.stat0").read_text().split()[1:]]
        b = [int(x) for x in (directory / f"{step}.stat1").read_text().split()[1:]]
    except OSError:
        return None
    total = sum(b[:8]) - sum(a[:8])
    return 100.0 * (b[7] - a[7]) / total if total > 0 and len(a) > 7 else None


def stats_line(text, label):
    """The p50/p90/p99/p99.9/max/mean of a printStats line of bench_daemon."""
    m = re.search(
        re.escape(label) + r"\s+n=\s*(\d+)\s+p50\s+([\d.]+)\s+p90\s+([\d.]+)\s+p99\s+([\d.]+)"
        r"\s+p99\.9\s+([\d.]+)\s+max\s+([\d.]+)\s+mean\s+([\d.]+)",
        text,
    )
    if not m:
        raise Missing(f"daemon.txt: no line {label!r}")
    keys = ("n", "p50", "p90", "p99", "p99.9", "max", "mean")
    return {k: (int(v) if k == "n" else float(v)) for k, v in zip(keys, m.groups())}


def daemon(directory):
    text = (directory / "daemon.txt").read_text()
    out = {
        "filter": stats_line(text, "filter running"),
        "baseline": stats_line(text, "baseline: fixed work, same loop"),
        "contact_free": stats_line(text, "contact-free"),
    }
    m = re.search(r"steal over the run: ([-\d.]+) %", text)
    out["steal_pct"] = float(m.group(1)) if m else None
    # 1a: the same cycles in several runs, the work's own (least per cycle)
    # and the machine's stops.
    runs = []
    for m in re.finditer(r"filter running, run (\d+) of (\d+)", text):
        row = stats_line(text[m.start() :], m.group(0))
        s = re.search(r"run %s: steal ([-\d.]+) %%" % m.group(1), text[m.start() :])
        runs.append({**row, "steal_pct": float(s.group(1)) if s else None})
    if runs:
        out["runs"] = runs
        out["own"] = stats_line(text, "the work's own: least of the runs")
        m = re.search(
            r"machine: (\d+) stops per s \((\d+) of 5 us or more\), p50 ([\d.]+)"
            r" p90 ([\d.]+) p99 ([\d.]+) max ([\d.]+) us, ([\d.]+) % of the time",
            text,
        )
        if m:
            keys = ("per_s", "per_s_5us", "p50", "p90", "p99", "max", "share_pct")
            out["stops"] = {k: float(v) for k, v in zip(keys, m.groups())}
    out["particles"] = []
    for m in re.finditer(r"^\s+(\d+) particles,\s+(\d+) per cycle\s+n=", text, re.M):
        label = m.group(0).strip().split("  n=")[0].rstrip()
        row = stats_line(text[m.start() :], label.split(" n=")[0])
        out["particles"].append({"particles": int(m.group(1)), "per_cycle": int(m.group(2)), **row})
    out["replay"] = [
        {"wall_s": float(a), "samples_per_s": float(b), "x_real_time": float(c)}
        for a, b, c in re.findall(
            r"run \d: ([\d.]+) s wall, [\d.]+ s CPU: (\d+) samples/s wall \(([\d.]+)x", text
        )
    ]
    out["joints"] = {}
    for n in (7, 12):
        try:
            out["joints"][n] = {
                "contact_free": stats_line(text, f"{n:2d} joints, contact-free"),
                "filter": stats_line(text, f"{n:2d} joints, filter running"),
            }
        except Missing:
            pass
    return out


def dynamics(directory):
    """Rows of the first table (the wheel's compiled algorithms):
    (quantity, call, ours ns, Pinocchio ns, ratio, round range)."""
    text = (directory / "dynamics.txt").read_text()
    part = text.split("the wheel's compiled algorithms", 1)
    if len(part) < 2:
        raise Missing("dynamics.txt: no table of the wheel's algorithms")
    rows = []
    for line in part[1].split("ours vs Pinocchio", 1)[0].splitlines():
        cells = [c.strip() for c in line.split("|")]
        if len(cells) < 8 or cells[0] in ("quantity", "") or not re.match(r"[\d.]+$", cells[4]):
            continue
        ours, pin = cells[2].split()[0], cells[3].split()[0]
        rows.append(
            {
                "quantity": cells[0],
                "call": cells[1],
                "ours_ns": float(ours),
                "pinocchio_ns": float(pin),
                "ratio": float(cells[4]),
                "round_range": cells[5],
            }
        )
    if not rows:
        raise Missing("dynamics.txt: the table has no rows")
    return rows


def accuracy(directory):
    """Reduced-run wall times of both plants and the projection to the full run."""
    full = json.loads((directory / "accuracy_full_counts.json").read_text())
    out = {"full_counts": full}
    for who in ("python", "fast"):
        t = json.loads((directory / f"accuracy_{who}.json").read_text())["timing"]
        cases = t["cases"]
        sims = {}
        for c in cases:
            if c["sim_s"] > 0:
                sims.setdefault(str(c["substeps_per_sample"]), []).append(c["sim_s"])
        replay = statistics.mean(c["replay_s"] + c["score_s"] for c in cases)
        projected = full["replays"] * replay
        for k, count in full["by_substeps"].items():
            if k not in sims:
                raise Missing(f"accuracy_{who}.json: no simulation with {k} substeps to project")
            projected += count * statistics.mean(sims[k])
        out[who] = {
            "reduced_wall_s": t["wall_s"],
            "reduced_cases": len(cases),
            "per_case_s": {
                key: statistics.mean(c[key] for c in cases if key != "sim_s" or c[key] > 0)
                for key in ("sim_s", "replay_s", "score_s")
            },
            "sim_s_by_substeps": {k: statistics.mean(v) for k, v in sims.items()},
            "replay_and_score_s": replay,
            "projected_full_s": projected,
        }
    return out


def replay(directory):
    """The replay runs of replay.txt (who, run, process wall s[, replay loop s]):
    medians per build, samples/s over the whole process and over the loop
    alone (contactd's own summary, start-up excluded), and the start-up."""
    d = pathlib.Path(directory)
    inp = json.loads((d / "replay_input.json").read_text())
    runs = {"new": [], "baseline": []}
    loops = {"new": [], "baseline": []}
    for line in (d / "replay.txt").read_text().splitlines():
        who, _, secs, *loop = line.split()
        runs[who].append(float(secs))
        if loop:
            loops[who].append(float(loop[0]))
    out = {"input": inp, "check": json.loads((d / "replay_check.json").read_text())}
    for who, v in runs.items():
        if v:
            wall = statistics.median(v)
            out[who] = {
                "runs_s": v,
                "median_s": wall,
                "samples_per_s": inp["samples"] / wall,
                "x_real_time": inp["data_s"] / wall,
            }
            if len(loops[who]) == len(v):
                loop = statistics.median(loops[who])
                out[who]["loop_runs_s"] = loops[who]
                out[who]["loop_median_s"] = loop
                out[who]["loop_samples_per_s"] = inp["samples"] / loop
                out[who]["startup_median_s"] = statistics.median(
                    w - lp for w, lp in zip(v, loops[who])
                )
    # Each run of ours is followed by one of the baseline: the pair shares the
    # host's state, which changes between pairs (a ratio of the medians can
    # mix states); the median of the pairs' speed-ups is reported beside it.
    if runs["new"] and len(runs["new"]) == len(runs["baseline"]):
        pairs = [b / n for n, b in zip(runs["new"], runs["baseline"])]
        out["pairs"] = {"ratios": pairs, "median": statistics.median(pairs)}
        if len(loops["new"]) == len(runs["new"]) == len(loops["baseline"]):
            lp = [b / n for n, b in zip(loops["new"], loops["baseline"])]
            out["pairs"]["loop_ratios"] = lp
            out["pairs"]["loop_median"] = statistics.median(lp)
    return out


def fmt(x, spec="%.1f"):
    return "-" if x is None else spec % x


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("directory", type=pathlib.Path)
    ap.add_argument("--daemon-seconds", type=float, default=FULL_DAEMON_SECONDS)
    ap.add_argument("--e2e-seconds", type=float, default=60.0)
    a = ap.parse_args(argv)
    d = a.directory
    rows, notes, figures = [], [], {}

    def add(figure, value, baseline, ratio, target, verdict, steal_pct=None):
        rows.append((figure, value, baseline, ratio, target, verdict, fmt(steal_pct, "%.2f")))

    def section(name, fn):
        try:
            figures[name] = fn()
            return figures[name]
        except (OSError, Missing, KeyError, ValueError) as exc:
            notes.append(f"{name}: not run or incomplete ({exc})")
            add(name, "not run", "", "", "", "-")
            return None

    e2e = section("e2e", lambda: json.loads((d / "e2e.json").read_text()))
    if e2e:
        c, e, t = e2e["contactd"], e2e["echo"], e2e["targets"]
        st = c["steal_pct"]
        # The four percentiles: value, the echo's, their ratio; p50 and p99
        # carry the targets, the tail is reported.
        for key, target in (
            ("p50", "<= 1.2 echo + 100"),
            ("p99", "<= 1.5 echo + 200"),
            ("p99.9", "reported"),
            ("max", "reported"),
        ):
            verdict = ("PASS" if t[key]["pass"] else "FAIL") if key in ("p50", "p99") else "-"
            add(
                f"e2e {key} (us)",
                fmt(c[key]),
                fmt(e[key]) + " echo",
                fmt(e2e["ratio"][key], "%.2f"),
                target,
                verdict,
                st,
            )
        add(
            "e2e lost / sent",
            f"{c['lost']} / {c['sent']}",
            f"{e['lost']} / {e['sent']} echo",
            "",
            "0 lost",
            "PASS" if t["lost"]["pass"] else "FAIL",
            st,
        )
        det = e2e.get("detection")
        if det:
            # The detection leaves before pseudoinversion and the filter.
            add(
                "  e2e detection p50 / p99 (us)",
                f"{det['p50']:.1f} / {det['p99']:.1f}",
                f"{e['p50']:.1f} / {e['p99']:.1f} echo",
                f"{det['p50'] / e['p50']:.2f} / {det['p99'] / e['p99']:.2f}",
                "reported (CONTACT_RESIDUAL)",
                "-",
                st,
            )
            if det["starts"]:
                dt, es = det["start_detection_us"], det["start_estimate_us"]
                add(
                    "  the filter's start: detection / estimate (us)",
                    f"{dt['median']:.1f} / {es['median']:.1f}",
                    f"medians of {len(det['starts'])} blocks",
                    "",
                    "reported",
                    "-",
                    st,
                )

    dm = section("daemon", lambda: daemon(d))
    if dm:
        f, b, st = dm["filter"], dm["baseline"], dm["steal_pct"]
        quiet_p99 = f["p99"] * b["p50"] / b["p99"]
        ok = f["p99"] <= 40.0 if st is not None and st < 1.0 else quiet_p99 <= 40.0
        runs = dm.get("runs")
        if runs:
            # The median of the runs' p99 is judged (each run's steal under
            # 1 %), rather than one run's.
            median_p99 = statistics.median(r["p99"] for r in runs)
            quiet_runs = all(r["steal_pct"] is not None and r["steal_pct"] < 1.0 for r in runs)
            ok = median_p99 <= 40.0 if quiet_runs else quiet_p99 <= 40.0
        add(
            "filter cycle p50 (us)",
            fmt(f["p50"]),
            fmt(b["p50"]) + " fixed work",
            fmt(f["p50"] / b["p50"], "%.2f"),
            "reported",
            "-",
            st,
        )
        add(
            "filter cycle p99 (us)",
            fmt(f["p99"]),
            fmt(b["p99"]) + " fixed work",
            fmt(f["p99"] / b["p99"], "%.2f"),
            "<= 40 (steal < 1 %; the median of the runs where 1a ran) or p99 x base p50/p99 <= 40",
            "PASS" if ok else "FAIL",
            st,
        )
        add(
            "  same ratio, quiet base (us)",
            fmt(quiet_p99),
            "",
            "",
            "<= 40",
            "PASS" if quiet_p99 <= 40 else "FAIL",
            st,
        )
        if runs:
            p99s = [r["p99"] for r in runs]
            add(
                f"  filter p99, median of {len(runs)} runs (us)",
                fmt(median_p99),
                f"runs {min(p99s):.1f}-{max(p99s):.1f}",
                "",
                "<= 40 (every run's steal < 1 %)",
                "PASS" if quiet_runs and median_p99 <= 40.0 else "FAIL",
                max((r["steal_pct"] for r in runs if r["steal_pct"] is not None), default=None),
            )
            own = dm["own"]
            add(
                "  the work's own p50 / p99 (us)",
                f"{own['p50']:.1f} / {own['p99']:.1f}",
                "least of the runs per cycle",
                "",
                "reported",
                "-",
                st,
            )
            if "stops" in dm:
                sp = dm["stops"]
                add(
                    "  machine stops of the thread",
                    f"{sp['per_s']:.0f}/s, p50 {sp['p50']:.1f} us",
                    f"p90 {sp['p90']:.1f}, {sp['share_pct']:.2f} % of time",
                    "",
                    "reported",
                    "-",
                    st,
                )
        add(
            "contact-free cycle p50 (us)",
            fmt(dm["contact_free"]["p50"]),
            "",
            "",
            "reported",
            "-",
            st,
        )
        for p in dm["particles"]:
            add(
                f"  {p['particles']:4d} particles, {p['per_cycle']:4d}/cycle p50/p99 (us)",
                f"{p['p50']:.1f} / {p['p99']:.1f}",
                "",
                "",
                "reported",
                "-",
                st,
            )
        j = dm["joints"]
        if 7 in j and 12 in j:
            for n in (7, 12):
                add(
                    f"  {n:2d} joints filter p50/p99 (us)",
                    f"{j[n]['filter']['p50']:.1f} / {j[n]['filter']['p99']:.1f}",
                    "",
                    "",
                    "reported",
                    "-",
                    st,
                )
            r = j[12]["filter"]["p50"] / j[7]["filter"]["p50"]
            rf = j[12]["contact_free"]["p50"] / j[7]["contact_free"]["p50"]
            add(
                "  12 / 7 joints p50 (filter; contact-free)",
                f"{r:.2f}x; {rf:.2f}x",
                "7 joints",
                "",
                "reported",
                "-",
                st,
            )
        if a.daemon_seconds < FULL_DAEMON_SECONDS:
            notes.append(
                f"bench_daemon ran {a.daemon_seconds:g} s of contact (the issue's 60 s shortened)"
            )

    rp = section("replay", lambda: replay(d))
    if rp and rp.get("baseline"):
        notes.append(
            "replay baseline: BASELINE_CONTACTD (the same log and config, runs interleaved)"
        )
    if rp:
        st = steal(d, "replay")
        new = rp["new"]
        base = rp.get("baseline")
        value = f"{new['samples_per_s']:.0f}/s = {new['x_real_time']:.1f}x rt"
        if base:
            ratio = new["samples_per_s"] / base["samples_per_s"]
            add(
                "replay, link 6 contact (2-10 s)",
                value,
                f"{base['samples_per_s']:.0f}/s = {base['x_real_time']:.1f}x rt",
                f"{ratio:.2f}",
                ">= 2x baseline",
                "PASS" if ratio >= 2.0 else "FAIL",
                st,
            )
        else:
            add(
                "replay, link 6 contact (2-10 s)",
                value,
                "not run (BASELINE_CONTACTD)",
                "",
                ">= 2x baseline",
                "-",
                st,
            )
            notes.append(
                "replay baseline: set BASELINE_CONTACTD to main's contactd at the issue's start"
            )
        if base and "loop_samples_per_s" in new and "loop_samples_per_s" in base:
            ratio = new["loop_samples_per_s"] / base["loop_samples_per_s"]
            add(
                "  the replay loop alone (start-up excluded; start-up "
                f"{new['startup_median_s']:.2f} s vs {base['startup_median_s']:.2f} s)",
                f"{new['loop_samples_per_s']:.0f}/s",
                f"{base['loop_samples_per_s']:.0f}/s",
                f"{ratio:.2f}",
                "reported (the cycle's share)",
                "",
                st,
            )
        if base and "pairs" in rp:
            pr = rp["pairs"]
            loop = (
                f"; loop {pr['loop_median']:.2f} ({min(pr['loop_ratios']):.2f}-"
                f"{max(pr['loop_ratios']):.2f})"
                if "loop_median" in pr
                else ""
            )
            add(
                f"  per pair of adjacent runs, median of {len(pr['ratios'])} speed-ups",
                f"{pr['median']:.2f} ({min(pr['ratios']):.2f}-{max(pr['ratios']):.2f}){loop}",
                "",
                "",
                "reported",
                "",
                st,
            )
        if rp["check"]["filter_estimates"] <= 0:
            notes.append("replay: the filter published no estimate (the filter was not active)")

    sm = section("sim", lambda: json.loads((d / "sim.json").read_text()))
    if sm:
        st = sm["steal_pct"]
        for what in ("simulation", "contact-sim"):
            if what not in sm:
                continue
            x = sm[what]
            add(
                f"{what} paper link 6 (s)",
                fmt(x["fast_s"], "%.2f"),
                fmt(x["reference_s"], "%.2f") + " Python plant",
                fmt(x["ratio"], "%.2f"),
                ">= 3x",
                "PASS" if x["ratio"] >= 3.0 else "FAIL",
                st,
            )
        add(
            "  same trajectories (max |diff|)",
            "%.1e" % sm["max_abs_difference"],
            "",
            "",
            "<= 1e-9",
            "PASS" if sm["max_abs_difference"] <= 1e-9 else "FAIL",
            st,
        )

    dy = section("dynamics", lambda: dynamics(d))
    if dy:
        st = steal(d, "dynamics")
        for r in dy:
            add(
                f"dynamics {r['quantity']} vs {r['call'][2:40]} (ns)",
                fmt(r["ours_ns"], "%.0f"),
                fmt(r["pinocchio_ns"], "%.0f") + " Pinocchio",
                f"{r['ratio']:.2f} ({r['round_range']})",
                "<= 1.0",
                "PASS" if r["ratio"] <= 1.0 else "FAIL",
                st,
            )

    ac = section("accuracy", lambda: accuracy(d))
    if ac:
        st = steal(d, "accuracy")
        fa, py = ac["fast"], ac["python"]
        add(
            f"accuracy wall, reduced ({fa['reduced_cases']} cases, 1 proc) (s)",
            fmt(fa["reduced_wall_s"]),
            fmt(py["reduced_wall_s"]) + " as at the start (Python plant, reference paths)",
            fmt(fa["reduced_wall_s"] / py["reduced_wall_s"], "%.2f"),
            "reported (reduced)",
            "-",
            st,
        )
        split = {
            who: " / ".join("%.2f" % x[k] for k in ("sim_s", "replay_s", "score_s"))
            for who, x in (("fast", fa["per_case_s"]), ("python", py["per_case_s"]))
        }
        add(
            "  per case: simulate / replay / score (s)",
            split["fast"],
            split["python"] + " as at the start",
            "",
            "reported",
            "-",
            st,
        )
        ratio = fa["projected_full_s"] / py["projected_full_s"]
        add(
            f"  projected full run ({ac['full_counts']['simulations']} sims, "
            f"{ac['full_counts']['replays']} replays) (s)",
            fmt(fa["projected_full_s"], "%.0f"),
            fmt(py["projected_full_s"], "%.0f") + " as at the start",
            f"{ratio:.2f}",
            "<= 0.4x",
            "PASS" if ratio <= 0.4 else "FAIL",
            st,
        )
        notes.append(
            "accuracy: a reduced run (--quick --sections paper random --jobs 1), projected "
            "to the full run as sims x mean sim time (by RK4 substeps) + replays x mean "
            "replay-and-score time; its baseline runs as at the issue's start "
            "(--python-plant --reference-paths: the Python plant, the generated LCM "
            "encoders/decoders, a surface_probe process per point) with today's contactd"
        )

    try:
        steps = dict(line.split() for line in (d / "steps.txt").read_text().splitlines())
        total = float(steps["total"])
        figures["steps_s"] = {k: float(v) for k, v in steps.items()}
        add(
            "run_all.sh wall (s, build apart)",
            fmt(total, "%.0f"),
            f"build {float(steps.get('build', 0)):.0f}",
            "",
            "< 900",
            "PASS" if total < BUDGET_S else "FAIL",
        )
    except (OSError, KeyError, ValueError) as exc:
        notes.append(f"steps.txt: {exc}")

    head = ("figure", "value", "baseline (same run)", "ratio", "target", "verdict", "steal %")
    widths = [max(len(str(r[i])) for r in rows + [head]) for i in range(len(head))]
    line = "  ".join(f"{h:<{w}}" for h, w in zip(head, widths))
    print("\nissue 13 benchmarks (bench/run_all.sh):")
    print(line)
    print("-" * len(line))
    for r in rows:
        print("  ".join(f"{str(c):<{w}}" for c, w in zip(r, widths)))
    for n in notes:
        print("note: " + n)
    summary = {
        "rows": [dict(zip(head, r)) for r in rows],
        "notes": notes,
        "figures": figures,
    }
    (d / "summary.json").write_text(json.dumps(summary, indent=1, default=str) + "\n")
    print(f"wrote {d / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
