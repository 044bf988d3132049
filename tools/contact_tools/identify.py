"""contact-identify: dynamic parameters of the arm from contact-free motion.

Library and command line. The model (Gautier and Khalil; Swevers et al.):

    tau = Y(q, qd, qdd) pi + Fv qd + Fc tanh(qd / v_s) + tau_0

with Y Pinocchio's joint-torque regressor (pin.computeJointTorqueRegressor,
10 inertial parameters per link: m, m c_x, m c_y, m c_z, Ixx, Ixy, Iyy, Ixz,
Iyz, Izz at the joint frame), friction Fv, Fc per joint (tanh smoothing v_s
as contactd's observer.friction.smoothing_velocity) and a torque offset
tau_0 per joint (friction and offsets only when asked).

Base parameters (`BaseParameters`): Y is stacked at random samples (q
uniform within the limits, qd, qdd uniform in +-velocity limit, +-5 rad/s^2;
default 60 samples, seeded); QR with column pivoting (scipy.linalg.qr)
keeps the columns whose |R_ii| > BASE_TOLERANCE * |R_00| (1e-8, relative):
beta = pi_B + K pi_D, K = R_BB^-1 R_BD. Columns of Y that vanish at every
sample (e.g. link 1's mass) do not enter beta at all.

Data (`preprocess`): q and qd are low-pass filtered zero-phase
(scipy.signal.butter order 4, cutoff 20 Hz by default, applied forward and
backward with scipy.signal.filtfilt: order 8, no phase lag), qdd is the
central difference (numpy.gradient) of the filtered qd, and tau is filtered
by the same filter so that all signals see the same attenuation ("parallel
filtering"); so is the Coulomb column tanh(qd / v_s) of the raw qd (the
term is not linear in qd). The first and last 0.1 s of each log are dropped (filter edge
effects). The samples are then decimated to 200 Hz by default (10x the
cutoff: nothing above it is left to alias); 60 s at 1 kHz thus cost 12000
regressor evaluations.

Estimation (`identify`): refused with too little data (fewer than 10
decimated samples per parameter: 2.2 s at 200 Hz for the 43 base
parameters of the LWR4+) or too little excitation (a column-scaled singular
value below 1e-6 of the largest: the parameters of its singular vector are
named). A Huber-weighted iteratively reweighted least
squares gives robust residuals; contact-like spans are found on them
(`find_outlier_spans`: the 50 ms moving mean of each joint's residual
beyond OUTLIER_SIGMA = 8 robust standard deviations of that moving mean
(and beyond OUTLIER_FLOOR = 0.05 N m),
spans merged when closer than 0.1 s and padded by 0.1 s). Then a weighted
least squares with each joint's rows divided by its torque noise sigma_j
(the robust residual standard deviation of that joint). Covariance:
sigma-weighted (W^T W)^-1, scaled by the residual variance ratio and by the
sample correlation factor max(1, rate / (2 cutoff)) of the filtered and
decimated data; base-parameter std are its diagonal's roots.

Physical consistency (`consistent_parameters`): per link the log-Cholesky
parameters theta (pin.LogCholeskyParameters; pseudo-inertia = U U^T, so
mass > 0, inertia positive definite, triangle inequalities hold for every
theta) and a scipy.optimize.least_squares over all links of
[W (E pi(theta) - beta) ; sqrt(prior) (pi(theta) - pi_nominal) / scale],
W^T W the inverse of the base parameters' covariance (`whitening`: the
Mahalanobis distance, so that a combination the data fix well, e.g. joint
2's gravity terms against its offset, is kept even when its parameters'
own std are large; projection "diagonal", W = diag(1 / std_beta), was the
rule before): the identified base parameters within their covariance, otherwise as close
to the nominal URDF as possible (scale: 10 % of the nominal mass, 1 cm lever
arm, (3 cm)^2 gyration per link), plus a weak prior (weight 0.1) on theta -
theta_nominal that keeps thin links (a flange disc) away from a singular
pseudo-inertia where the data do not say otherwise. Full parameters that enter no base
parameter are not excited by any motion: they keep (up to the coupling of
the log-Cholesky map) their nominal values and are listed by name.
Friction and offsets are then fitted again with the consistent set fixed
(`refit_friction_offsets`). Measured (bench/model_error.py, seed 7, 3 s of
excitation, validation RMS on joint 2 of the consistent set over the
least-squares fit's): own-std weights, no refit 16.8x; covariance, no
refit 16.2x; own std with refit 3.8x; covariance with refit 1.04x (60 s:
1.00x in every case).

Re-zeroing (`rezero`, --rezero REST_LOG): offsets = mean(tau - g(q)) of a
log of the arm at rest with the config's model (see `rest_offsets`).
A changed tool (`payload`, --payload LOG): the last body's 10 parameters
(and with --offsets the offsets) by weighted least squares with every
other parameter, friction and (without --offsets) the offsets of the
config fixed, projected onto a physically consistent set in the metric of
their covariance (`project_link`).

Model error for the detector (`model_error_data`, DIR/model_error.yaml,
referenced as detector.model_error by the generated contactd.yaml): the
covariance Sigma_b of the identified [beta, Fv, Fc, tau0] above, as a
lower-triangular factor L (Sigma_b = L L^T; `covariance_factor` also handles
a singular pinv covariance), the regressor columns of beta, and which
friction / offset columns follow. contactd computes per sample
sigma_model_j = |L^T y_b,j^T| with y_b,j row j of that base regressor from
its own C++ regressor (core/src/dynamics.cpp, checked against
`model_error_sigma` in tests/python/test_model_error.py), the acceleration
estimated causally, the rows filtered like the residual.

Recommended detector.base_threshold (`recommended_threshold`). The detector
fires when |r_j| > base_j + k_sigma sigma_j (+ k_model sigma_model_j), where
sigma_j is its predicted noise of r. The noise is therefore already covered
by k_sigma sigma_j; base_j has to cover only what the noise model does not,
the model error as r sees it. The old recommendation, 1.5 x max |tau_pred -
tau_meas| of the filtered torques, counted the noise a second time (the max
of 60,000 noisy samples is 4-5 sigma of the torque noise) and did not see
the model error the way the residual does (through K_O and the output
filter). So the residual itself is computed: `observer_residual` replays
contactd's momentum observer (core/src/momentum_observer.cpp, trapezoid,
exact first-order step, output low-pass; checked against contactd --replay
to 1e-8 N m in tests/python/test_model_error.py) on the raw validation
samples (identification samples without --validate, outlier spans left
out) with the parameters as written (inertials, friction clipped at 0,
offsets), and `detector_noise` gives the detector's sigma_j(t) at every
sample. What base_j must cover is need_j = max_t (|r_j(t)| - k_sigma
sigma_j(t)) after the warm-up: the smallest allowance for which this data
would raise no detection, the noise as the detector counts it subtracted
sample by sample. The recommendation is max(THRESHOLD_FLOOR, THRESHOLD_MARGIN
x need_j): the margin 1.5 for motions the validation did not cover, the
floor 0.05 N m (the default base_threshold, the allowance the exact model
is run with) because with an exact model need_j is at or below zero (a
5-sigma noise excursion is rare) and a zero allowance would leave only the
noise model, which is itself an approximation. The same procedure with the
plant's true parameters gives what the exact model needs, so the ratio of
the two is the issue's "<= 1.5x" figure (bench/model_error.py prints it).
"""

import argparse
import copy
import dataclasses
import json
import math
import os
import pathlib
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np
import yaml

#: Relative |R_ii| tolerance of the QR with column pivoting for the base parameters.
BASE_TOLERANCE = 1e-8
#: Names of the 10 inertial parameters of a link, Pinocchio's order.
PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: Outlier (contact) threshold, robust std of the 50 ms moving-mean residual.
OUTLIER_SIGMA = 8.0
#: ... and never below this many N m (a noise-free fit has a tiny robust std).
OUTLIER_FLOOR = 0.05
#: Default filter cutoff (Hz) and decimated rate (Hz).
DEFAULT_CUTOFF = 20.0
DEFAULT_RATE = 200.0
#: Recommended detector.base_threshold = max(floor, margin * max_t (|r_j| - k_sigma sigma_j)).
THRESHOLD_MARGIN = 1.5
THRESHOLD_FLOOR = 0.05


class IdentificationError(Exception):
    """Input that cannot be identified; the message says why."""


def _regressor(model, data, q, qd, qdd):
    import pinocchio as pin

    return pin.computeJointTorqueRegressor(model, data, q, qd, qdd)


def full_regressor(model, q, qd, qdd):
    """Stacked joint-torque regressor (k n, 10 n_links), rows sample-major."""
    data = model.createData()
    k = len(q)
    n = model.nv
    out = np.empty((k * n, 10 * (model.njoints - 1)))
    for i in range(k):
        out[i * n : (i + 1) * n] = _regressor(model, data, q[i], qd[i], qdd[i])
    return out


def nominal_parameters(model):
    """The model's inertial parameters (10 n_links,)."""
    return np.concatenate(
        [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    )


def body_names(model):
    """Per moving joint, the name of the link it moves (its first body frame)."""
    import pinocchio as pin

    names = [model.names[i] for i in range(model.njoints)]
    for i in range(1, model.njoints):
        for f in model.frames:
            if f.type == pin.FrameType.BODY and f.parentJoint == i:
                names[i] = f.name
                break
    return names[1:]


def parameter_names(model):
    """'<link>.<parameter>' for the 10 parameters of each moving link."""
    return [f"{b}.{p}" for b in body_names(model) for p in PARAMETER_NAMES]


@dataclasses.dataclass
class BaseParameters:
    """beta = E pi: columns `independent` of pi plus K times `dependent`."""

    independent: np.ndarray
    dependent: np.ndarray
    K: np.ndarray
    names: list
    n_full: int
    zero: np.ndarray  # full parameters in no base parameter

    @classmethod
    def from_model(cls, model, seed=0, samples=60, tol=BASE_TOLERANCE):
        from scipy.linalg import qr

        rng = np.random.default_rng(seed)
        lo = np.maximum(model.lowerPositionLimit, -np.pi)
        hi = np.minimum(model.upperPositionLimit, np.pi)
        vmax = np.minimum(model.velocityLimit, 5.0)
        q = rng.uniform(lo, hi, (samples, model.nv))
        qd = rng.uniform(-vmax, vmax, (samples, model.nv))
        qdd = rng.uniform(-5, 5, (samples, model.nv))
        w = full_regressor(model, q, qd, qdd)
        _, r, piv = qr(w, mode="economic", pivoting=True)
        d = np.abs(np.diag(r))
        rank = int(np.sum(d > tol * d[0]))
        ind, dep = piv[:rank], piv[rank:]
        k = np.linalg.solve(r[:rank, :rank], r[:rank, rank:])
        k[np.abs(k) < 1e-10] = 0.0
        full = parameter_names(model)
        names = []
        for i in range(rank):
            terms = [full[ind[i]]] + [
                f"{k[i, j]:+.4g} {full[dep[j]]}" for j in range(len(dep)) if k[i, j] != 0
            ]
            names.append(" ".join(terms))
        e = np.zeros((rank, w.shape[1]))
        e[np.arange(rank), ind] = 1.0
        e[:, dep] = k
        zero = np.flatnonzero(np.all(e == 0, axis=0))
        return cls(ind, dep, k, names, w.shape[1], zero)

    @property
    def size(self):
        return len(self.independent)

    @property
    def E(self):
        e = np.zeros((self.size, self.n_full))
        e[np.arange(self.size), self.independent] = 1.0
        e[:, self.dependent] = self.K
        return e

    def of(self, pi):
        """Base parameters of a full parameter vector."""
        return self.E @ pi

    def regressor(self, model, q, qd, qdd):
        return full_regressor(model, q, qd, qdd)[:, self.independent]


@dataclasses.dataclass
class Params:
    """A full parameter set: pi (10 n_links,), fv, fc, offset (n,), v_s."""

    pi: np.ndarray
    fv: np.ndarray
    fc: np.ndarray
    offset: np.ndarray
    smoothing_velocity: float = 0.01

    @classmethod
    def nominal(cls, model, smoothing_velocity=0.01):
        z = np.zeros(model.nv)
        return cls(nominal_parameters(model), z, z.copy(), z.copy(), smoothing_velocity)


def model_with(model, pi):
    """A copy of the model with the inertial parameters pi."""
    import pinocchio as pin

    m = copy.deepcopy(model)
    for i in range(1, model.njoints):
        m.inertias[i] = pin.Inertia.FromDynamicParameters(np.asarray(pi[10 * (i - 1) : 10 * i]))
    return m


def predict(model, params, q, qd, qdd, coulomb=None):
    """Joint torques (k, n) of the parameter set (Params or pi) at the samples.

    coulomb: the Coulomb regressor tanh(qd / v_s) if given (Samples.coulomb),
    else computed from qd."""
    import pinocchio as pin

    if not isinstance(params, Params):
        params = Params(np.asarray(params), *(np.zeros(model.nv),) * 3)
    m = model_with(model, params.pi)
    d = m.createData()
    tau = np.array([pin.rnea(m, d, q[i], qd[i], qdd[i]) for i in range(len(q))])
    if coulomb is None:
        coulomb = np.tanh(qd / params.smoothing_velocity)
    tau += params.fv * qd + params.fc * coulomb + params.offset
    return tau


def _config_per_joint(cfg, section, key, n, default=0.0):
    v = (cfg.get(section) or {}).get(key)
    return np.broadcast_to(np.asarray(default if v is None else v, dtype=float), (n,)).copy()


def _config_friction(cfg, key, n):
    v = ((cfg.get("observer") or {}).get("friction") or {}).get(key)
    return np.broadcast_to(np.asarray(0.0 if v is None else v, dtype=float), (n,)).copy()


def rms(err):
    return np.sqrt(np.mean(np.asarray(err) ** 2, axis=0))


# --------------------------------------------------------------------------
# Data.


@dataclasses.dataclass
class Samples:
    """Preprocessed samples: t (k,) s (of their log), q, qd, qdd, tau (k, n); log (k,)
    index; coulomb (k, n): tanh(qd / v_s) of the raw qd, filtered like tau (None: not
    computed, then tanh of the filtered qd is used)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    log: np.ndarray
    rate: float
    cutoff: float
    coulomb: np.ndarray | None = None

    def __len__(self):
        return len(self.t)

    def select(self, keep):
        return Samples(
            self.t[keep],
            self.q[keep],
            self.qd[keep],
            self.qdd[keep],
            self.tau[keep],
            self.log[keep],
            self.rate,
            self.cutoff,
            None if self.coulomb is None else self.coulomb[keep],
        )


def check_raw(t, q, qd, tau, n_model=None, max_gap=None, name="log"):
    """Raises IdentificationError for NaN, gaps, time going back, joint count."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        raise IdentificationError(f"{name}: {len(t)} joint-state samples, too little data")
    n = q.shape[1]
    if n_model is not None and n != n_model:
        raise IdentificationError(
            f"{name}: the log has {n} joints, the URDF {n_model}: wrong URDF or log"
        )
    for label, a in (("q", q), ("qd", qd), ("tau", tau)):
        bad = ~np.isfinite(a)
        if bad.any():
            rows = np.flatnonzero(bad.any(axis=1))
            raise IdentificationError(
                f"{name}: {len(rows)} samples with NaN/inf {label}, first at t = {t[rows[0]]:.3f} s"
            )
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise IdentificationError(f"{name}: time does not increase at t = {t[i]:.4f} s")
    med = float(np.median(dt))
    # Filtering needs uniform samples: a gap is > 5 sample periods (or > max_gap).
    limit = 5 * med if max_gap is None else min(float(max_gap), 5 * med)
    limit = max(limit, 1.5 * med)
    gaps = np.flatnonzero(dt > limit)
    if len(gaps):
        spans = ", ".join(f"{t[i]:.3f}..{t[i + 1]:.3f} s" for i in gaps[:5])
        raise IdentificationError(
            f"{name}: {len(gaps)} gaps longer than {limit * 1e3:.1f} ms ({spans}): "
            "record without gaps or cut the log"
        )
    return med


def preprocess(
    t,
    q,
    qd,
    tau,
    cutoff=DEFAULT_CUTOFF,
    rate=DEFAULT_RATE,
    edge=0.1,
    log_index=0,
    smoothing_velocity=0.01,
):
    """Filtered, differentiated and decimated samples of one log (see module doc)."""
    from scipy.signal import butter, filtfilt

    t = np.asarray(t, dtype=float)
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    if cutoff >= 0.5 * fs:
        raise IdentificationError(
            f"cutoff {cutoff} Hz is not below half the sample rate {fs:.0f} Hz"
        )
    b, a = butter(4, cutoff / (0.5 * fs))
    if len(t) <= 3 * max(len(a), len(b)) + 2 * int(edge * fs):
        raise IdentificationError(f"{len(t)} samples are too few to filter")
    qf = filtfilt(b, a, q, axis=0)
    qdf = filtfilt(b, a, qd, axis=0)
    tauf = filtfilt(b, a, tau, axis=0)
    qddf = np.gradient(qdf, t, axis=0)
    # The Coulomb term is not linear in qd: its regressor column is filtered itself.
    coul = filtfilt(b, a, np.tanh(np.asarray(qd) / smoothing_velocity), axis=0)
    step = max(1, int(round(fs / rate))) if rate else 1
    e = int(round(edge * fs))
    idx = np.arange(e, len(t) - e, step)
    return Samples(
        t[idx],
        qf[idx],
        qdf[idx],
        qddf[idx],
        tauf[idx],
        np.full(len(idx), log_index),
        fs / step,
        cutoff,
        coul[idx],
    )


def concat(samples):
    s0 = samples[0]
    return Samples(
        *(
            np.concatenate([getattr(s, f) for s in samples])
            for f in ("t", "q", "qd", "qdd", "tau", "log")
        ),
        s0.rate,
        s0.cutoff,
        None
        if any(s.coulomb is None for s in samples)
        else np.concatenate([s.coulomb for s in samples]),
    )


# --------------------------------------------------------------------------
# Estimation.


@dataclasses.dataclass
class Result:
    base: BaseParameters
    beta: np.ndarray
    beta_std: np.ndarray
    fv: np.ndarray
    fc: np.ndarray
    offset: np.ndarray
    fv_std: np.ndarray
    fc_std: np.ndarray
    offset_std: np.ndarray
    sigma: np.ndarray  # torque noise per joint (N m)
    cond: float  # weighted regressor with friction / offsets
    cond_base: float  # unweighted base regressor (as contact-excite)
    outliers: list  # [(log, t_start, t_end)]
    poorly_excited: list  # base parameter names with std > 10 % of max(|beta|, 1e-3)
    friction: bool
    offsets: bool
    smoothing_velocity: float
    n_samples: int
    cov: np.ndarray | None = None  # covariance of [beta, fv, fc, offset] (identified ones)


def _design(model, base, s, friction, offsets, v_s):
    n = model.nv
    w = base.regressor(model, s.q, s.qd, s.qdd)
    cols = [w]
    names = list(base.names)
    eye = np.eye(n)
    if friction:
        cols.append((s.qd[:, :, None] * eye).reshape(-1, n))
        c = np.tanh(s.qd / v_s) if s.coulomb is None else s.coulomb
        cols.append((c[:, :, None] * eye).reshape(-1, n))
        names += [f"Fv_{j + 1}" for j in range(n)] + [f"Fc_{j + 1}" for j in range(n)]
    if offsets:
        cols.append(np.tile(eye, (len(s), 1)))
        names += [f"tau0_{j + 1}" for j in range(n)]
    return np.hstack(cols), names


def _moving_mean(x, width):
    if width <= 1:
        return x
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    m = (c[width:] - c[:-width]) / width
    pad0 = (width - 1) // 2
    return np.vstack([np.repeat(m[:1], pad0, 0), m, np.repeat(m[-1:], len(x) - len(m) - pad0, 0)])


def find_outlier_spans(
    s, resid, k_sigma=OUTLIER_SIGMA, window=0.05, merge=0.1, pad=0.1, floor=OUTLIER_FLOOR
):
    """Contact-like spans [(log, t0, t1)] of the residual (k, n); a mask of their samples.

    A sample is flagged when a joint's 50 ms moving-mean residual is more than
    max(k_sigma * its robust std, floor N m) from its median."""
    mask = np.zeros(len(s), dtype=bool)
    spans = []
    for li in np.unique(s.log):
        sel = np.flatnonzero(s.log == li)
        r = _moving_mean(resid[sel], max(1, int(round(window * s.rate))))
        med = np.median(r, axis=0)
        mad = 1.4826 * np.median(np.abs(r - med), axis=0) + 1e-12
        flag = np.any(np.abs(r - med) > np.maximum(k_sigma * mad, floor), axis=1)
        if not flag.any():
            continue
        t = s.t[sel]
        idx = np.flatnonzero(flag)
        start = idx[0]
        for a, b in zip(idx[:-1], idx[1:]):
            if t[b] - t[a] > merge:
                spans.append((int(li), t[start] - pad, t[a] + pad))
                start = b
        spans.append((int(li), t[start] - pad, t[idx[-1]] + pad))
    for li, t0, t1 in spans:
        mask |= (s.log == li) & (s.t >= t0) & (s.t <= t1)
    return spans, mask


def check_excitation(a, names, rel_tol, what, hint):
    """Refuse a design matrix a (rows: samples, columns: parameters `names`)
    whose column-scaled singular values fall below rel_tol of the largest:
    IdentificationError naming the parameters of the weak singular vectors
    (|component| > 0.3) and the columns that are zero."""
    norms = np.linalg.norm(a, axis=0)
    dead = norms < 1e-9 * max(norms.max(), 1e-300)
    _, sv, vt = np.linalg.svd(a / np.where(dead, 1.0, norms), full_matrices=False)
    weak = sv < rel_tol * sv[0]
    if dead.any() or weak.any():
        bad = set(np.flatnonzero(dead))
        for v in vt[weak]:
            bad |= set(np.flatnonzero(np.abs(v) > 0.3))
        raise IdentificationError(
            f"{what}: not identifiable from this motion: "
            + "; ".join(names[i] for i in sorted(bad))
            + f" ({hint})"
        )


def _wls(a, y, w_rows):
    aw = a * w_rows[:, None]
    x, *_ = np.linalg.lstsq(aw, y * w_rows, rcond=None)
    return x


def identify(
    model,
    s,
    friction=False,
    offsets=False,
    smoothing_velocity=0.01,
    exclude_outliers=False,
    base=None,
    seed=0,
    k_sigma=OUTLIER_SIGMA,
    min_samples_per_parameter=10,
    log_names=None,
):
    """Base parameters (and friction / offsets) from preprocessed Samples."""
    n = model.nv
    base = base or BaseParameters.from_model(model, seed=seed)
    a, names = _design(model, base, s, friction, offsets, smoothing_velocity)
    p = a.shape[1]
    # At least min_samples_per_parameter (decimated) samples per parameter, each of n rows.
    if len(s) < min_samples_per_parameter * p:
        raise IdentificationError(
            f"too little data: {len(s)} samples ({len(s) / s.rate:.1f} s at {s.rate:.0f} Hz) for "
            f"{p} parameters; record at least "
            f"{math.ceil(min_samples_per_parameter * p / s.rate)} s"
        )
    # Excitation: column-scaled singular values.
    check_excitation(
        a,
        names,
        1e-6,
        "too little excitation",
        "use a contact-excite trajectory, or leave friction / offsets out",
    )
    y = s.tau.reshape(-1)
    # Robust fit (Huber IRLS, per-joint scale).
    w_rows = np.ones(len(y))
    for _ in range(8):
        x = _wls(a, y, w_rows)
        e = (y - a @ x).reshape(-1, n)
        scale = 1.4826 * np.median(np.abs(e - np.median(e, 0)), axis=0) + 1e-12
        z = np.abs(e) / scale
        hub = np.where(z <= 1.345, 1.0, 1.345 / np.maximum(z, 1e-12))
        w_rows = (np.sqrt(hub) / scale).reshape(-1)
    spans, mask = find_outlier_spans(s, e, k_sigma)
    if spans and not exclude_outliers:
        raise IdentificationError(
            "the fit finds contact-like outliers (robust residual beyond "
            f"{k_sigma:g} sigma) at "
            + ", ".join(
                f"{log_names[li] if log_names else f'log {li + 1}'} t = {t0:.2f}..{t1:.2f} s"
                for li, t0, t1 in spans
            )
            + ": record without contact, or pass --exclude-outliers to leave them out"
        )
    keep = ~mask
    if spans:
        s = s.select(keep)
        a = a.reshape(-1, n, p)[keep].reshape(-1, p)
        y = s.tau.reshape(-1)
        e = e[keep]
    # Weighted least squares: rows / sigma_j.
    sigma = np.std(e - np.median(e, 0), axis=0)
    sigma = np.maximum(sigma, 1e-9 * max(sigma.max(), 1e-12))
    w_rows = np.tile(1.0 / sigma, len(s))
    x = _wls(a, y, w_rows)
    e = (y - a @ x).reshape(-1, n)
    sigma = np.maximum(np.sqrt(np.mean(e**2, axis=0)), 1e-12)
    w_rows = np.tile(1.0 / sigma, len(s))
    x = _wls(a, y, w_rows)
    aw = a * w_rows[:, None]
    corr = max(1.0, s.rate / (2 * s.cutoff))
    cov = np.linalg.pinv(aw.T @ aw) * corr
    std = np.sqrt(np.diag(cov))
    r = base.size
    beta, beta_std = x[:r], std[:r]
    z = np.zeros(n)
    fv, fc, fv_s, fc_s = z, z, z, z
    off, off_s = z, z
    i = r
    if friction:
        fv, fc = x[i : i + n], x[i + n : i + 2 * n]
        fv_s, fc_s = std[i : i + n], std[i + n : i + 2 * n]
        i += 2 * n
    if offsets:
        off, off_s = x[i : i + n], std[i : i + n]
    cond = float(np.linalg.cond(aw))
    cond_base = float(np.linalg.cond(a[:, :r]))
    poorly = [base.names[j] for j in range(r) if beta_std[j] > 0.1 * max(abs(beta[j]), 1e-3)]
    return Result(
        base,
        beta,
        beta_std,
        fv,
        fc,
        off,
        fv_s,
        fc_s,
        off_s,
        sigma,
        cond,
        cond_base,
        spans,
        poorly,
        friction,
        offsets,
        smoothing_velocity,
        len(s),
        cov,
    )


# --------------------------------------------------------------------------
# Model error for the detector (detector.model_error).


def covariance_factor(cov):
    """Lower-triangular L with L L^T = cov, also for a singular (pinv) covariance.

    cov = V diag(w) V^T (w clipped at 0), F = V diag(sqrt(w)); the QR of F^T = Q R
    gives cov = R^T R, so L = R^T, with its columns' signs made non-negative."""
    cov = 0.5 * (np.asarray(cov, dtype=float) + np.asarray(cov, dtype=float).T)
    w, v = np.linalg.eigh(cov)
    f = v * np.sqrt(np.clip(w, 0.0, None))
    r = np.linalg.qr(f.T, mode="r")
    lo = r.T
    sign = np.sign(np.diag(lo))
    sign[sign == 0] = 1.0
    return np.tril(lo * sign)


def model_error_data(model, result):
    """The contents of model_error.yaml (a dict) for contactd's detector.model_error."""
    if result.cov is None:
        raise IdentificationError("no covariance: identify() did not produce one")
    lo = covariance_factor(result.cov)
    names = list(result.base.names)
    n = model.nv
    if result.friction:
        names += [f"Fv_{j + 1}" for j in range(n)] + [f"Fc_{j + 1}" for j in range(n)]
    if result.offsets:
        names += [f"tau0_{j + 1}" for j in range(n)]
    return {
        "format": "contactd-model-error-1",
        "joints": [model.names[i] for i in range(1, model.njoints)],
        "columns": [int(c) for c in result.base.independent],
        "friction": bool(result.friction),
        "offsets": bool(result.offsets),
        "smoothing_velocity": float(result.smoothing_velocity),
        "names": names,
        "cholesky": [[float(x) for x in lo[i, : i + 1]] for i in range(lo.shape[0])],
    }


def write_model_error(path, data):
    """model_error.yaml: one line per field, the factor's rows in flow style."""
    lines = [
        "# contactd detector.model_error, written by contact-identify.",
        "# sigma_model_j = |L^T y_j^T|: y_j row j of the base regressor (Pinocchio's joint-torque",
        "# regressor's `columns`, then viscous qd_j and Coulomb tanh(qd_j / smoothing_velocity)",
        "# columns if `friction`, then an offset column if `offsets`); L (`cholesky`, lower",
        "# triangle by rows) the factor of the parameters' covariance, Sigma_b = L L^T.",
    ]
    for key in (
        "format",
        "joints",
        "columns",
        "friction",
        "offsets",
        "smoothing_velocity",
        "names",
    ):
        lines.append(f"{key}: {_flow(data[key])}")
    lines.append("cholesky:")
    lines += ["  - [" + ", ".join(repr(float(x)) for x in row) + "]" for row in data["cholesky"]]
    pathlib.Path(path).write_text("\n".join(lines) + "\n")


def read_model_error(path):
    with open(path) as f:
        d = yaml.safe_load(f)
    d["L"] = read_model_error_dict(d)
    return d


def model_error_regressor(model, me, q, qd, qdd, data=None):
    """y_b (n, p) at one state: the regressor's base columns, friction, offsets."""
    import pinocchio as pin

    data = data or model.createData()
    n = model.nv
    cols = [pin.computeJointTorqueRegressor(model, data, q, qd, qdd)[:, me["columns"]]]
    if me["friction"]:
        cols += [np.diag(qd), np.diag(np.tanh(np.asarray(qd) / me["smoothing_velocity"]))]
    if me["offsets"]:
        cols.append(np.eye(n))
    return np.hstack(cols)


def model_error_sigma(model, me, q, qd, qdd):
    """sigma_model (k, n) = |L^T y_j^T| per state (unfiltered), the C++ ModelErrorTerm's."""
    lo = me["L"] if "L" in me else read_model_error_dict(me)
    data = model.createData()
    return np.array(
        [
            np.linalg.norm(model_error_regressor(model, me, q[i], qd[i], qdd[i], data) @ lo, axis=1)
            for i in range(len(q))
        ]
    )


def read_model_error_dict(me):
    lo = np.zeros((len(me["cholesky"]),) * 2)
    for i, row in enumerate(me["cholesky"]):
        lo[i, : i + 1] = row
    return lo


# --------------------------------------------------------------------------
# The residual contactd computes (for the recommended threshold).

#: contactd's defaults (daemon/src/parameters.cpp) of the keys the replica reads.
CONTACTD_DEFAULTS = {
    ("observer", "gain"): 100.0,
    ("observer", "output_filter"): 0.0,
    ("observer", "warmup"): 0.2,
    ("detector", "k_sigma"): 5.0,
    ("detector", "torque_noise"): 0.1,
    ("detector", "velocity_noise"): 1e-3,
}


def config_value(cfg, section, key):
    """A contactd key of the config dict, contactd's default when it is absent."""
    v = (cfg.get(section) or {}).get(key)
    return CONTACTD_DEFAULTS[(section, key)] if v is None else v


def observer_residual(model, params, t, q, qd, tau, gain, output_filter=0.0):
    """contactd's momentum residual r (k, n) on raw samples (core/src/momentum_observer.cpp).

    params: Params (inertials, friction fv / fc with tanh smoothing, torque
    offsets subtracted from tau, as contactd's robot.torque_offset). Also the
    rows' norms of M(q) (k, n) for the detector's noise model. With p = M qd and
    u = tau - beta, beta = g - C^T qd + tau_fric:
    tau_ext = (p_k - p_{k-1}) / dt - (u_k + u_{k-1}) / 2,
    r_k = a r_{k-1} + (1 - a) tau_ext, a = exp(-K dt), then the output low-pass."""
    import pinocchio as pin

    m = model_with(model, params.pi)
    d = m.createData()
    k, n = q.shape
    gain = np.broadcast_to(np.asarray(gain, dtype=float), (n,))
    r = np.zeros((k, n))
    rf = np.zeros(n)
    rr = np.zeros(n)
    mrows = np.zeros((k, n))
    p_prev = u_prev = None
    for i in range(k):
        M = pin.crba(m, d, q[i])
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(m, d, q[i])
        C = pin.computeCoriolisMatrix(m, d, q[i], qd[i])
        beta = g - C.T @ qd[i] + params.fv * qd[i]
        beta = beta + params.fc * np.tanh(qd[i] / params.smoothing_velocity)
        p = M @ qd[i]
        u = tau[i] - params.offset - beta
        mrows[i] = np.linalg.norm(M, axis=1)
        if p_prev is not None:
            dt = t[i] - t[i - 1]
            tau_ext = (p - p_prev) / dt - 0.5 * (u + u_prev)
            a = np.exp(-gain * dt)
            rr = a * rr + (1 - a) * tau_ext
            b = math.exp(-dt / output_filter) if output_filter > 0 else 0.0
            rf = b * rf + (1 - b) * rr
        r[i] = rf
        p_prev, u_prev = p, u
    return r, mrows


def detector_noise(mrows, dt, gain, output_filter, torque_noise, velocity_noise):
    """The detector's predicted residual noise sigma_j (core/src/collision_detector.cpp)."""
    gain = np.asarray(gain, dtype=float)
    b = math.exp(-dt / output_filter) if output_filter > 0 else 0.0
    white = math.sqrt((1 - b) / (1 + b))
    s_tau = torque_noise * np.sqrt(0.5 * gain * dt)
    s_qd = white * gain * mrows * velocity_noise
    return np.sqrt(s_tau**2 + s_qd**2)


def recommended_threshold(model, params, cfg, raw_logs, exclude=()):
    """Per-joint detector.base_threshold from contactd's residual on raw logs (module doc).

    raw_logs: [(t, q, qd, tau)] in URDF convention; exclude: [(log index, t0,
    t1)] spans left out (outliers). Returns (threshold, info)."""
    n = model.nv
    gain = np.broadcast_to(np.asarray(config_value(cfg, "observer", "gain"), float), (n,))
    tau_f = float(config_value(cfg, "observer", "output_filter"))
    k_sigma = float(config_value(cfg, "detector", "k_sigma"))
    warmup = float(config_value(cfg, "observer", "warmup"))
    need = np.full(n, -np.inf)
    peak = np.zeros(n)
    for li, (t, q, qd, tau) in enumerate(raw_logs):
        r, mrows = observer_residual(model, params, t, q, qd, tau, gain, tau_f)
        dt = float(np.median(np.diff(t)))
        sig = detector_noise(
            mrows,
            dt,
            gain,
            tau_f,
            float(config_value(cfg, "detector", "torque_noise")),
            float(config_value(cfg, "detector", "velocity_noise")),
        )
        keep = t - t[0] >= max(warmup, 5.0 / gain.min())  # start-up transient of r
        for lj, t0, t1 in exclude:
            if lj == li:
                keep &= ~((t >= t0) & (t <= t1))
        need = np.maximum(need, np.max(np.abs(r[keep]) - k_sigma * sig[keep], axis=0))
        peak = np.maximum(peak, np.max(np.abs(r[keep]), axis=0))
    thr = np.maximum(THRESHOLD_FLOOR, THRESHOLD_MARGIN * np.maximum(need, 0.0))
    return thr, {"needed": need.tolist(), "residual_max": peak.tolist()}


# --------------------------------------------------------------------------
# Physical consistency.


def log_cholesky_from_parameters(p):
    """theta of pin.LogCholeskyParameters for one link's 10 parameters (pseudo-inertia > 0)."""
    import pinocchio as pin

    j = pin.PseudoInertia.FromDynamicParameters(np.asarray(p, dtype=float)).toMatrix()
    rev = np.eye(4)[::-1]
    u = rev @ np.linalg.cholesky(rev @ j @ rev) @ rev  # J = U U^T, U upper
    u33 = u[3, 3]
    v = u / u33
    return np.array(
        [
            math.log(u33),
            math.log(v[0, 0]),
            math.log(v[1, 1]),
            math.log(v[2, 2]),
            v[0, 1],
            v[1, 2],
            v[0, 2],
            v[0, 3],
            v[1, 3],
            v[2, 3],
        ]
    )


def pseudo_inertia_eigenvalues(p):
    import pinocchio as pin

    return np.linalg.eigvalsh(pin.PseudoInertia.FromDynamicParameters(np.asarray(p)).toMatrix())


def whitening(cov, beta):
    """W with W^T W = cov^-1 (eigen-decomposition; eigenvalues floored at
    (1e-7 max |beta|)^2 so that an exactly determined combination stays finite)."""
    cov = 0.5 * (np.asarray(cov) + np.asarray(cov).T)
    w, v = np.linalg.eigh(cov)
    floor = (1e-7 * max(np.abs(beta).max(), 1e-9)) ** 2
    return (v / np.sqrt(np.maximum(w, floor))).T


def consistent_parameters(
    model,
    base,
    beta,
    beta_std,
    pi_nominal=None,
    prior=1.0,
    log_prior=0.1,
    beta_cov=None,
):
    """A physically consistent full pi close to the nominal reproducing beta.

    beta_cov: the base parameters' covariance; when given, E pi - beta is
    whitened by it (`whitening`: the Mahalanobis distance, so a combination
    the data fix well is kept even when its parameters' own std are large);
    otherwise each base parameter is weighted by its own std (the behaviour
    before, kept as projection "diagonal").
    Returns (pi, info): info has the base-parameter fit error relative to
    std, the least-squares status and the unexcited parameter names."""
    import pinocchio as pin
    from scipy.optimize import least_squares

    pi_nom = nominal_parameters(model) if pi_nominal is None else np.asarray(pi_nominal)
    nl = len(pi_nom) // 10
    e = base.E
    sb = np.maximum(beta_std, 1e-7 * max(np.abs(beta).max(), 1e-9))
    wb = np.diag(1.0 / sb) if beta_cov is None else whitening(beta_cov, beta)
    sp = np.empty_like(pi_nom)
    for i in range(nl):
        m = max(pi_nom[10 * i], 0.1)
        sp[10 * i] = 0.1 * m
        sp[10 * i + 1 : 10 * i + 4] = 0.01 * m
        sp[10 * i + 4 : 10 * i + 10] = 0.03**2 * m
    wp = math.sqrt(prior)
    wl = math.sqrt(log_prior)
    theta0 = np.concatenate(
        [log_cholesky_from_parameters(pi_nom[10 * i : 10 * i + 10]) for i in range(nl)]
    )

    def pis(theta):
        out = np.empty(10 * nl)
        jac = np.zeros((10 * nl, 10 * nl))
        for i in range(nl):
            lc = pin.LogCholeskyParameters(theta[10 * i : 10 * i + 10])
            out[10 * i : 10 * i + 10] = lc.toDynamicParameters()
            jac[10 * i : 10 * i + 10, 10 * i : 10 * i + 10] = lc.calculateJacobian()
        return out, jac

    def fun(theta):
        p, _ = pis(theta)
        return np.concatenate([wb @ (e @ p - beta), wp * (p - pi_nom) / sp, wl * (theta - theta0)])

    def jac(theta):
        _, j = pis(theta)
        return np.vstack([wb @ (e @ j), wp * j / sp[:, None], wl * np.eye(len(theta))])

    res = least_squares(
        fun, theta0, jac=jac, method="trf", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000
    )
    pi, _ = pis(res.x)
    names = parameter_names(model)
    info = {
        "base_error_over_std_max": float(np.max(np.abs(e @ pi - beta) / sb)),
        "base_error_mahalanobis": float(np.linalg.norm(wb @ (e @ pi - beta))),
        "base_error_relative_max": float(
            np.max(np.abs(e @ pi - beta) / np.maximum(np.abs(beta), 1e-6))
        ),
        "status": int(res.status),
        "unexcited": [
            {"name": names[i], "nominal": float(pi_nom[i]), "value": float(pi[i])}
            for i in base.zero
        ],
        "min_pseudo_inertia_eigenvalue": [
            float(pseudo_inertia_eigenvalues(pi[10 * i : 10 * i + 10])[0]) for i in range(nl)
        ],
    }
    return pi, info


def refit_friction_offsets(model, base, s, pi, res):
    """Friction and offsets again with the consistent pi fixed (Result fields
    fv, fc, offset replaced; their std kept from the joint fit).

    The projection moves E pi away from beta along the directions the data
    fix least; the constant (offset) and velocity (friction) columns that
    were fitted together with beta then no longer match. A weighted least
    squares of tau - Y_b E pi on those columns alone (rows / sigma_j, the
    outlier spans left out) puts them back."""
    if not (res.friction or res.offsets):
        return res
    n = model.nv
    y = s.tau - (base.regressor(model, s.q, s.qd, s.qdd) @ (base.E @ pi)).reshape(-1, n)
    cols = []
    eye = np.eye(n)
    if res.friction:
        cols.append((s.qd[:, :, None] * eye).reshape(-1, n))
        c = np.tanh(s.qd / res.smoothing_velocity) if s.coulomb is None else s.coulomb
        cols.append((c[:, :, None] * eye).reshape(-1, n))
    if res.offsets:
        cols.append(np.tile(eye, (len(s), 1)))
    a = np.hstack(cols)
    x = _wls(a, y.reshape(-1), np.tile(1.0 / res.sigma, len(s)))
    i = 0
    fv, fc, off = res.fv, res.fc, res.offset
    if res.friction:
        fv, fc = x[:n], x[n : 2 * n]
        i = 2 * n
    if res.offsets:
        off = x[i : i + n]
    return dataclasses.replace(res, fv=fv, fc=fc, offset=off)


def predict_base(model, base, beta, res, s):
    """The least-squares fit's own prediction Y_b beta + friction + offsets (k, n)."""
    n = model.nv
    tau = (base.regressor(model, s.q, s.qd, s.qdd) @ beta).reshape(-1, n)
    c = np.tanh(s.qd / res.smoothing_velocity) if s.coulomb is None else s.coulomb
    return tau + res.fv * s.qd + res.fc * c + res.offset


# --------------------------------------------------------------------------
# Files.


def write_urdf(src, dst, model, pi):
    """The URDF src with the identified <inertial>s, mesh paths absolute."""
    import pinocchio as pin

    src = pathlib.Path(src).resolve()
    tree = ET.parse(src, ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    root = tree.getroot()
    links = {lk.get("name"): lk for lk in root.findall("link")}
    joints = {j.get("name"): j for j in root.findall("joint")}
    children = {}
    for j in joints.values():
        children.setdefault(j.find("parent").get("link"), []).append(j)
    for i in range(1, model.njoints):
        link = links[joints[model.names[i]].find("child").get("link")]
        inertia = pin.Inertia.FromDynamicParameters(np.asarray(pi[10 * (i - 1) : 10 * i]))
        old = link.find("inertial")
        pos = list(link).index(old) if old is not None else 0
        if old is not None:
            link.remove(old)
        el = ET.Element("inertial")
        el.text = "\n      "
        el.tail = old.tail if old is not None else "\n    "
        c = inertia.lever
        ET.SubElement(
            el, "origin", xyz=" ".join(f"{v:.9g}" for v in c), rpy="0 0 0"
        ).tail = "\n      "
        ET.SubElement(el, "mass", value=f"{inertia.mass:.9g}").tail = "\n      "
        ic = inertia.inertia
        ET.SubElement(
            el,
            "inertia",
            ixx=f"{ic[0, 0]:.9g}",
            ixy=f"{ic[0, 1]:.9g}",
            ixz=f"{ic[0, 2]:.9g}",
            iyy=f"{ic[1, 1]:.9g}",
            iyz=f"{ic[1, 2]:.9g}",
            izz=f"{ic[2, 2]:.9g}",
        ).tail = "\n    "
        link.insert(pos, el)
        # Fixed children are merged into this body by Pinocchio: their mass is in pi now.
        stack = list(children.get(link.get("name"), []))
        while stack:
            j = stack.pop()
            if j.get("type") != "fixed":
                continue
            ch = links[j.find("child").get("link")]
            inr = ch.find("inertial")
            if inr is not None:
                ch.remove(inr)
            stack += children.get(ch.get("name"), [])
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename", "")
        if fn and "://" not in fn and not os.path.isabs(fn):
            mesh.set("filename", str((src.parent / fn).resolve()))
        elif fn.startswith("file://") and not os.path.isabs(fn[7:]):
            mesh.set("filename", "file://" + str((src.parent / fn[7:]).resolve()))
    note = ET.Comment(f" inertial parameters identified by contact-identify; source: {src} ")
    note.tail = "\n  "
    root.insert(0, note)
    tree.write(dst, encoding="unicode", xml_declaration=True)


def load_config(path):
    path = pathlib.Path(path).resolve()
    with open(path) as f:
        cfg = yaml.safe_load(f) or {}
    return path, cfg


def _flow(value):
    """One-line YAML of a value (flow style)."""
    return (
        yaml.safe_dump(value, default_flow_style=True, width=1 << 20)
        .strip()
        .removesuffix("...")
        .strip()
    )


def _comment_of(rest):
    """The trailing ' # ...' of a YAML value text (outside quotes), with its spaces."""
    quote = None
    for i, ch in enumerate(rest):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or rest[i - 1] in " \t"):
            j = i
            while j > 0 and rest[j - 1] in " \t":
                j -= 1
            return rest[j:].rstrip("\n") if j > 0 else " " + rest[i:].rstrip("\n")
    return ""


def edit_yaml_text(text, edits):
    """The YAML text with the values at the key paths of `edits` replaced.

    Line-based, so the file's comments stay: a block-style key line
    ``<indent>key: value  # comment`` whose path is in edits gets the new value
    (flow style), its comment kept. Returns (text, paths not found)."""
    import re

    line_re = re.compile(r"^(\s*)([A-Za-z0-9_]+):(\s*)(.*)$")
    out, stack, found = [], [], set()
    for line in text.splitlines(keepends=True):
        m = line_re.match(line)
        if not m or line.lstrip().startswith("#"):
            out.append(line)
            continue
        indent = len(m.group(1))
        while stack and stack[-1][0] >= indent:
            stack.pop()
        path = tuple(k for _, k in stack) + (m.group(2),)
        rest = m.group(4)
        if path in edits:
            comment = _comment_of(rest)
            value = _flow(edits[path])
            pad = m.group(3) or " "
            width = len(rest.rstrip("\n")) - len(comment)
            if comment and len(value) < width:
                value = value.ljust(width)
            elif comment:
                comment = " " + comment.lstrip(" \t")
            out.append(f"{m.group(1)}{m.group(2)}:{pad}{value}{comment}\n")
            found.add(path)
        else:
            out.append(line)
        if rest.strip() == "" or rest.lstrip().startswith("#"):
            stack.append((indent, m.group(2)))
    return "".join(out), [k for k in edits if k not in found]


def _set_path(d, path, value):
    for k in path[:-1]:
        d = d.setdefault(k, {}) if isinstance(d.get(k), dict) or k not in d else d[k]
    d[path[-1]] = value


def _absolute_paths(cfg, base_dir):
    """Edits that make a config's package folders and key file absolute
    (relative to base_dir), for a config written into another folder."""
    edits = {}
    packages = (cfg.get("robot") or {}).get("packages")
    if packages:
        edits[("robot", "packages")] = {
            k: str((base_dir / v).resolve()) for k, v in packages.items()
        }
    key_file = (cfg.get("input") or {}).get("auth_key_file")
    if key_file:
        edits[("input", "auth_key_file")] = str((base_dir / key_file).resolve())
    return edits


def write_config(cfg_path, cfg, out_dir, result, threshold, friction_written):
    """DIR/contactd.yaml: the config with robot.urdf -> identified.urdf, paths absolute.

    The original file's text and comments are kept (values edited line by
    line, `edit_yaml_text`); when that cannot be done (a key missing, flow
    style) the whole config is written again by PyYAML instead. Either way
    the result is checked to load as the intended configuration."""
    cfg_path = pathlib.Path(cfg_path)
    base_dir = cfg_path.parent
    edits = {("robot", "urdf"): "identified.urdf"}
    edits.update(_absolute_paths(cfg, base_dir))
    if friction_written:
        edits[("observer", "friction", "viscous")] = [
            round(float(max(v, 0.0)), 6) for v in result.fv
        ]
        edits[("observer", "friction", "coulomb")] = [
            round(float(max(v, 0.0)), 6) for v in result.fc
        ]
    if result.offsets:
        # contactd subtracts it from the measured torque (URDF convention).
        edits[("robot", "torque_offset")] = [round(float(v), 5) for v in result.offset]
    edits[("detector", "base_threshold")] = [round(float(v), 4) for v in threshold]
    edits[("detector", "model_error")] = "model_error.yaml"
    want = copy.deepcopy(cfg)
    for path, value in edits.items():
        _set_path(want, path, value)
    lines = [
        "# contactd configuration written by contact-identify from",
        f"#   {cfg_path.resolve()}",
        "# robot.urdf: the identified URDF beside this file; other paths are absolute.",
        f"# detector.base_threshold: max({THRESHOLD_FLOOR}, {THRESHOLD_MARGIN} x max_t"
        " (|r_j| - k_sigma sigma_j)) per joint,",
        "#   r_j contactd's residual with this model on the validation data (identification data",
        "#   if none was given), sigma_j the detector's predicted noise.",
        "# detector.model_error: the base-parameter covariance (model_error.yaml, beside this).",
    ]
    if result.friction:
        lines.append(
            "# observer.friction: identified viscous / Coulomb friction"
            " (negative values clipped to 0)."
        )
    lines.append(
        "# robot.torque_offset: identified torque sensor offsets tau0 [N m]"
        if result.offsets
        else "# robot.torque_offset: not identified (kept from the given config)"
    )
    if result.friction:
        lines.append("#   viscous Fv [N m s/rad]: " + str([round(float(v), 5) for v in result.fv]))
        lines.append("#   Coulomb Fc [N m]: " + str([round(float(v), 5) for v in result.fc]))
    header = "\n".join(lines) + "\n"
    body, missing = edit_yaml_text(cfg_path.read_text(), edits)
    if missing or yaml.safe_load(body) != want:
        body = yaml.safe_dump(want, sort_keys=False, default_flow_style=None)
    out = pathlib.Path(out_dir) / "contactd.yaml"
    out.write_text(header + body)
    return out


def read_joint_log(path, n_model, cfg, max_gap=None):
    """t, q, qd, tau of a log's JOINT_STATE, in the URDF convention of cfg."""
    from contact_tools import logdata

    try:
        log = logdata.read_log(path)
    except logdata.LogError as exc:
        raise IdentificationError(str(exc)) from exc
    js = log.joint
    if js is None or len(js) == 0:
        raise IdentificationError(f"{path}: no JOINT_STATE samples")
    t = np.asarray(js.utime, dtype=float) * 1e-6
    t = t - t[0]
    q, qd, tau = (np.asarray(x, dtype=float) for x in (js.position, js.velocity, js.torque))
    check_raw(t, q, qd, tau, n_model, max_gap, name=str(path))
    robot = cfg.get("robot") or {}
    sign = np.broadcast_to(np.asarray(robot.get("joint_sign", 1.0), dtype=float), (n_model,))
    off = np.broadcast_to(np.asarray(robot.get("joint_offset", 0.0), dtype=float), (n_model,))
    return t, sign * q + off, sign * qd, sign * tau


def build_model(urdf, cfg):
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf))
    g = (cfg.get("robot") or {}).get("gravity")
    if g is not None:
        model.gravity.linear = np.asarray(g, dtype=float)
    return model


def run(
    logs,
    config,
    out,
    validate=(),
    exclude_outliers=False,
    friction=False,
    offsets=False,
    cutoff=DEFAULT_CUTOFF,
    rate=DEFAULT_RATE,
    seed=0,
    log=print,
    projection="covariance",
    refit=True,
):
    """The whole command: returns the report dict. Raises IdentificationError.

    projection: "covariance" (the consistent set whitened by the
    base-parameter covariance) or "diagonal" (each base parameter by its own
    std, as before); refit: friction and offsets fitted again with the
    consistent set (`refit_friction_offsets`). The defaults are the better
    ones; the others reproduce earlier figures (bench/model_error.py)."""
    if projection not in ("covariance", "diagonal"):
        raise IdentificationError(f"projection: {projection!r}: covariance or diagonal")
    t_start = time.perf_counter()
    cfg_path, cfg = load_config(config)
    urdf = (cfg_path.parent / cfg["robot"]["urdf"]).resolve()
    model = build_model(urdf, cfg)
    n = model.nv
    v_s = float(((cfg.get("observer") or {}).get("friction") or {}).get("smoothing_velocity", 0.01))
    max_gap = (cfg.get("input") or {}).get("max_gap")

    def load(paths, raw=None):
        out_s = []
        for i, p in enumerate(paths):
            t, q, qd, tau = read_joint_log(p, n, cfg, max_gap)
            if raw is not None:
                raw.append((t, q, qd, tau))
            try:
                out_s.append(
                    preprocess(t, q, qd, tau, cutoff, rate, log_index=i, smoothing_velocity=v_s)
                )
            except IdentificationError as exc:
                raise IdentificationError(f"{p}: {exc}") from exc
        return concat(out_s)

    raw_id = []
    s = load(logs, raw_id)
    base = BaseParameters.from_model(model, seed=seed)
    res = identify(
        model,
        s,
        friction,
        offsets,
        v_s,
        exclude_outliers,
        base=base,
        seed=seed,
        log_names=[str(p) for p in logs],
    )
    r_b = base.size
    res_ls = res
    pi, info = consistent_parameters(
        model,
        base,
        res.beta,
        res.beta_std,
        beta_cov=res.cov[:r_b, :r_b] if projection == "covariance" else None,
    )
    s_fit = s
    if res.outliers:
        keep = np.ones(len(s), dtype=bool)
        for li, t0, t1 in res.outliers:
            keep &= ~((s.log == li) & (s.t >= t0) & (s.t <= t1))
        s_fit = s.select(keep)
    if refit:
        res = refit_friction_offsets(model, base, s_fit, pi, res)
    params = Params(pi, res.fv, res.fc, res.offset, v_s)
    nominal = Params.nominal(model, v_s)
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)

    def errors(smp):
        before = predict(model, nominal, smp.q, smp.qd, smp.qdd) - smp.tau
        after = predict(model, params, smp.q, smp.qd, smp.qdd, smp.coulomb) - smp.tau
        return before, after

    def ls_error(smp):
        return predict_base(model, base, res_ls.beta, res_ls, smp) - smp.tau

    b_id, a_id = errors(s_fit)
    report = {
        "logs": [str(p) for p in logs],
        "validation_logs": [str(p) for p in validate],
        "urdf_nominal": str(urdf),
        "samples": res.n_samples,
        "rate_hz": s.rate,
        "filter": f"Butterworth order 4, {cutoff} Hz, zero-phase (filtfilt) on q, qd, tau;"
        " qdd = d/dt filtered qd; RMS errors are of the filtered torques",
        "condition_number": res.cond,
        "condition_number_base_regressor": res.cond_base,
        "torque_noise_sigma": res.sigma.tolist(),
        "outlier_spans_excluded": [
            {"log": str(logs[li]), "t_start": t0, "t_end": t1} for li, t0, t1 in res.outliers
        ],
        "base_parameters": [
            {"name": nm, "value": float(v), "std": float(sd), "nominal": float(vn)}
            for nm, v, sd, vn in zip(base.names, res.beta, res.beta_std, base.of(nominal.pi))
        ],
        "poorly_excited_base_parameters": res.poorly_excited,
        "unexcited_parameters": info["unexcited"],
        "consistency": {
            k: info[k]
            for k in (
                "base_error_over_std_max",
                "base_error_relative_max",
                "min_pseudo_inertia_eigenvalue",
            )
        },
        "friction": {
            "identified": res.friction,
            "viscous": res.fv.tolist(),
            "viscous_std": res.fv_std.tolist(),
            "coulomb": res.fc.tolist(),
            "coulomb_std": res.fc_std.tolist(),
            "smoothing_velocity": v_s,
        },
        "torque_offsets": {
            "identified": res.offsets,
            "value": res.offset.tolist(),
            "std": res.offset_std.tolist(),
        },
        "projection": {"weights": projection, "friction_offsets_refit": bool(refit)},
        "rms_error_identification": {
            "before": rms(b_id).tolist(),
            "after": rms(a_id).tolist(),
            "after_ls": rms(ls_error(s_fit)).tolist(),
        },
    }
    raw_thr, exclude = raw_id, res.outliers
    if validate:
        raw_v = []
        sv = load(validate, raw_v)
        b_v, a_v = errors(sv)
        report["rms_error_validation"] = {
            "before": rms(b_v).tolist(),
            "after": rms(a_v).tolist(),
            "after_ls": rms(ls_error(sv)).tolist(),
        }
        raw_thr, exclude = raw_v, []
    # contactd's residual with the parameters as written (friction clipped at 0).
    written = Params(
        pi,
        np.maximum(res.fv, 0.0) if res.friction else _config_friction(cfg, "viscous", n),
        np.maximum(res.fc, 0.0) if res.friction else _config_friction(cfg, "coulomb", n),
        res.offset if res.offsets else _config_per_joint(cfg, "robot", "torque_offset", n),
        v_s,
    )
    threshold, thr_info = recommended_threshold(model, written, cfg, raw_thr, exclude)
    report["recommended_base_threshold"] = threshold.tolist()
    report["threshold_basis"] = {
        "data": "validation" if validate else "identification",
        "residual_max": thr_info["residual_max"],
        "needed": thr_info["needed"],
        "margin": THRESHOLD_MARGIN,
        "floor": THRESHOLD_FLOOR,
    }
    write_urdf(urdf, out / "identified.urdf", model, pi)
    me = model_error_data(model, res)
    write_model_error(out / "model_error.yaml", me)
    report["model_error_file"] = str(out / "model_error.yaml")
    write_config(cfg_path, cfg, out, res, threshold, res.friction)
    report["elapsed_s"] = time.perf_counter() - t_start
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    (out / "report.md").write_text(report_markdown(report, model))
    log(
        f"condition number {res.cond:.1f} (base regressor {res.cond_base:.1f}),"
        f" {res.n_samples} samples"
    )
    log(
        "RMS torque error per joint [N m] before -> after: "
        + ", ".join(f"{b:.3f}->{a:.3f}" for b, a in zip(rms(b_id), rms(a_id)))
    )
    log(
        f"wrote {out}/identified.urdf, contactd.yaml, model_error.yaml, report.md, report.json"
        f" ({report['elapsed_s']:.1f} s)"
    )
    return report


# --------------------------------------------------------------------------
# Re-zeroing the torque offsets with the arm at rest (contact-identify --rezero).

#: The arm is at rest when its zero-phase filtered velocity stays below this (rad/s) ...
REST_VELOCITY = 0.01
#: ... and its position within this range per joint (rad).
REST_POSITION = 0.005
#: Block length (s) of the batch-means standard error of the offsets.
REST_BATCH = 0.1
#: A rest log needs at least this long (s).
REST_MIN_DURATION = 0.2


def rest_offsets(model, t, q, qd, tau, name="log", cutoff=DEFAULT_CUTOFF):
    """Torque offsets of one rest log: mean(tau - g(q)) per joint (URDF convention).

    At rest tau_J = g(q) + tau0 (no inertial, Coriolis or friction term: qd =
    qdd = 0), so the offsets need only the model's gravity. Refused
    (IdentificationError, naming the time span) when the arm moves (filtered
    |qd| > REST_VELOCITY or a joint's position range > REST_POSITION) or is
    touched / the offsets jump (tau - g(q): 50 ms moving mean beyond
    max(OUTLIER_SIGMA robust std, OUTLIER_FLOOR) of its median, as
    find_outlier_spans). Returns a dict: offset, std (its standard error:
    robust std / sqrt(N) for white noise, or the batch-means estimate over
    REST_BATCH blocks when larger: the held arm's jitter is correlated),
    trend (least-squares slope, N m per minute), residual std, max filtered
    |qd|, samples, duration."""
    import pinocchio as pin
    from scipy.signal import butter, filtfilt

    t = np.asarray(t, dtype=float)
    dt = float(np.median(np.diff(t)))
    if t[-1] - t[0] < REST_MIN_DURATION:
        raise IdentificationError(
            f"{name}: {t[-1] - t[0]:.3f} s at rest, too short (at least {REST_MIN_DURATION} s)"
        )
    fs = 1.0 / dt
    b, a = butter(4, min(cutoff, 0.4 * fs) / (0.5 * fs))
    qdf = filtfilt(b, a, qd, axis=0) if len(t) > 3 * max(len(a), len(b)) else np.asarray(qd)
    problems = []
    moving = np.any(np.abs(qdf) > REST_VELOCITY, axis=1)
    span = np.ptp(q, axis=0)
    if moving.any():
        i0, i1 = np.flatnonzero(moving)[[0, -1]]
        j = int(np.argmax(np.max(np.abs(qdf), axis=0)))
        problems.append(
            f"the arm moves at t = {t[i0]:.3f}..{t[i1]:.3f} s (joint {j + 1}: filtered "
            f"|qd| up to {np.max(np.abs(qdf[:, j])):.4f} rad/s > {REST_VELOCITY} rad/s)"
        )
    elif np.any(span > REST_POSITION):
        j = int(np.argmax(span))
        problems.append(
            f"the arm moves over t = {t[0]:.3f}..{t[-1]:.3f} s (joint {j + 1} position "
            f"range {span[j]:.4f} rad > {REST_POSITION} rad)"
        )
    d = model.createData()
    g = np.array([pin.computeGeneralizedGravity(model, d, qi) for qi in q])
    e = np.asarray(tau) - g
    smp = Samples(t, q, qd, np.zeros_like(q), tau, np.zeros(len(t), dtype=int), fs, cutoff)
    spans, _ = find_outlier_spans(smp, e)
    if spans:
        problems.append(
            "tau - g(q) is not constant (touched, or the offsets jump) at "
            + ", ".join(f"t = {t0:.2f}..{t1:.2f} s" for _, t0, t1 in spans)
        )
    if problems:
        raise IdentificationError(
            f"{name}: not at rest: " + "; ".join(problems) + ": re-zero with the arm at rest"
            " and untouched"
        )
    med = np.median(e, axis=0)
    sig = 1.4826 * np.median(np.abs(e - med), axis=0)
    # Standard error of the mean: white noise gives sig / sqrt(N); the held arm's
    # own jitter (the joint PD on noisy velocities) is correlated, so batch means
    # over REST_BATCH s blocks are used when they say more.
    nb = int((t[-1] - t[0]) // REST_BATCH)
    se = sig / math.sqrt(len(t))
    if nb >= 8:
        w = len(t) // nb
        bm = e[: nb * w].reshape(nb, w, -1).mean(axis=1)
        se = np.maximum(se, np.std(bm, axis=0, ddof=1) / math.sqrt(nb))
    tc = t - t.mean()
    trend = (tc @ (e - e.mean(axis=0))) / max(float(tc @ tc), 1e-300) * 60.0
    return {
        "offset": e.mean(axis=0),
        "std": se,
        "residual_std": sig,
        "trend_per_min": trend,
        "qd_filtered_max": float(np.max(np.abs(qdf))),
        "samples": int(len(t)),
        "t_start": float(t[0]),
        "t_end": float(t[-1]),
    }


def write_rezeroed_config(cfg_path, cfg, out_dir, offset, urdf=None, what=None):
    """DIR2/contactd.yaml: the config with robot.torque_offset = offset, every path
    absolute (robot.urdf: `urdf` if given, relative to DIR2, e.g. a new URDF there)."""
    cfg_path = pathlib.Path(cfg_path).resolve()
    base_dir = cfg_path.parent
    robot = cfg.get("robot") or {}
    edits = {
        ("robot", "urdf"): urdf or str((base_dir / robot["urdf"]).resolve()),
        ("robot", "torque_offset"): [round(float(v), 5) for v in offset],
    }
    edits.update(_absolute_paths(cfg, base_dir))
    det = cfg.get("detector") or {}
    if det.get("model_error"):
        edits[("detector", "model_error")] = str((base_dir / det["model_error"]).resolve())
    want = copy.deepcopy(cfg)
    for path, value in edits.items():
        _set_path(want, path, value)
    text = cfg_path.read_text()
    body, missing = edit_yaml_text(text, edits)
    if missing or yaml.safe_load(body) != want:
        body = yaml.safe_dump(want, sort_keys=False, default_flow_style=None)
    # Keep the source's own header comments after ours.
    if what is None:
        header = (
            "# contactd configuration re-zeroed by contact-identify --rezero from\n"
            f"#   {cfg_path}\n"
            "# robot.torque_offset: mean(tau - g(q)) per joint of the rest log(s) (rezero.md);\n"
            "# every other setting as in the source, its paths made absolute.\n"
        )
    else:
        header = (
            f"# contactd configuration: {what}, from\n#   {cfg_path}\n"
            "# every other setting as in the source, its paths made absolute.\n"
        )
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "contactd.yaml").write_text(header + body)
    return out / "contactd.yaml"


def rezero(rest_logs, config, out, log=print):
    """contact-identify --rezero: new torque offsets from rest logs; returns the report."""
    t_start = time.perf_counter()
    cfg_path, cfg = load_config(config)
    if not (cfg.get("robot") or {}).get("urdf"):
        raise IdentificationError(f"{cfg_path}: robot.urdf: missing")
    urdf = (cfg_path.parent / cfg["robot"]["urdf"]).resolve()
    model = build_model(urdf, cfg)
    n = model.nv
    old = _config_per_joint(cfg, "robot", "torque_offset", n)
    max_gap = (cfg.get("input") or {}).get("max_gap")
    parts = []
    for p in rest_logs:
        t, q, qd, tau = read_joint_log(p, n, cfg, max_gap)
        parts.append(rest_offsets(model, t, q, qd, tau, name=str(p)))
    k = np.array([r["samples"] for r in parts], dtype=float)
    offset = np.sum([r["offset"] * ki for r, ki in zip(parts, k)], axis=0) / k.sum()
    std = np.sqrt(np.sum([(r["std"] * ki) ** 2 for r, ki in zip(parts, k)], axis=0)) / k.sum()
    path = write_rezeroed_config(cfg_path, cfg, out, offset)
    report = {
        "config": str(cfg_path),
        "urdf": str(urdf),
        "rest_logs": [
            {
                "log": str(p),
                "t_start": r["t_start"],
                "t_end": r["t_end"],
                "samples": r["samples"],
                "qd_filtered_max": r["qd_filtered_max"],
                "offset": r["offset"].tolist(),
                "trend_per_min": r["trend_per_min"].tolist(),
                "residual_std": r["residual_std"].tolist(),
            }
            for p, r in zip(rest_logs, parts)
        ],
        "offset_before": old.tolist(),
        "offset": offset.tolist(),
        "offset_std": std.tolist(),
        "written": str(path),
        "elapsed_s": time.perf_counter() - t_start,
    }
    out = pathlib.Path(out)
    (out / "rezero.json").write_text(json.dumps(report, indent=2) + "\n")
    jn = [model.names[i] for i in range(1, model.njoints)]
    md = [
        "# contact-identify --rezero report",
        "",
        f"Config: {cfg_path} (gravity of {urdf})",
        "",
        "Rest logs: "
        + "; ".join(
            f"{x['log']} ({x['t_end'] - x['t_start']:.2f} s, {x['samples']} samples, filtered "
            f"|qd| <= {x['qd_filtered_max']:.4f} rad/s)"
            for x in report["rest_logs"]
        ),
        "",
        "| joint | offset before [N m] | offset now [N m] | std [N m] | change [N m] |"
        " trend in log [N m/min] |",
        "|---|---|---|---|---|---|",
    ]
    trend = parts[0]["trend_per_min"]
    for j in range(n):
        md.append(
            f"| {jn[j]} | {old[j]:.4f} | {offset[j]:.4f} | {std[j]:.4f} | "
            f"{offset[j] - old[j]:+.4f} | {trend[j]:+.3f} |"
        )
    md += [
        "",
        "offset = mean(tau - g(q)) at rest with this config's model (friction and inertia do"
        " not act at rest); std = robust noise std / sqrt(samples). The trend is the first"
        " log's (a short log's trend is mostly noise).",
    ]
    (out / "rezero.md").write_text("\n".join(md) + "\n")
    log(
        "torque offsets [N m] "
        + ", ".join(f"{a:.4f}->{b:.4f}" for a, b in zip(old, offset))
        + f" (std <= {std.max():.4f}); wrote {path}, rezero.md, rezero.json"
    )
    return report


# --------------------------------------------------------------------------
# A changed tool: the last link's inertials only (contact-identify --payload).


def project_link(p, cov, p_prior, prior=1e-4):
    """The physically consistent 10 parameters of one link nearest to p in the
    metric of cov (log-Cholesky, unconstrained), with a weak pull (prior,
    relative to cov's metric) to p_prior that only matters where cov is flat."""
    import pinocchio as pin
    from scipy.optimize import least_squares

    w = whitening(cov, p)
    sp = np.empty(10)
    m = max(abs(p_prior[0]), 0.1)
    sp[0], sp[1:4], sp[4:] = 0.1 * m, 0.01 * m, 0.03**2 * m
    wp = math.sqrt(prior)
    try:
        theta0 = log_cholesky_from_parameters(p)
    except np.linalg.LinAlgError:
        theta0 = log_cholesky_from_parameters(p_prior)

    def fun(theta):
        x = pin.LogCholeskyParameters(theta).toDynamicParameters()
        return np.concatenate([w @ (x - p), wp * (x - p_prior) / sp])

    def jac(theta):
        j = pin.LogCholeskyParameters(theta).calculateJacobian()
        return np.vstack([w @ j, wp * j / sp[:, None]])

    res = least_squares(fun, theta0, jac=jac, method="trf", xtol=1e-12, ftol=1e-12, max_nfev=500)
    return pin.LogCholeskyParameters(res.x).toDynamicParameters()


def identify_payload(model, s, params, offsets=False, min_samples=200):
    """The last body's 10 inertial parameters (and optionally the offsets) from
    Samples s, every other parameter kept from `params` (Params: the config's
    model, friction, offsets). Returns a dict: pi (full, consistent), p_ls
    (the last body's least-squares values), std, offset, offset_std, sigma,
    cond."""
    n = model.nv
    nl = model.njoints - 1
    if len(s) < min_samples:
        raise IdentificationError(
            f"too little data: {len(s)} samples ({len(s) / s.rate:.1f} s at {s.rate:.0f} Hz); "
            f"the payload needs at least {math.ceil(min_samples / s.rate)} s of motion"
        )
    y_full = full_regressor(model, s.q, s.qd, s.qdd)
    pi = np.asarray(params.pi, dtype=float)
    c = np.tanh(s.qd / params.smoothing_velocity) if s.coulomb is None else s.coulomb
    y = s.tau - (y_full[:, : 10 * (nl - 1)] @ pi[: 10 * (nl - 1)]).reshape(-1, n)
    y = y - params.fv * s.qd - params.fc * c
    if not offsets:
        y = y - params.offset
    a = y_full[:, 10 * (nl - 1) :]
    names = [f"{body_names(model)[-1]}.{p}" for p in PARAMETER_NAMES]
    if offsets:
        a = np.hstack([a, np.tile(np.eye(n), (len(s), 1))])
        names += [f"tau0_{j + 1}" for j in range(n)]
    hint = "move every joint, the wrist ones most"
    check_excitation(a, names, 1e-4, "too little excitation for the payload", hint)
    yv = y.reshape(-1)
    x = _wls(a, yv, np.ones(len(yv)))
    for _ in range(2):
        e = (yv - a @ x).reshape(-1, n)
        sigma = np.maximum(np.sqrt(np.mean(e**2, axis=0)), 1e-9)
        w_rows = np.tile(1.0 / sigma, len(s))
        x = _wls(a, yv, w_rows)
    aw = a * w_rows[:, None]
    cov = np.linalg.pinv(aw.T @ aw) * max(1.0, s.rate / (2 * s.cutoff))
    std = np.sqrt(np.diag(cov))
    p_ls = x[:10]
    p_old = pi[10 * (nl - 1) :]
    p_new = project_link(p_ls, cov[:10, :10], p_old)
    out = pi.copy()
    out[10 * (nl - 1) :] = p_new
    return {
        "pi": out,
        "p_ls": p_ls,
        "std": std[:10],
        "offset": x[10:] if offsets else np.asarray(params.offset, dtype=float),
        "offset_std": std[10:] if offsets else np.zeros(n),
        "sigma": sigma,
        "cond": float(np.linalg.cond(aw)),
        "names": names,
    }


def _mass_props(p):
    """(mass, COM (3,), inertia about the COM (3, 3)) of 10 parameters."""
    import pinocchio as pin

    i = pin.Inertia.FromDynamicParameters(np.asarray(p, dtype=float))
    return float(i.mass), np.array(i.lever), np.array(i.inertia)


def payload(logs, config, out, offsets=False, cutoff=DEFAULT_CUTOFF, rate=DEFAULT_RATE, log=print):
    """contact-identify --payload: re-identify the last link; returns the report."""
    t_start = time.perf_counter()
    cfg_path, cfg = load_config(config)
    if not (cfg.get("robot") or {}).get("urdf"):
        raise IdentificationError(f"{cfg_path}: robot.urdf: missing")
    urdf = (cfg_path.parent / cfg["robot"]["urdf"]).resolve()
    model = build_model(urdf, cfg)
    n = model.nv
    v_s = float(((cfg.get("observer") or {}).get("friction") or {}).get("smoothing_velocity", 0.01))
    max_gap = (cfg.get("input") or {}).get("max_gap")
    params = Params(
        nominal_parameters(model),
        _config_friction(cfg, "viscous", n),
        _config_friction(cfg, "coulomb", n),
        _config_per_joint(cfg, "robot", "torque_offset", n),
        v_s,
    )
    parts = []
    for i, p in enumerate(logs):
        t, q, qd, tau = read_joint_log(p, n, cfg, max_gap)
        try:
            parts.append(
                preprocess(t, q, qd, tau, cutoff, rate, log_index=i, smoothing_velocity=v_s)
            )
        except IdentificationError as exc:
            raise IdentificationError(f"{p}: {exc}") from exc
    s = concat(parts)
    r = identify_payload(model, s, params, offsets)
    new = Params(r["pi"], params.fv, params.fc, r["offset"], v_s)
    before = rms(predict(model, params, s.q, s.qd, s.qdd, s.coulomb) - s.tau)
    after = rms(predict(model, new, s.q, s.qd, s.qdd, s.coulomb) - s.tau)
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_urdf(urdf, out / "identified.urdf", model, r["pi"])
    path = write_rezeroed_config(
        cfg_path,
        cfg,
        out,
        r["offset"],
        urdf="identified.urdf",
        what="the last link's inertials re-identified by contact-identify --payload"
        + (" (and robot.torque_offset)" if offsets else ""),
    )
    link = body_names(model)[-1]
    m0, c0, i0 = _mass_props(params.pi[-10:])
    m1, c1, i1 = _mass_props(r["pi"][-10:])
    report = {
        "config": str(cfg_path),
        "logs": [str(p) for p in logs],
        "link": link,
        "samples": len(s),
        "condition_number": r["cond"],
        "before": {"mass": m0, "com": c0.tolist(), "inertia": i0.tolist()},
        "after": {"mass": m1, "com": c1.tolist(), "inertia": i1.tolist()},
        "parameters_ls": dict(zip(PARAMETER_NAMES, r["p_ls"].tolist())),
        "parameters_std": dict(zip(PARAMETER_NAMES, r["std"].tolist())),
        "parameters_written": dict(zip(PARAMETER_NAMES, r["pi"][-10:].tolist())),
        "torque_offsets": {
            "identified": bool(offsets),
            "value": np.asarray(r["offset"]).tolist(),
            "std": np.asarray(r["offset_std"]).tolist(),
        },
        "rms_error": {"before": before.tolist(), "after": after.tolist()},
        "written": str(path),
        "elapsed_s": time.perf_counter() - t_start,
    }
    (out / "payload.json").write_text(json.dumps(report, indent=2) + "\n")
    sd = r["std"]
    md = [
        "# contact-identify --payload report",
        "",
        f"Config: {cfg_path}; logs: {', '.join(report['logs'])}; {len(s)} samples at "
        f"{s.rate:.0f} Hz; condition number {r['cond']:.1f}.",
        f"Only {link} (the last body, with everything fixed to it) is re-identified; every"
        " other link, friction" + ("" if offsets else " and the torque offsets") + " are kept.",
        "",
        "| | before | after (written) | least squares +- std |",
        "|---|---|---|---|",
        f"| mass [kg] | {m0:.4f} | {m1:.4f} | {r['p_ls'][0]:.4f} +- {sd[0]:.4f} |",
    ]
    for k, ax in enumerate("xyz"):
        md.append(
            f"| m c_{ax} [kg m] | {params.pi[-10 + 1 + k]:.5f} | {r['pi'][-10 + 1 + k]:.5f} |"
            f" {r['p_ls'][1 + k]:.5f} +- {sd[1 + k]:.5f} |"
        )
    md.append(f"| COM [m] | {np.round(c0, 4).tolist()} | {np.round(c1, 4).tolist()} | |")
    for k in range(4, 10):
        md.append(
            f"| {PARAMETER_NAMES[k]} (joint frame) [kg m^2] | {params.pi[-10 + k]:.5f} |"
            f" {r['pi'][-10 + k]:.5f} | {r['p_ls'][k]:.5f} +- {sd[k]:.5f} |"
        )
    md += [
        "",
        "RMS torque error on these logs [N m] before -> after: "
        + ", ".join(f"{a:.3f}->{b:.3f}" for a, b in zip(before, after)),
        "",
        "detector.base_threshold and detector.model_error are kept from the source config"
        " (the latter's covariance is the earlier identification's, without the payload's).",
    ]
    (out / "payload.md").write_text("\n".join(md) + "\n")
    log(
        f"{link}: mass {m0:.3f} -> {m1:.3f} kg, COM {np.round(c0, 4).tolist()} ->"
        f" {np.round(c1, 4).tolist()} m; wrote {path}, identified.urdf, payload.md, payload.json"
    )
    return report


def report_markdown(r, model):
    n = model.nv
    jn = [model.names[i] for i in range(1, model.njoints)]
    lines = ["# contact-identify report", "", f"Logs: {', '.join(r['logs'])}"]
    if r["validation_logs"]:
        lines.append(f"Validation: {', '.join(r['validation_logs'])}")
    lines += [
        "",
        f"Samples: {r['samples']} at {r['rate_hz']:.0f} Hz; filter: {r['filter']}.",
        f"Condition number (weighted, with friction / offsets): {r['condition_number']:.2f}; "
        f"base regressor: {r['condition_number_base_regressor']:.2f}.",
        "",
        "## RMS torque prediction error [N m]",
        "",
        "| joint | id. before | id. after | val. before | val. after | base_threshold |",
        "|---|---|---|---|---|---|",
    ]
    val = r.get("rms_error_validation", {"before": [float("nan")] * n, "after": [float("nan")] * n})
    for j in range(n):
        lines.append(
            f"| {jn[j]} | {r['rms_error_identification']['before'][j]:.4f} | "
            f"{r['rms_error_identification']['after'][j]:.4f} | {val['before'][j]:.4f} | "
            f"{val['after'][j]:.4f} | {r['recommended_base_threshold'][j]:.4f} |"
        )
    lines += ["", "## Friction and torque offsets", ""]
    f = r["friction"]
    o = r["torque_offsets"]
    lines.append("| joint | Fv [N m s/rad] | Fc [N m] | tau0 [N m] |")
    lines.append("|---|---|---|---|")
    for j in range(n):
        fv = f"{f['viscous'][j]:.4f} +- {f['viscous_std'][j]:.4f}" if f["identified"] else "-"
        fc = f"{f['coulomb'][j]:.4f} +- {f['coulomb_std'][j]:.4f}" if f["identified"] else "-"
        to = f"{o['value'][j]:.4f} +- {o['std'][j]:.4f}" if o["identified"] else "-"
        lines.append(f"| {jn[j]} | {fv} | {fc} | {to} |")
    lines += [
        "",
        "Identified torque offsets are written to contactd.yaml's robot.torque_offset"
        " (contactd subtracts them from the measured torque).",
        "",
    ]
    lines += [
        "## Base parameters",
        "",
        "| # | combination | value | std | nominal |",
        "|---|---|---|---|---|",
    ]
    for i, b in enumerate(r["base_parameters"]):
        lines.append(
            f"| {i + 1} | {b['name']} | {b['value']:.6g} | {b['std']:.3g} | {b['nominal']:.6g} |"
        )
    lines += [
        "",
        "Poorly excited (std > 10 %): "
        + (", ".join(r["poorly_excited_base_parameters"]) or "none"),
        "",
    ]
    lines += ["## Unexcited parameters (in no base parameter: kept near nominal by the prior)", ""]
    lines += [
        f"- {u['name']}: nominal {u['nominal']:.6g}, written {u['value']:.6g}"
        for u in r["unexcited_parameters"]
    ]
    if r["outlier_spans_excluded"]:
        lines += ["", "## Excluded outlier spans", ""]
        lines += [
            f"- {o['log']}: {o['t_start']:.2f}..{o['t_end']:.2f} s"
            for o in r["outlier_spans_excluded"]
        ]
    return "\n".join(lines) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(prog="contact-identify", description=__doc__.split("\n\n")[0])
    p.add_argument("logs", nargs="*", metavar="LOG", help="contact-free JOINT_STATE logs")
    p.add_argument(
        "--config", required=True, help="contactd configuration (robot.urdf, conventions)"
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--validate", nargs="+", default=[], metavar="LOG", help="validation logs")
    p.add_argument("--exclude-outliers", action="store_true", help="leave contact-like spans out")
    p.add_argument("--friction", action="store_true", help="identify viscous and Coulomb friction")
    p.add_argument("--offsets", action="store_true", help="identify per-joint torque offsets")
    p.add_argument("--cutoff", type=float, default=DEFAULT_CUTOFF, help="Hz, low-pass filter")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE, help="Hz, decimated rate (0: none)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--payload",
        action="store_true",
        help="re-identify only the last link (a changed tool) from LOG, keeping the rest of"
        " --config's model (with --offsets: the torque offsets too)",
    )
    p.add_argument(
        "--rezero",
        nargs="+",
        metavar="REST_LOG",
        help="only re-zero the torque offsets of --config from logs of the arm at rest",
    )
    args = p.parse_args(argv)
    if args.rezero and args.logs:
        p.error("--rezero takes the rest logs; give no identification LOG with it")
    if args.rezero and args.payload:
        p.error("--rezero and --payload: one at a time")
    if not args.rezero and not args.logs:
        p.error("the following arguments are required: LOG")
    try:
        if args.rezero:
            rezero(args.rezero, args.config, args.out)
            return 0
        if args.payload:
            payload(args.logs, args.config, args.out, args.offsets, args.cutoff, args.rate)
            return 0
        run(
            args.logs,
            args.config,
            args.out,
            args.validate,
            args.exclude_outliers,
            args.friction,
            args.offsets,
            args.cutoff,
            args.rate,
            args.seed,
        )
    except (IdentificationError, OSError, KeyError) as exc:
        print(f"contact-identify: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
