#!/usr/bin/env python3
"""Summary of bench/bench_latency.sh: contactd beside the bare LCM echo.

Reads the per-block files bench_latency.sh writes into DIR
(`{contactd,echo}-B.lat`: "k latency_us" per sample, -1 lost;
`{contactd,echo}-B.stat0/.stat1`: the first line of /proc/stat before and
after the block) and prints, pooled over the blocks of each responder:
p50, p99, p99.9 and max latency, lost samples, the machine's steal over
that responder's blocks, and the ratio contactd / echo at each percentile;
then the issue's targets (p99 <= 1.5 x echo p99 + 0.2 ms, p50 <= 1.2 x echo
p50 + 0.1 ms, no message lost).  Where contactd's blocks timed the detection
too (`contactd-B.det`, CONTACT_RESIDUAL), its distribution, and from
`contactd-B.stdout` both latencies of the sample that started the filter in
each block.  Writes DIR/latency.json.

  python3 bench/latency_summary.py DIR [--blocks N] [--seconds S]
"""

import argparse
import json
import math
import pathlib
import re
import sys

RESPONDERS = ("contactd", "echo")
PERCENTILES = (("p50", 0.5), ("p99", 0.99), ("p99.9", 0.999))


def percentile(sorted_values, p):
    """The value at rank ceil(p n) (1-based), as the C++ benchmarks do."""
    n = len(sorted_values)
    r = max(1, math.ceil(p * n))
    return sorted_values[min(n, r) - 1]


def read_stat(path):
    """The aggregate cpu line of /proc/stat: (steal jiffies, total jiffies)."""
    fields = path.read_text().split()
    if not fields or fields[0] != "cpu":
        raise ValueError(f"{path}: not a /proc/stat cpu line")
    v = [int(x) for x in fields[1:]]
    # user nice system idle iowait irq softirq steal [guest guest_nice]:
    # guest time is already counted in user and nice.
    total = sum(v[:8])
    steal = v[7] if len(v) > 7 else 0
    return steal, total


def read_block(path):
    lat, lost = [], 0
    for line_no, line in enumerate(path.read_text().splitlines(), 1):
        parts = line.split()
        if len(parts) != 2:
            raise ValueError(f"{path}:{line_no}: expected 'k latency_us'")
        us = float(parts[1])
        if us < 0:
            lost += 1
        else:
            lat.append(us)
    return lat, lost


START = re.compile(
    r"first estimate with a contact \(sample (\d+)\): detection ([\d.]+) us, estimate ([\d.]+) us"
)


def detection(directory, blocks):
    """contactd's detection latency pooled over the blocks, and the filter's
    starts; None where a block did not time it."""
    lat, lost, starts = [], 0, []
    for b in range(blocks):
        path = directory / f"contactd-{b}.det"
        if not path.exists():
            return None
        block_lat, block_lost = read_block(path)
        lat += block_lat
        lost += block_lost
        stdout = directory / f"contactd-{b}.stdout"
        m = START.search(stdout.read_text()) if stdout.exists() else None
        if m:
            starts.append({"detection_us": float(m.group(2)), "estimate_us": float(m.group(3))})
    if not lat:
        return None
    lat.sort()
    row = {name: percentile(lat, p) for name, p in PERCENTILES}
    row.update(max=lat[-1], lost=lost, starts=starts)
    if starts:
        # Per latency over the blocks: the median (upper, for an even count) and the range.
        for key in ("detection_us", "estimate_us"):
            v = sorted(x[key] for x in starts)
            row[f"start_{key}"] = {"median": v[len(v) // 2], "min": v[0], "max": v[-1]}
    return row


def summarise(directory, blocks):
    out = {}
    for who in RESPONDERS:
        lat, lost, sent = [], 0, 0
        steal = total = 0
        for b in range(blocks):
            block_lat, block_lost = read_block(directory / f"{who}-{b}.lat")
            lat += block_lat
            lost += block_lost
            sent += len(block_lat) + block_lost
            s0, t0 = read_stat(directory / f"{who}-{b}.stat0")
            s1, t1 = read_stat(directory / f"{who}-{b}.stat1")
            steal += s1 - s0
            total += t1 - t0
        if not lat:
            raise ValueError(f"{directory}: no answered sample for {who}")
        lat.sort()
        row = {name: percentile(lat, p) for name, p in PERCENTILES}
        steal_pct = 100.0 * steal / total if total else 0.0
        row.update(max=lat[-1], sent=sent, lost=lost, steal_pct=steal_pct)
        out[who] = row
    det = detection(directory, blocks)
    if det:
        out["detection"] = det
    c, e = out["contactd"], out["echo"]
    out["ratio"] = {k: c[k] / e[k] for k in ("p50", "p99", "p99.9", "max")}
    out["targets"] = {
        "p99": {"bound_us": 1.5 * e["p99"] + 200.0, "value_us": c["p99"]},
        "p50": {"bound_us": 1.2 * e["p50"] + 100.0, "value_us": c["p50"]},
        "lost": {"bound": 0, "value": c["lost"]},
    }
    for t in out["targets"].values():
        value = t.get("value_us", t.get("value"))
        bound = t.get("bound_us", t.get("bound"))
        t["pass"] = value <= bound
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directory", type=pathlib.Path)
    ap.add_argument("--blocks", type=int, required=True)
    ap.add_argument("--seconds", type=float, help="total seconds per responder (for the title)")
    a = ap.parse_args(argv)
    try:
        r = summarise(a.directory, a.blocks)
    except (OSError, ValueError) as exc:
        print(f"latency_summary: {exc}", file=sys.stderr)
        return 1
    title = f"{a.seconds:g} s per responder, " if a.seconds else ""
    print(f"\nend-to-end latency over udpm, {title}{a.blocks} alternating blocks each, us:")
    head = (("p50", 8), ("p99", 8), ("p99.9", 8), ("max", 9))
    head += (("sent", 7), ("lost", 5), ("steal %", 8))
    print("  " + " " * 9 + "".join(f" {name:>{width}}" for name, width in head))
    for who in RESPONDERS:
        x = r[who]
        print(
            f"  {who:9} {x['p50']:8.1f} {x['p99']:8.1f} {x['p99.9']:8.1f} {x['max']:9.1f}"
            f" {x['sent']:7d} {x['lost']:5d} {x['steal_pct']:8.2f}"
        )
    d = r.get("detection")
    if d:
        print(
            f"  {'detection':9} {d['p50']:8.1f} {d['p99']:8.1f} {d['p99.9']:8.1f} {d['max']:9.1f}"
            f" {'':7} {d['lost']:5d}   (contactd's CONTACT_RESIDUAL, before the estimates)"
        )
    q = r["ratio"]
    print(
        f"  {'ratio':9} {q['p50']:8.2f} {q['p99']:8.2f} {q['p99.9']:8.2f} {q['max']:9.2f}"
        "   (contactd / echo)"
    )
    t = r["targets"]
    print("targets:")
    for key, rule in (("p99", "1.5 x echo p99 + 200 us"), ("p50", "1.2 x echo p50 + 100 us")):
        x = t[key]
        verdict = "PASS" if x["pass"] else "FAIL"
        print(f"  {key} {x['value_us']:.1f} us <= {rule} = {x['bound_us']:.1f} us: {verdict}")
    print(f"  lost {t['lost']['value']} = 0: {'PASS' if t['lost']['pass'] else 'FAIL'}")
    if d and d["starts"]:
        dt, es = d["start_detection_us"], d["start_estimate_us"]
        print(
            f"the filter's start ({len(d['starts'])} blocks): detection {dt['median']:.1f} us,"
            f" estimate {es['median']:.1f} us (medians; ranges"
            f" {dt['min']:.1f}-{dt['max']:.1f} and {es['min']:.1f}-{es['max']:.1f})"
        )
    (a.directory / "latency.json").write_text(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
