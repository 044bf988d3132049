#!/usr/bin/env python3
"""One table of bench/contacts.py runs side by side: each family's headline
figures per configuration (--tag of contacts.py; "default" is the shipped
one). The filter's cost per cycle is bench_daemon's (build/bench/bench_daemon
--config FILE), not the replays' wall time, which on a shared machine
measures the load.

  python3 bench/contacts_compare.py [--out out/contacts] default off noscale ...

A tag's table is OUT/contacts-TAG.json ("default" reads OUT/contacts.json).
"""

import argparse
import json
import math
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: family -> the figures shown, (key, format)
HEADLINE = {
    "press_r10": [("median_cm", "{:.2f}"), ("p90_cm", "{:.2f}"), ("force_pct", "{:.1f} %")],
    "press_r2": [("median_cm", "{:.2f}")],
    "press_r20": [("median_cm", "{:.2f}")],
    "press_paper6": [("median_cm", "{:.2f}")],
    "press_paper3": [("alt_cm", "closest {:.2f}")],
    "press_l23": [("within_pct", "{:.0f} % within")],
    "slide_1cm/s": [("median_cm", "{:.2f}")],
    "slide_2cm/s": [("median_cm", "{:.2f}")],
    "slide_5cm/s": [("median_cm", "{:.2f}")],
    "varying": [("median_cm", "{:.2f}"), ("force_pct", "{:.1f} %")],
    "taps": [("right_link_pct", "{:.0f} % link"), ("peak_cm", "{:.2f}")],
    "make": [
        ("right_link_pct", "{:.0f} % link"),
        ("release_ms", "{:.0f} ms"),
        ("old_mode", "old {}"),
    ],
    "fast": [("median_cm", "{:.2f}")],
    "fast_contact_free": [("false_detections", "{} false")],
}


def cell(row, fam):
    if row is None:
        return ""
    out = []
    for key, fmt in HEADLINE.get(fam, []):
        v = row.get(key)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            out.append("-")
        else:
            out.append(fmt.format(v))
    verdict = row.get("verdict", "")
    mark = " (FAIL)" if "FAIL" in verdict else (" (PASS)" if "PASS" in verdict else "")
    return ", ".join(out) + mark


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", default=str(ROOT / "out" / "contacts"))
    ap.add_argument("tags", nargs="+")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    tables = {}
    for tag in args.tags:
        sfx = "" if tag == "default" else "-" + tag
        path = out / f"contacts{sfx}.json"
        if not path.exists():
            print(f"contacts_compare: {path}: no such table (run bench/contacts.py --tag {tag})")
            return 1
        tables[tag] = json.loads(path.read_text())
    fams = [f for f in HEADLINE if any(f in t for t in tables.values())]
    print("| family | " + " | ".join(args.tags) + " |")
    print("|---|" + "---|" * len(args.tags))
    for fam in fams:
        print(f"| {fam} | " + " | ".join(cell(tables[t].get(fam), fam) for t in args.tags) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
