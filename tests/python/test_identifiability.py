"""bench/identifiability.py's window cost against a direct least-squares fit
of the same model, and its two readings of a known point on a synthetic arm:
the point explains noise-free torques exactly, and the fit's cost grows as
the point moves away."""

import numpy as np
from bench_modules import load

ident = load("identifiability")


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def _snapshots(rng, p_link, force, joints=4, count=12, noise=0.0):
    """Random link poses and Jacobians; r = J_point(p)^T f (+ noise)."""
    snaps = []
    for _ in range(count):
        R = _rotation(rng)
        Jl, Ja = rng.normal(size=(3, joints)), rng.normal(size=(3, joints))
        # Point Jacobian, base axes: v = Jl qd + omega x (R p).
        Jp = Jl + np.cross(Ja.T, R @ p_link).T
        r = Jp.T @ force + noise * rng.normal(size=joints)
        snaps.append((R, Jl, Ja, r))
    return snaps


def _direct_cost(p, snaps, inv_s, prior):
    """min_f sum |(r - Jp^T f) / s|^2 + |f|^2 / prior^2 by lstsq on the stack."""
    rows, rhs = [], []
    for R, Jl, Ja, r in snaps:
        Jp = Jl + np.cross(Ja.T, R @ p).T
        rows.append(Jp.T * inv_s[:, None])
        rhs.append(r * inv_s)
    rows.append(np.eye(3) / prior)
    rhs.append(np.zeros(3))
    A, b = np.vstack(rows), np.concatenate(rhs)
    f, *_ = np.linalg.lstsq(A, b, rcond=None)
    e = A @ f - b
    return float(e @ e)


def test_window_cost_is_the_least_squares_fit_of_one_force():
    rng = np.random.default_rng(3)
    p_true, f_true = np.array([0.02, -0.05, 0.11]), np.array([3.0, -20.0, 8.0])
    snaps = _snapshots(rng, p_true, f_true, noise=0.05)
    inv_s = 1.0 / np.array([0.05, 0.07, 0.04, 0.06])
    points = np.vstack([p_true, rng.normal(scale=0.1, size=(20, 3))])
    got = ident.window_cost(points, snaps, inv_s, 100.0)
    want = np.array([_direct_cost(p, snaps, inv_s, 100.0) for p in points])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_the_true_point_explains_exact_torques_and_a_moved_one_does_not():
    rng = np.random.default_rng(5)
    p_true, f_true = np.array([-0.03, 0.04, 0.2]), np.array([-10.0, 5.0, 25.0])
    snaps = _snapshots(rng, p_true, f_true)
    inv_s = np.full(4, 1.0 / 0.05)
    prior = 1e9  # no prior: the exact force costs nothing
    # The cost is sum (r / s)^2 less the fit's share: zero to the rounding of
    # that sum (about 1e7 here).
    total = sum(float((r * inv_s) @ (r * inv_s)) for _, _, _, r in snaps)
    at = ident.window_cost(p_true[None, :], snaps, inv_s, prior)[0]
    assert abs(at) < 1e-13 * total
    steps = np.array([[0.01, 0.0, 0.0], [0.05, 0.0, 0.0]])
    moved = ident.window_cost(p_true + steps, snaps, inv_s, prior)
    assert moved[0] > 1.0 and moved[1] > moved[0]
    # The truth's own path: each snapshot at its own point (here all the same).
    path = np.repeat(p_true[None, :], len(snaps), axis=0)
    held = np.ones(len(snaps), bool)
    assert abs(ident.window_cost_path(path, held, snaps, inv_s, prior)) < 1e-13 * total


def test_surface_points_lie_on_their_triangles_and_follow_area():
    rng = np.random.default_rng(7)
    # Two triangles in z = 0, the second four times the first's area.
    tris = np.array(
        [
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            [[2.0, 0.0, 0.0], [4.0, 0.0, 0.0], [2.0, 2.0, 0.0]],
        ]
    )
    pts = ident.surface_points(tris, 20000, rng)
    assert np.all(pts[:, 2] == 0.0)
    first = pts[:, 0] < 1.5
    assert np.all(pts[first, 0] + pts[first, 1] <= 1.0 + 1e-12)
    assert np.all((pts[~first, 0] - 2.0) + pts[~first, 1] <= 2.0 + 1e-12)
    assert abs(first.mean() - 0.2) < 0.01  # 1 / (1 + 4), 20000 draws: sd 0.003
