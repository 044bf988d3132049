"""contact-eval: score the estimator's logs against the ground truth.

One row per scenario (log file stem) and method (pinv, cpf):

* delay_ms: from the first truth sample whose force magnitude reaches
  `onset_force` (5 N) to the first sample at or after it where the method
  reports a contact (num_contacts > 0). None without a force.
* release_ms: from the end of the force's ramp-down (the first truth
  sample with zero force after the last one with a force) to the end of
  the method's contact (the first sample without num_contacts > 0) that
  is in progress then, or, when it ended earlier, the end of the last
  contact after the onset (negative). inf: still reported at the log's
  end (latched); None: no force, the force never ends, or no detection.
* false_alarms: samples before that onset (the whole log when the truth
  has no force; None without truth) where the method reports a contact;
  detections: all samples where it reports one; residual_in_contact:
  samples of CONTACT_RESIDUAL with in_contact = 1 (the same in both rows).
* link: the most frequent link of contacts[0] over the evaluation window.
* Over the window (default 9.3 s to 9.8 s from the log's first utime,
  both ends included), on the truth samples whose force is at least
  `onset_force`:
  point_cm: mean |p_hat - p| (link frame) over the samples where
  contacts[0] is on the true link; missing_pct: share of samples with no
  estimate or one on another link. alt_point_cm / alt_missing_pct: the same
  with, per sample, the mode (contacts[0] or an alternative) on the true
  link closest to the truth. force_pct / alt_force_pct: mean |f_hat - f| /
  |f| over the same samples, with the same mode's force.
  p1, p2: mean probability of the first two modes (an absent second mode
  counts 0); spread_cm: mean spread of contacts[0].

The metric functions work on plain arrays (`detection_delay_ms`,
`mode_errors`, `evaluate_method`), so benchmark scripts can score
simulated cases without logs.

Targets belong to the scenario: the `targets:` section of its YAML file
(config/scenarios/*.yaml), a mapping method -> metric -> bound, given to
contact-eval with --scenario (one file for every log, or one per log in
order) or as a file of its own with --targets. A log's name plays no part.
Metric "link" must equal its bound, a metric "min_X" must be at least the
bound of X, any other metric at most its bound. A metric that could not be
computed fails its target. Without targets a row's verdict is "-".
"""

import argparse
import json
import math
import pathlib
import sys

import numpy as np

from contact_tools import contract, logdata

#: Force magnitude, N, that defines the contact onset.
ONSET_FORCE_N = 5.0
#: Evaluation window, s from the log's first utime.
DEFAULT_WINDOW = (9.3, 9.8)
METHODS = ("pinv", "cpf")

#: Columns of the printed/Markdown table: (key, header, format).
COLUMNS = [
    ("scenario", "scenario", "{}"),
    ("method", "method", "{}"),
    ("true_link", "true link", "{}"),
    ("link", "link", "{}"),
    ("delay_ms", "delay ms", "{:.1f}"),
    ("release_ms", "release ms", "{:.1f}"),
    ("point_cm", "point cm", "{:.3f}"),
    ("missing_pct", "missing %", "{:.1f}"),
    ("alt_point_cm", "est/alt cm", "{:.3f}"),
    ("alt_missing_pct", "alt missing %", "{:.1f}"),
    ("force_pct", "force %", "{:.2f}"),
    ("alt_force_pct", "alt force %", "{:.2f}"),
    ("p1", "p1", "{:.3f}"),
    ("p2", "p2", "{:.3f}"),
    ("spread_cm", "spread cm", "{:.3f}"),
    ("residual_in_contact", "in_contact n", "{}"),
    ("detections", "detections n", "{}"),
    ("false_alarms", "false alarms n", "{}"),
    ("verdict", "verdict", "{}"),
]


class TargetsError(Exception):
    """A targets file that cannot be used."""


# --------------------------------------------------------------------------
# Pure metric functions (arrays in, numbers out).


def onset_index(force, threshold=ONSET_FORCE_N):
    """Index of the first row of force (k, 3) N whose magnitude reaches
    threshold, or None."""
    force = np.asarray(force, dtype=float).reshape(-1, 3)
    mag = np.linalg.norm(np.nan_to_num(force), axis=1)
    hits = np.flatnonzero(mag >= threshold)
    return int(hits[0]) if hits.size else None


def detection_delay_ms(truth_utime, truth_force, est_utime, est_detected, threshold=ONSET_FORCE_N):
    """Detection delay, ms (None: no force or never detected after it).

    truth_utime (k,) us, truth_force (k, 3) N; est_utime (m,) us,
    est_detected (m,) bool (the estimate reports a contact).
    """
    i = onset_index(truth_force, threshold)
    if i is None:
        return None
    onset = int(np.asarray(truth_utime)[i])
    est_utime = np.asarray(est_utime, dtype=np.int64)
    after = np.flatnonzero((est_utime >= onset) & np.asarray(est_detected, dtype=bool))
    if after.size == 0:
        return None
    return (int(est_utime[after[0]]) - onset) * 1e-3


def force_end_utime(truth_utime, truth_force):
    """utime, us, where the force has gone: the first sample with zero force
    after the last one with a force (None: no force, or force at the end)."""
    mag = np.linalg.norm(np.nan_to_num(np.asarray(truth_force, dtype=float).reshape(-1, 3)), axis=1)
    on = np.flatnonzero(mag > 0.0)
    if on.size == 0 or on[-1] + 1 >= mag.size:
        return None
    return int(np.asarray(truth_utime)[on[-1] + 1])


def release_time_ms(truth_utime, truth_force, est_utime, est_detected, threshold=ONSET_FORCE_N):
    """Release time, ms (see the module doc): the reported end of the contact
    minus the end of the force's ramp-down. inf if the contact is still
    reported at the last estimate sample; None without a force end, or if
    nothing was detected after the onset."""
    t_end = force_end_utime(truth_utime, truth_force)
    i_on = onset_index(truth_force, threshold)
    if t_end is None or i_on is None:
        return None
    onset = int(np.asarray(truth_utime)[i_on])
    est_utime = np.asarray(est_utime, dtype=np.int64)
    detected = np.asarray(est_detected, dtype=bool)
    order = np.argsort(est_utime, kind="stable")
    est_utime, detected = est_utime[order], detected[order]
    k = int(np.searchsorted(est_utime, t_end))  # first sample at or after the force end
    if k < est_utime.size and detected[k]:
        after = np.flatnonzero(~detected[k:])
        if after.size == 0:
            return math.inf
        return (int(est_utime[k + after[0]]) - t_end) * 1e-3
    before = np.flatnonzero(detected[:k] & (est_utime[:k] >= onset))
    if before.size == 0:
        return None
    j = before[-1] + 1  # the first sample without contact after the last detected one
    if j >= est_utime.size:
        return math.inf
    return (int(est_utime[j]) - t_end) * 1e-3


def match_samples(ref_utime, utime):
    """For each ref utime the index of the same utime in utime, else -1."""
    ref_utime = np.asarray(ref_utime, dtype=np.int64)
    utime = np.asarray(utime, dtype=np.int64)
    if utime.size == 0:
        return np.full(ref_utime.shape, -1, dtype=np.int64)
    order = np.argsort(utime, kind="stable")
    sorted_utime = utime[order]
    pos = np.searchsorted(sorted_utime, ref_utime)
    pos_c = np.clip(pos, 0, len(sorted_utime) - 1)
    found = sorted_utime[pos_c] == ref_utime
    return np.where(found, order[pos_c], -1)


def mode_errors(true_link, true_point, true_force, mode_link, mode_point, mode_force):
    """Per-sample point and force errors of contacts[0] and of the best mode.

    Inputs aligned per sample: true_link (k,), true_point (k, 3) m link
    frame, true_force (k, 3) N; mode_link (k, M) (0: no mode), mode_point
    (k, M, 3) m, mode_force (k, M, 3) N; mode 0 is contacts[0].
    Returns a dict of (k,) arrays, NaN where no mode is on the true link:
    point (m) and force_rel (|f_hat - f| / |f|) of mode 0; best_point,
    best_force_rel of the mode on the true link closest to the truth, and
    best_mode (its column, -1 none).
    """
    true_link = np.asarray(true_link).reshape(-1)
    k = true_link.size
    mode_link = np.asarray(mode_link).reshape(k, -1)
    m = mode_link.shape[1]
    mode_point = np.asarray(mode_point, dtype=float).reshape(k, m, 3)
    mode_force = np.asarray(mode_force, dtype=float).reshape(k, m, 3)
    true_point = np.asarray(true_point, dtype=float).reshape(k, 3)
    true_force = np.asarray(true_force, dtype=float).reshape(k, 3)

    on_link = (mode_link == true_link[:, None]) & (true_link[:, None] > 0)
    dist = np.linalg.norm(mode_point - true_point[:, None, :], axis=2)
    dist = np.where(on_link, dist, np.inf)
    f_mag = np.linalg.norm(true_force, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        f_rel = np.linalg.norm(mode_force - true_force[:, None, :], axis=2) / f_mag[:, None]
    any_on = on_link.any(axis=1) if m else np.zeros(k, dtype=bool)
    best = np.where(any_on, np.argmin(dist, axis=1) if m else 0, -1)
    rows = np.arange(k)
    pick = np.clip(best, 0, None)
    return {
        "point": np.where(on_link[:, 0], dist[:, 0], np.nan),
        "force_rel": np.where(on_link[:, 0], f_rel[:, 0], np.nan),
        "best_point": np.where(any_on, dist[rows, pick], np.nan),
        "best_force_rel": np.where(any_on, f_rel[rows, pick], np.nan),
        "best_mode": best,
    }


def _mean(values):
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(values.mean()) if values.size else None


def window_mask(utime, t0_utime, window):
    """(k,) bool: utime within [t0 + start, t0 + end] (s), both included."""
    start = t0_utime + int(round(window[0] * 1e6))
    end = t0_utime + int(round(window[1] * 1e6))
    utime = np.asarray(utime, dtype=np.int64)
    return (utime >= start) & (utime <= end)


def evaluate_method(
    truth, estimate, residual=None, t0_utime=None, window=DEFAULT_WINDOW, onset_force=ONSET_FORCE_N
):
    """Metrics of one method (see module doc) as a dict.

    truth, estimate: logdata.Estimates (or None); residual:
    logdata.Residuals or None; t0_utime: origin of the window, us (default
    the earliest utime of truth and estimate).
    """
    if truth is not None and len(truth) == 0:
        truth = None
    if estimate is not None and len(estimate) == 0:
        estimate = None
    if t0_utime is None:
        firsts = [int(s.utime.min()) for s in (truth, estimate) if s is not None]
        t0_utime = min(firsts) if firsts else 0
    out = {key: None for key in METRICS if key not in ("window_samples", "residual_in_contact")}
    out["window_samples"] = 0
    out["residual_in_contact"] = (
        int(np.count_nonzero(residual.in_contact)) if residual is not None else None
    )

    # The truth alone: onset and the window samples to score.
    onset = None
    rows = np.zeros(0, dtype=np.int64)
    if truth is not None:
        i_onset = onset_index(truth.force_base, onset_force)
        if i_onset is not None:
            onset = int(truth.utime[i_onset])
            out["onset_s"] = (onset - t0_utime) * 1e-6
        f_true = np.linalg.norm(np.nan_to_num(truth.force_base), axis=1)
        rows = np.flatnonzero(
            window_mask(truth.utime, t0_utime, window)
            & (truth.num_contacts > 0)
            & (f_true >= onset_force)
        )
        out["window_samples"] = int(rows.size)
        if rows.size:
            out["true_link"] = logdata.most_frequent_link(truth.link_index[rows])
    if estimate is None:
        return out

    # The estimate alone: detections, link, mode probabilities, spread.
    detected = estimate.num_contacts > 0
    out["detections"] = int(np.count_nonzero(detected))
    w_est = window_mask(estimate.utime, t0_utime, window) & detected
    out["link"] = logdata.most_frequent_link(estimate.link_index[w_est])
    if np.any(w_est):
        prob = estimate.mode_probability[w_est]
        out["p1"] = _mean(np.nan_to_num(prob[:, 0]))
        out["p2"] = _mean(np.nan_to_num(prob[:, 1])) if prob.shape[1] > 1 else 0.0
        spread = _mean(estimate.spread[w_est])
        out["spread_cm"] = None if spread is None else 100.0 * spread
    if truth is None:
        return out

    # Against the truth.
    if onset is None:
        out["false_alarms"] = out["detections"]
    else:
        out["false_alarms"] = int(np.count_nonzero(detected & (estimate.utime < onset)))
        out["delay_ms"] = detection_delay_ms(
            truth.utime, truth.force_base, estimate.utime, detected, onset_force
        )
        out["release_ms"] = release_time_ms(
            truth.utime, truth.force_base, estimate.utime, detected, onset_force
        )
    if rows.size == 0:
        return out
    idx = match_samples(truth.utime[rows], estimate.utime)
    found = idx >= 0
    m = estimate.num_modes
    mode_link = np.zeros((rows.size, m), dtype=np.int64)
    mode_point = np.full((rows.size, m, 3), np.nan)
    mode_force = np.full((rows.size, m, 3), np.nan)
    mode_link[found] = estimate.mode_link[idx[found]]
    mode_point[found] = estimate.mode_point_link[idx[found]]
    mode_force[found] = estimate.mode_force_base[idx[found]]
    err = mode_errors(
        truth.link_index[rows],
        truth.point_link[rows],
        truth.force_base[rows],
        mode_link,
        mode_point,
        mode_force,
    )
    n = rows.size
    point = _mean(err["point"])
    best = _mean(err["best_point"])
    out["point_cm"] = None if point is None else 100.0 * point
    out["alt_point_cm"] = None if best is None else 100.0 * best
    out["missing_pct"] = 100.0 * np.count_nonzero(np.isnan(err["point"])) / n
    out["alt_missing_pct"] = 100.0 * np.count_nonzero(np.isnan(err["best_point"])) / n
    force = _mean(err["force_rel"])
    best_force = _mean(err["best_force_rel"])
    out["force_pct"] = None if force is None else 100.0 * force
    out["alt_force_pct"] = None if best_force is None else 100.0 * best_force
    return out


def evaluate_log(data, window=DEFAULT_WINDOW, onset_force=ONSET_FORCE_N, targets=None):
    """Rows (one per method present or not) for a logdata.LogData;
    targets: method -> metric -> bound (the scenario's), or None."""
    rows = []
    for method in METHODS:
        row = {"scenario": data.name, "method": method, "log": str(data.path)}
        row.update(
            evaluate_method(
                data.truth,
                data.estimates(method),
                data.residual,
                data.t0_utime,
                window,
                onset_force,
            )
        )
        row["has_truth"] = data.truth is not None
        row["window_s"] = list(window)
        apply_targets(row, dict((targets or {}).get(method) or {}))
        rows.append(row)
    return rows


# --------------------------------------------------------------------------
# Targets.


#: Relative slack on the bounds, so that a value equal to its bound up to
#: rounding (1.0000000000000002 cm against 1 cm) passes.
BOUND_RTOL = 1e-9


def check_target(metric, bound, value):
    """(operator text, passed) for one bound."""
    if metric == "link":
        return "==", value is not None and int(value) == int(bound)
    slack = BOUND_RTOL * max(1.0, abs(bound))
    if metric.startswith("min_"):
        return ">=", value is not None and value >= bound - slack
    return "<=", value is not None and value <= bound + slack


def apply_targets(row, bounds):
    """Add row["targets"] (list of dicts) and row["verdict"]."""
    results = []
    for metric, bound in bounds.items():
        key = metric[4:] if metric.startswith("min_") else metric
        if key not in row:
            raise TargetsError(f"unknown metric in targets: {metric!r}")
        value = row[key]
        op, passed = check_target(metric, bound, value)
        results.append(
            {"metric": key, "op": op, "bound": bound, "value": value, "pass": bool(passed)}
        )
    row["targets"] = results
    if not results:
        row["verdict"] = "-"
    elif all(r["pass"] for r in results):
        row["verdict"] = "PASS"
    else:
        failed = [r["metric"] for r in results if not r["pass"]]
        row["verdict"] = "FAIL (" + ", ".join(failed) + ")"
    return row


#: Metrics a target may bound (min_X bounds X from below).
METRICS = (
    "true_link",
    "link",
    "onset_s",
    "delay_ms",
    "release_ms",
    "point_cm",
    "missing_pct",
    "alt_point_cm",
    "alt_missing_pct",
    "force_pct",
    "alt_force_pct",
    "p1",
    "p2",
    "spread_cm",
    "detections",
    "false_alarms",
    "window_samples",
    "residual_in_contact",
)


def check_targets(targets, where="targets"):
    """Validate a targets mapping method -> metric -> bound; returns it
    (None and {} give {}). Raises TargetsError naming the key."""
    if targets is None:
        return {}
    if not isinstance(targets, dict):
        raise TargetsError(f"{where}: expected a mapping method -> metric -> bound")
    for method, bounds in targets.items():
        if method not in METHODS or not isinstance(bounds, dict):
            raise TargetsError(
                f"{where}.{method}: expected a method in {METHODS} with a mapping metric -> bound"
            )
        for metric, bound in bounds.items():
            key = metric[4:] if str(metric).startswith("min_") else metric
            if key not in METRICS:
                raise TargetsError(f"{where}.{method}.{metric}: unknown metric")
            if isinstance(bound, bool) or not isinstance(bound, (int, float)):
                raise TargetsError(f"{where}.{method}.{metric}: bound must be a number")
    return targets


def load_targets(path):
    """Targets from a file: a scenario YAML (its `targets:` section, none:
    {}), or a JSON/YAML file holding only method -> metric -> bound."""
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise TargetsError(f"{path}: {exc}") from exc
    try:
        if path.suffix.lower() in (".yaml", ".yml"):
            import yaml

            data = yaml.safe_load(text)
        else:
            data = json.loads(text)
    except Exception as exc:
        raise TargetsError(f"{path}: cannot parse: {exc}") from exc
    if isinstance(data, dict) and not (set(data) <= set(METHODS)):
        # A scenario file: its targets section.
        if "targets" not in data and "model" not in data:
            raise TargetsError(
                f"{path}: expected a scenario file (targets: section) or a "
                "mapping method -> metric -> bound"
            )
        return check_targets(data.get("targets"), f"{path}: targets")
    return check_targets(data, str(path))


# --------------------------------------------------------------------------
# Output.


def _cell(row, key, fmt):
    value = row.get(key)
    text = "n/a" if value is None else fmt.format(value)
    for target in row.get("targets", []):
        if target["metric"] == key:
            verdict = "PASS" if target["pass"] else "FAIL"
            text += f" [{target['op']}{target['bound']:g} {verdict}]"
    return text


def format_table(rows, markdown=False):
    """The rows as an aligned text table, or a Markdown table."""
    headers = [h for _, h, _ in COLUMNS]
    cells = [[_cell(r, k, f) for k, _, f in COLUMNS] for r in rows]
    if markdown:
        lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
        lines += ["| " + " | ".join(c) + " |" for c in cells]
        return "\n".join(lines) + "\n"
    widths = [max([len(h)] + [len(c[i]) for c in cells]) for i, h in enumerate(headers)]
    lines = [
        "  ".join(h.ljust(w) for h, w in zip(headers, widths)),
        "  ".join("-" * w for w in widths),
    ]
    lines += ["  ".join(c.ljust(w) for c, w in zip(cell, widths)) for cell in cells]
    return "\n".join(lines) + "\n"


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return None if not math.isfinite(value) else float(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def markdown_report(rows, window, onset_force):
    """eval.md: a short legend and the table."""
    return (
        "# Contact estimation: evaluation\n\n"
        f"Window {window[0]:g} s to {window[1]:g} s from each log's first "
        f"utime; contact onset = truth force >= {onset_force:g} N. "
        "point/force errors over the samples where the estimate is on the "
        "true link (missing % = no estimate or wrong link); est/alt = the "
        "closest of the estimate and its alternatives on the true link. "
        "Bounds in brackets.\n\n" + format_table(rows, markdown=True)
    )


def parse_args(argv=None):
    parser = argparse.ArgumentParser(
        prog="contact-eval",
        description="Score contact-estimation logs "
        f"({contract.CONTACT_PINV}, {contract.CONTACT_CPF}) "
        "against the ground truth "
        f"({contract.CONTACT_TRUTH}): "
        "detection delay, isolated link, final point and force "
        "errors, mode probabilities. Prints a table and writes "
        "eval.md and eval.json.",
    )
    parser.add_argument(
        "logs",
        nargs="+",
        metavar="LOG",
        help="LCM log(s); the file stem names the row (it does not choose the targets)",
    )
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="directory for eval.md and eval.json (created)"
    )
    parser.add_argument(
        "--window",
        nargs=2,
        type=float,
        default=list(DEFAULT_WINDOW),
        metavar=("START", "END"),
        help="evaluation window, s from the log's first utime (default %(default)s)",
    )
    parser.add_argument(
        "--onset-force",
        type=float,
        default=ONSET_FORCE_N,
        metavar="N",
        help="force magnitude that defines the contact onset, N (default %(default)s)",
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--scenario",
        action="append",
        metavar="YAML",
        help="scenario file whose targets: section holds the targets; once for "
        "all logs, or once per log in their order",
    )
    group.add_argument(
        "--targets",
        metavar="FILE",
        help="targets for every log: a JSON or YAML file method -> metric -> bound "
        "(or a scenario file)",
    )
    group.add_argument("--no-targets", action="store_true", help="no targets, no PASS/FAIL")
    parser.add_argument("--check", action="store_true", help="exit 1 if any target fails")
    parser.add_argument(
        "--allow-damaged",
        action="store_true",
        help="read damaged logs: skip what is not a whole "
        "event (warned on stderr) instead of failing",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)
    if args.window[1] < args.window[0]:
        parser.error("--window: END must not be before START")
    if args.scenario and len(args.scenario) not in (1, len(args.logs)):
        parser.error(
            f"--scenario: {len(args.scenario)} given for {len(args.logs)} logs "
            "(give one for all, or one per log)"
        )
    return args


def main(argv=None):
    """Entry point of contact-eval; returns the exit status."""
    args = parse_args(argv)

    def say(text):
        if not args.quiet:
            print(f"contact-eval: {text}", file=sys.stderr, flush=True)

    try:
        if args.scenario:
            per_log = [load_targets(f) for f in args.scenario]
            per_log = per_log * len(args.logs) if len(per_log) == 1 else per_log
        elif args.targets:
            per_log = [load_targets(args.targets)] * len(args.logs)
        else:
            if not args.no_targets:
                say("no --scenario or --targets: no targets, no PASS/FAIL")
            per_log = [{}] * len(args.logs)
        rows = []
        for path, targets in zip(args.logs, per_log):
            say(f"reading {path}")
            data = logdata.read_log(
                path,
                progress=None if args.quiet else (lambda text: say(text)),
                allow_damaged=args.allow_damaged,
            )
            for line in logdata.describe_damage(path, data.damage):
                print(f"contact-eval: warning: {line}", file=sys.stderr)
            missing = [
                channel
                for role, channel in logdata.DEFAULT_CHANNELS.items()
                if role in ("truth", "residual", "pinv", "cpf") and getattr(data, role) is None
            ]
            if missing:
                say(f"{path}: no {', '.join(missing)} in this log")
            rows.extend(evaluate_log(data, tuple(args.window), args.onset_force, targets))
    except (logdata.LogError, TargetsError) as exc:
        print(f"contact-eval: error: {exc}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "eval.md").write_text(markdown_report(rows, args.window, args.onset_force))
        (out / "eval.json").write_text(
            json.dumps(
                _json_safe(
                    {"window_s": args.window, "onset_force_n": args.onset_force, "rows": rows}
                ),
                indent=2,
            )
            + "\n"
        )
    except OSError as exc:
        print(f"contact-eval: error: {out}: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(format_table(rows))
    say(f"wrote {out / 'eval.md'} and {out / 'eval.json'}")
    if args.check and any(r["verdict"].startswith("FAIL") for r in rows):
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
