"""contact-excite: an exciting, contact-free trajectory for identification.

Per joint j a finite Fourier series (Swevers, Ganseman, De Schutter and Van
Brussel, "Optimal robot excitation and identification", IEEE T-RA 1997):

    q_j(t) = q_off_j + sum_{l=1..N} a_jl / (w l) sin(w l t) - b_jl / (w l) cos(w l t)

with w = 2 pi / period. The series is periodic; it starts (t = 0) and ends
(after whole periods) at rest at the posture q0: sum_l a_jl = 0 (qd = 0),
sum_l l b_jl = 0 (qdd = 0) and q_off_j = q0_j + sum_l b_jl / (w l) (q = q0).
The last harmonic's a and b are solved from those constraints, the others
are free.

Limits: every candidate is scaled per joint (q - q0, qd, qdd are all linear in
that joint's coefficients) to fit the URDF position limits shrunk by
--position-margin, the URDF velocity limits times --velocity-fraction and the
acceleration bound --max-acceleration; the scale also never exceeds one, so a
trajectory never leaves its bounds. The optimiser (scipy.optimize.minimize,
L-BFGS-B with finite differences, --restarts random starts from --seed)
minimises log10 of the condition number of the base-parameter regressor
(identify.BaseParameters, 10 inertial parameters per link reduced by QR)
sampled --cond-samples times per period. Self-collision and the workspace
are not checked: look at the trajectory (or play it slowly) before a robot
does.

Outputs: a CSV (t, q_1..q_n, qd_1..qd_n, qdd_1..qdd_n; rad, rad/s, rad/s^2,
at --rate Hz, default 1 kHz) that a position controller can play, and a YAML
of the coefficients (period, harmonics, a, b, q_offset, q0 per joint) that
`FourierTrajectory.from_yaml` evaluates again.
"""

import argparse
import dataclasses
import math
import pathlib
import sys

import numpy as np
import yaml

#: The paper's posture q0 for a 7-joint arm (rad).
PAPER_Q0 = (0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, math.pi / 4)


@dataclasses.dataclass
class FourierTrajectory:
    """Finite Fourier series per joint: a, b (n, N) rad/s; q_offset (n,)."""

    period: float
    a: np.ndarray
    b: np.ndarray
    q_offset: np.ndarray
    q0: np.ndarray
    periods: int = 1

    @property
    def harmonics(self):
        return self.a.shape[1]

    @property
    def duration(self):
        return self.period * self.periods

    def evaluate(self, t):
        """q, qd, qdd at the times t (k,): arrays (k, n)."""
        t = np.asarray(t, dtype=float)
        w = 2 * math.pi / self.period
        ell = np.arange(1, self.harmonics + 1)
        wl = w * ell  # (N,)
        s = np.sin(np.outer(t, wl))  # (k, N)
        c = np.cos(np.outer(t, wl))
        q = self.q_offset + s @ (self.a / wl).T - c @ (self.b / wl).T
        qd = c @ self.a.T + s @ self.b.T
        qdd = -s @ (self.a * wl).T + c @ (self.b * wl).T
        return q, qd, qdd

    def to_dict(self):
        return {
            "form": "q_j(t) = q_offset_j + sum_l a_jl/(w l) sin(w l t) - b_jl/(w l) cos(w l t),"
            " w = 2 pi / period",
            "period": float(self.period),
            "periods": int(self.periods),
            "harmonics": int(self.harmonics),
            "joints": [
                {
                    "q0": float(self.q0[j]),
                    "q_offset": float(self.q_offset[j]),
                    "a": [float(x) for x in self.a[j]],
                    "b": [float(x) for x in self.b[j]],
                }
                for j in range(self.a.shape[0])
            ],
        }

    @classmethod
    def from_dict(cls, d):
        joints = d["joints"]
        return cls(
            period=float(d["period"]),
            a=np.array([j["a"] for j in joints], dtype=float),
            b=np.array([j["b"] for j in joints], dtype=float),
            q_offset=np.array([j["q_offset"] for j in joints], dtype=float),
            q0=np.array([j["q0"] for j in joints], dtype=float),
            periods=int(d.get("periods", 1)),
        )

    @classmethod
    def from_yaml(cls, path):
        with open(path) as f:
            return cls.from_dict(yaml.safe_load(f))


@dataclasses.dataclass
class Bounds:
    """Per joint: lower, upper (rad, margin applied), vmax (rad/s), amax (rad/s^2)."""

    lower: np.ndarray
    upper: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray


def make_bounds(model, position_margin=0.1, velocity_fraction=0.8, max_acceleration=3.0):
    lower = np.asarray(model.lowerPositionLimit, dtype=float) + position_margin
    upper = np.asarray(model.upperPositionLimit, dtype=float) - position_margin
    vmax = np.asarray(model.velocityLimit, dtype=float) * velocity_fraction
    amax = np.broadcast_to(np.asarray(max_acceleration, dtype=float), lower.shape).copy()
    return Bounds(lower, upper, vmax, amax)


def _complete(free_a, free_b):
    """Full (n, N) a, b from the free (n, N-1) ones: sum a = 0, sum l b = 0."""
    n, m = free_a.shape
    big_n = m + 1
    ell = np.arange(1, m + 1)
    a = np.hstack([free_a, -free_a.sum(axis=1, keepdims=True)])
    b = np.hstack([free_b, -(free_b @ ell)[:, None] / big_n])
    return a, b


def _build(free, n, harmonics, period, q0, bounds, t_check):
    """Trajectory from the free coefficients, scaled per joint into the bounds."""
    m = harmonics - 1
    free = free.reshape(2, n, m)
    a, b = _complete(free[0], free[1])
    w = 2 * math.pi / period
    wl = w * np.arange(1, harmonics + 1)
    traj = FourierTrajectory(period, a, b, q0 + (b / wl).sum(axis=1), q0.copy())
    q, qd, qdd = traj.evaluate(t_check)
    dev = q - q0
    with np.errstate(divide="ignore", invalid="ignore"):
        s_hi = np.where(dev.max(0) > 0, (bounds.upper - q0) / dev.max(0), np.inf)
        s_lo = np.where(dev.min(0) < 0, (bounds.lower - q0) / dev.min(0), np.inf)
        s_v = bounds.vmax / np.abs(qd).max(0)
        s_a = bounds.amax / np.abs(qdd).max(0)
    scale = np.nanmin(np.vstack([s_hi, s_lo, s_v, s_a, np.ones(n)]), axis=0)
    scale = np.clip(scale, 0.0, 1.0) * 0.995
    a = a * scale[:, None]
    b = b * scale[:, None]
    return FourierTrajectory(period, a, b, q0 + (b / wl).sum(axis=1), q0.copy())


def regressor_condition(model, base, traj, samples):
    """Condition number of the stacked base regressor at `samples` times per period."""
    t = np.linspace(0, traj.period, samples, endpoint=False)
    q, qd, qdd = traj.evaluate(t)
    w = base.regressor(model, q, qd, qdd)
    return float(np.linalg.cond(w))


def optimise(
    model,
    q0=None,
    period=10.0,
    harmonics=5,
    periods=1,
    bounds=None,
    restarts=3,
    seed=1,
    cond_samples=150,
    maxiter=40,
    base=None,
    log=None,
):
    """The best trajectory over `restarts` seeded starts; returns (traj, cond)."""
    from scipy.optimize import minimize

    from contact_tools.identify import BaseParameters

    n = model.nv
    q0 = np.asarray(PAPER_Q0[:n] if q0 is None else q0, dtype=float)
    if q0.shape != (n,):
        raise ValueError(f"q0 has {q0.size} values, the model {n} joints")
    bounds = bounds or make_bounds(model)
    if np.any(q0 < bounds.lower) or np.any(q0 > bounds.upper):
        raise ValueError("q0 is outside the position limits less the margin")
    base = base or BaseParameters.from_model(model, seed=seed)
    # Limits are checked on 400 samples per cycle of the top harmonic (max error
    # 1 - cos(pi / 400) = 3e-5 relative, well inside the 0.995 safety factor).
    t_check = np.linspace(0, period, 400 * harmonics, endpoint=False)
    rng = np.random.default_rng(seed)
    dim = 2 * n * (harmonics - 1)

    def cost(x):
        traj = _build(x, n, harmonics, period, q0, bounds, t_check)
        return math.log10(regressor_condition(model, base, traj, cond_samples))

    best = None
    for r in range(max(1, restarts)):
        x0 = rng.normal(0.0, 0.5, dim)
        res = minimize(cost, x0, method="L-BFGS-B", options={"maxiter": maxiter, "eps": 1e-4})
        if log:
            log(f"  start {r + 1}/{restarts}: condition number {10**res.fun:.1f}")
        if best is None or res.fun < best.fun:
            best = res
    traj = _build(best.x, n, harmonics, period, q0, bounds, t_check)
    traj.periods = int(periods)
    return traj, regressor_condition(model, base, traj, cond_samples)


def write_csv(path, traj, rate=1000.0):
    """t, q, qd, qdd at `rate` Hz over the whole trajectory, end sample included."""
    k = int(round(traj.duration * rate))
    t = np.arange(k + 1) / rate
    q, qd, qdd = traj.evaluate(t)
    n = q.shape[1]
    header = ["t"] + [f"q{j + 1}" for j in range(n)]
    header += [f"qd{j + 1}" for j in range(n)] + [f"qdd{j + 1}" for j in range(n)]
    np.savetxt(
        path,
        np.column_stack([t, q, qd, qdd]),
        delimiter=",",
        header=",".join(header),
        comments="",
        fmt="%.9g",
    )
    return t, q, qd, qdd


def main(argv=None):
    p = argparse.ArgumentParser(prog="contact-excite", description=__doc__.split("\n\n")[0])
    p.add_argument("urdf", help="the robot's URDF")
    p.add_argument("--out", default="excitation", help="output prefix: PREFIX.csv, PREFIX.yaml")
    p.add_argument("--q0", type=float, nargs="+", help="rest posture, rad (default: the paper's)")
    p.add_argument("--period", type=float, default=10.0, help="s, the base period")
    p.add_argument("--harmonics", type=int, default=5)
    p.add_argument("--periods", type=int, default=1, help="whole periods in the CSV")
    p.add_argument("--position-margin", type=float, default=0.1, help="rad inside the limits")
    p.add_argument("--velocity-fraction", type=float, default=0.8, help="of the URDF limit")
    p.add_argument("--max-acceleration", type=float, default=3.0, help="rad/s^2, every joint")
    p.add_argument("--restarts", type=int, default=3)
    p.add_argument("--maxiter", type=int, default=40, help="optimiser iterations per start")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rate", type=float, default=1000.0, help="Hz of the CSV")
    args = p.parse_args(argv)
    import pinocchio as pin

    if args.harmonics < 2:
        p.error("--harmonics must be >= 2 (the last one closes the rest constraints)")
    try:
        model = pin.buildModelFromUrdf(str(args.urdf))
    except Exception as exc:  # noqa: BLE001
        print(f"contact-excite: cannot read {args.urdf}: {exc}", file=sys.stderr)
        return 2
    bounds = make_bounds(model, args.position_margin, args.velocity_fraction, args.max_acceleration)
    print("limits used (per joint):")
    for j in range(model.nv):
        print(
            f"  {model.names[j + 1]}: q in [{bounds.lower[j]:.4f}, {bounds.upper[j]:.4f}] rad,"
            f" |qd| <= {bounds.vmax[j]:.4f} rad/s, |qdd| <= {bounds.amax[j]:.4f} rad/s^2"
        )
    try:
        traj, cond = optimise(
            model,
            args.q0,
            args.period,
            args.harmonics,
            args.periods,
            bounds,
            args.restarts,
            args.seed,
            maxiter=args.maxiter,
            log=print,
        )
    except ValueError as exc:
        print(f"contact-excite: {exc}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out)
    write_csv(out.with_suffix(".csv"), traj, args.rate)
    with open(out.with_suffix(".yaml"), "w") as f:
        f.write("# contact-excite: Fourier coefficients (rad/s), see contact_tools/excite.py\n")
        yaml.safe_dump(traj.to_dict(), f, sort_keys=False)
    print(f"condition number of the base regressor: {cond:.2f}")
    print(f"wrote {out.with_suffix('.csv')} and {out.with_suffix('.yaml')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
