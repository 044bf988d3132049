#!/usr/bin/env python3
"""Figures of the contact families (issue 9) from bench/contacts.py's results.

For every family, the published estimate's point error against the time
from each push's onset: the median over the family's pushes and the band
from the 25th to the 75th percentile (a sample on the wrong link, or with no
estimate, is counted as an error of 10 cm, so the band shows it); and a 3-D
view, in the link's frame, of the truth's and the estimate's path over one
slide.

  python3 bench/contacts_plot.py [--out out/contacts] [--tag TAG] [--figures docs/figures]
"""

import argparse
import json
import pathlib
import sys
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: A sample without a point error (wrong link, no estimate) is drawn at this.
MISS = 0.10
FAMILIES = [
    ("press_r10", "press and hold, 1 cm fingertip, links 4-7"),
    ("press_l23", "press and hold, links 2-3"),
    ("slide_1cm/s", "hand moving 1 cm/s along the link"),
    ("slide_2cm/s", "hand moving 2 cm/s"),
    ("slide_5cm/s", "hand moving 5 cm/s"),
    ("varying", "force 10-40 N at 0.2 and 1 Hz"),
    ("taps", "taps of 50-200 ms, 20-60 N"),
    ("make", "make and break, four links"),
    ("fast", "arm moving at up to 1 rad/s"),
]


def load(results_dir):
    out = {}
    for f in sorted(results_dir.glob("*.json")):
        r = json.loads(f.read_text())
        if "series" in r:
            out.setdefault(r["family"], []).append(r)
    return out


def band(pushes, grid):
    """Median, 25th and 75th percentile of the error (m) on the time grid."""
    rows = []
    for s in pushes:
        t = np.asarray(s["t"], float)
        e = np.asarray(s["err"], float)
        f = np.asarray(s["force"], float)
        e = np.where(np.isnan(e), MISS, np.minimum(e, MISS))
        e = np.where(f >= 5.0, e, np.nan)  # no contact yet / any more
        if t.size < 2:
            continue
        idx = np.clip(np.searchsorted(t, grid), 0, t.size - 1)
        v = np.where(grid <= t[-1], e[idx], np.nan)
        rows.append(v)
    if not rows:
        return None
    a = np.array(rows)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a grid point no push reaches
        return (
            np.nanmedian(a, axis=0),
            np.nanpercentile(a, 25, axis=0),
            np.nanpercentile(a, 75, axis=0),
        )


def error_figure(fams, path):
    fig, axes = plt.subplots(3, 3, figsize=(13, 10), sharey=True)
    for ax, (fam, title) in zip(axes.flat, FAMILIES):
        pushes = [s for r in fams.get(fam, []) for s in r["series"]]
        span = max((s["t"][-1] for s in pushes if s["t"]), default=1.0)
        grid = np.linspace(0.0, span, 400)
        b = band(pushes, grid)
        ax.set_title(f"{title} ({len(pushes)} pushes)", fontsize=9)
        if b is not None:
            med, lo, hi = b
            ax.fill_between(grid, 100 * lo, 100 * hi, color="tab:blue", alpha=0.25, lw=0)
            ax.plot(grid, 100 * med, color="tab:blue", lw=1.2)
        ax.set_yscale("log")
        ax.set_ylim(0.02, 15)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel("time from the push's onset, s", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("point error, cm (10: wrong link)", fontsize=8)
    fig.suptitle(
        "Published contact point against MuJoCo's truth, per family: median and 25-75 %",
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def slide_figure(fams, path):
    """The slide whose truth moves farthest."""
    best = None
    for fam in ("slide_5cm/s", "slide_2cm/s", "slide_1cm/s"):
        for r in fams.get(fam, []):
            for s in r["series"]:
                tp = np.asarray(s["truth_p"], float)
                ok = np.all(np.isfinite(tp), axis=1) & (np.asarray(s["force"], float) >= 5.0)
                if ok.sum() < 2:
                    continue
                travel = np.linalg.norm(tp[ok][-1] - tp[ok][0])
                if best is None or travel > best[0]:
                    best = (travel, r["name"], s)
    if best is None:
        return
    travel, name, s = best
    tp = 100 * np.asarray(s["truth_p"], float)
    ep = 100 * np.asarray(s["est_p"], float)
    t = np.asarray(s["t"], float)
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    pushing = np.asarray(s["force"], float) >= 5.0
    ok = np.all(np.isfinite(tp), axis=1) & pushing
    ax.plot(*tp[ok].T, color="k", lw=2, label="truth (MuJoCo)")
    oe = np.all(np.isfinite(ep), axis=1) & pushing
    # Equal scales on the three axes, around the truth's path.
    both = np.vstack([tp[ok], ep[oe]])
    centre = 0.5 * (both.min(axis=0) + both.max(axis=0))
    half = 0.5 * float(np.max(both.max(axis=0) - both.min(axis=0))) + 0.5
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    sc = ax.scatter(*ep[oe].T, c=t[oe], cmap="viridis", s=6, label="published estimate")
    fig.colorbar(sc, ax=ax, shrink=0.6, label="time from onset, s")
    ax.set_xlabel("x, cm")
    ax.set_ylabel("y, cm")
    ax.set_zlabel("z, cm")
    ax.set_title(
        f"{name}: link-frame point while pushing (truth travels {100 * travel:.1f} cm)",
        fontsize=9,
    )
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--out", default=str(ROOT / "out" / "contacts"))
    ap.add_argument("--tag", default="")
    ap.add_argument("--figures", default=str(ROOT / "out" / "contacts" / "figures"))
    args = ap.parse_args(argv)
    results = pathlib.Path(args.out) / ("results" + ("-" + args.tag if args.tag else ""))
    fams = load(results)
    if not fams:
        print(f"contacts_plot: no results with series in {results}", file=sys.stderr)
        return 1
    fig_dir = pathlib.Path(args.figures)
    fig_dir.mkdir(parents=True, exist_ok=True)
    error_figure(fams, fig_dir / "contacts_point_error.png")
    slide_figure(fams, fig_dir / "contacts_slide_3d.png")
    print(f"contacts_plot: {fig_dir}/contacts_point_error.png, contacts_slide_3d.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
