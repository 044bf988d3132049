"""The force lead's price on a scalar model of the shipped residual filter.

`cpf.force_lead` makes up the residual's lag: the published magnitude is
fitted to r + lag * slope, the slope a least-squares line through the last
`force_lead` s of residuals (core/src/evidence_window.cpp, leadResidual).
This script feeds exact forces through a scalar copy of the residual's two
stages (the first-order residual of gain K_O over the trapezoid's estimate,
then the output low-pass; core/src/momentum_observer.cpp) and prints, with
and without the lead: the overshoot, the time to 95 % of a step's force,
the error on a 1 Hz sine, and how much white noise grows at a still force.
It is a model of the filter alone, not of the arm or the window's fit.

    python bench/force_lead.py [--gain 100] [--output-filter 0.005] [--window 0.03]
"""

import argparse

import numpy as np


def residual(force, dt, gain, output_filter, noise=None):
    """r_filtered per sample for tau_ext = force (exact, or plus noise)."""
    a = np.exp(-gain * dt)
    b = np.exp(-dt / output_filter) if output_filter > 0 else 0.0
    r = rf = 0.0
    prev = force[0]
    out = np.empty_like(force)
    for k, f in enumerate(force):
        tau = 0.5 * (f + prev) + (0.0 if noise is None else noise[k])
        prev = f
        r = a * r + (1 - a) * tau
        rf = b * rf + (1 - b) * r
        out[k] = rf
    return out


def ramp_lag(dt, gain, output_filter):
    """residualRampLag: the trapezoid's dt/2, dt a/(1-a), dt b/(1-b)."""
    a = np.exp(-gain * dt)
    b = np.exp(-dt / output_filter) if output_filter > 0 else 0.0
    return dt * (0.5 + a / (1 - a)) + dt * b / (1 - b)


def lead(r, dt, lag, window, minimum=5):
    """r + lag * slope of the least-squares line over the last window s."""
    n = int(round(window / dt))
    out = r.copy()
    for k in range(len(r)):
        lo = max(0, k - n)
        if k - lo + 1 < minimum:
            continue
        x = dt * (np.arange(lo, k + 1) - k)
        out[k] = r[k] + lag * np.polyfit(x, r[lo : k + 1], 1)[0]
    return out


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--gain", type=float, default=100.0, help="observer.gain, 1/s")
    ap.add_argument("--output-filter", type=float, default=0.005, help="observer.output_filter, s")
    ap.add_argument("--window", type=float, default=0.03, help="cpf.force_lead, s")
    ap.add_argument("--dt", type=float, default=1e-3, help="sample interval, s")
    args = ap.parse_args()
    dt = args.dt
    lag = ramp_lag(dt, args.gain, args.output_filter)
    t = np.arange(int(1.2 / dt)) * dt
    onset = 0.05
    cases = {
        "step": (t >= onset).astype(float),
        "20 ms rise": np.clip((t - onset) / 0.02, 0, 1),
        "0.2 s ramp": np.clip((t - onset) / 0.2, 0, 1),
    }
    print(f"ramp lag {1e3 * lag:.2f} ms; lead window {1e3 * args.window:.0f} ms")
    head = "95 % reached (raw / lead), ms after the rise"
    print(f"{'force':12s} {'overshoot, lead':>16s} {head:>46s}")
    for name, force in cases.items():
        r = residual(force, dt, args.gain, args.output_filter)
        led = lead(r, dt, lag, args.window)
        end = onset + {"step": 0.0, "20 ms rise": 0.02, "0.2 s ramp": 0.2}[name]
        reach = [1e3 * (t[np.argmax(y >= 0.95)] - end) for y in (r, led)]
        print(f"{name:12s} {100 * (led.max() - 1):15.1f}% {reach[0]:27.1f} / {reach[1]:.1f}")
    sine = np.where(t >= onset, 25 + 15 * np.sin(2 * np.pi * (t - onset)), 0.0)
    r = residual(sine, dt, args.gain, args.output_filter)
    led = lead(r, dt, lag, args.window)
    m = t > 0.3
    err = [100 * np.median(np.abs(y[m] - sine[m]) / sine[m]) for y in (r, led)]
    print(f"1 Hz, 10-40 N: median error {err[0]:.2f} % raw, {err[1]:.2f} % with the lead")
    noise = np.random.default_rng(1).standard_normal(len(t))
    still = np.ones_like(t)
    r = residual(still, dt, args.gain, args.output_filter, noise)
    led = lead(r, dt, lag, args.window)
    print(f"white noise at a still force: std x{led[m].std() / r[m].std():.2f} with the lead")


if __name__ == "__main__":
    main()
