#!/usr/bin/env python3
"""Does the residual locate a press at all?  A check of the data, not of the
estimator, for the press cases of bench/contacts.py (issue 9).

For each case, contactd replays the MuJoCo log once (for its residual r);
then, over the evidence window that ends with the scored span (the shipped
cpf.window and cpf.window_samples: 6 s, 30 snapshots, evenly spaced here,
where the filter takes one only while the residual holds still), every
candidate point p of the true link gets the window's cost under the
filter's own model, a point fixed on the link and one constant force in
the base frame, fitted:

    cost(p) = min_f  sum_snapshots sum_joints ((r_j - a_j(p) . f) / s_j)^2
              + |f|^2 / force_prior^2,

a_j(p) the force-to-torque row of joint j for the point, s_j the residual's
noise (its standard deviation before the push) and the shipped model_error
in quadrature, as the filter's likelihood has it.  Candidates: 4000 points
drawn over the link's surface mesh by area (touchable or not), and 400 more
within 1.5 cm of the truth.  Printed per case:

  truth        the cost at the truth's mean point over the window
  rolled       the same with the truth's own point per snapshot (the
               fingertip rolls: the fixed-point model's misfit is the
               difference)
  best near    the least cost within 1 cm of the truth
  best far     the least cost 2 cm or more from the truth, and how far
  margin       best far - best near: below about 6 (a likelihood ratio of
               e^3) the data hardly prefer the truth's neighbourhood, below 0
               they prefer a point 2 cm or more away
  next         the least cost over 4000 points of the next link out (a point
               there on the joint's axis moves as a point of this link does)
  |r|/thr      the largest |r_j| / threshold_j over the span: below 1 the
               detector cannot see the push

  python3 bench/identifiability.py [--out OUT] [CASE ...]   (default: press_paper3 press_l23_*)

Needs the simulated logs of bench/contacts.py (OUT/sim) and the build.
"""

import argparse
import pathlib
import subprocess
import sys
import tempfile

import numpy as np
import pinocchio as pin
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
from contact_tools import logdata  # noqa: E402
from contact_tools import robot as robotmod  # noqa: E402

CONTACTD = ROOT / "build" / "daemon" / "contactd"
CONFIG = ROOT / "config" / "lwr4plus.yaml"
URDF = ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"
SPAN_END = 9.8  # the press families' scored span ends here (bench/contacts.py)


def surface_points(tris, n, rng):
    """n points on the triangles (k, 3, 3), uniform by area."""
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    k = rng.choice(len(tris), size=n, p=area / area.sum())
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    t = tris[k]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def window_cost(points, snaps, inv_s, prior):
    """cost(p) for points (N, 3), link frame, or (N, S, 3): candidate n's
    point at each of the S snapshots; snaps: (R, Jlin, Jang, r)."""
    points = np.asarray(points)
    n = len(points)
    G = np.zeros((n, 3, 3)) + np.eye(3) / prior**2
    g = np.zeros((n, 3))
    s = 0.0
    for i, (R, Jl, Ja, r) in enumerate(snaps):
        p = points if points.ndim == 2 else points[:, i]
        pb = p @ R.T  # R p: the point relative to the link origin, base axes
        # a_j = Jlin_j + omega_j x (R p), per joint j: (N, k, 3)
        a = Jl.T[None, :, :] + np.cross(Ja.T[None, :, :], pb[:, None, :])
        a = a * inv_s[None, :, None]
        y = r * inv_s
        G += np.einsum("nja,njb->nab", a, a)
        g += np.einsum("nja,j->na", a, y)
        s += y @ y
    f = np.linalg.solve(G, g[:, :, None])[:, :, 0]
    return s - np.einsum("na,na->n", g, f)


def analyse(name, sim_dir, cfg, model, rob):
    sim = sim_dir / f"{name}.lcmlog"
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "est.lcmlog"
        subprocess.run(
            [
                str(CONTACTD),
                "--config",
                str(CONFIG),
                "--replay",
                str(sim),
                "--output",
                str(out),
                "--force",
                "--quiet",
            ],
            check=True,
        )
        est = logdata.read_log(str(out))
    src = logdata.read_log(str(sim))
    truth, joint, res = src.truth, src.joint, est.residual
    link = int(np.bincount(truth.link_index[truth.link_index > 0]).argmax())
    link_name = src.link_names[link]
    data = model.createData()
    window, count = float(cfg["cpf"]["window"]), int(cfg["cpf"]["window_samples"])
    model_error, prior = float(cfg["cpf"]["model_error"]), float(cfg["cpf"]["force_prior"])
    force = np.linalg.norm(np.nan_to_num(truth.force_base), axis=1)
    onset = truth.t[np.flatnonzero(force > 0.5)[0]]
    quiet = (res.t > 0.5) & (res.t < onset - 0.1)
    sigma = np.hypot(res.residual[quiet].std(axis=0), model_error)
    inv_s = 1.0 / sigma
    jidx = {int(u): i for i, u in enumerate(joint.utime)}
    tidx = {int(u): i for i, u in enumerate(truth.utime)}
    rows = [int(np.searchsorted(res.t, t)) for t in np.linspace(SPAN_END - window, SPAN_END, count)]

    def snaps_of(frame):
        """(R, J linear, J angular, r) of the link frame per snapshot."""
        fid = model.getFrameId(frame)
        out = []
        for k in rows:
            q = joint.position[jidx[int(res.utime[k])]]
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            out.append((data.oMf[fid].rotation.copy(), J[:3].copy(), J[3:].copy(), res.residual[k]))
        return out

    snaps = snaps_of(link_name)
    truth_pts = []
    for k in rows:
        i = tidx.get(int(res.utime[k]))
        truth_pts.append(
            truth.point_link[i]
            if i is not None and truth.link_index[i] == link
            else np.full(3, np.nan)
        )
    truth_pts = np.array(truth_pts)
    held = np.isfinite(truth_pts[:, 0])
    p_true = np.nanmean(truth_pts, axis=0)
    # The truth with its own point per snapshot: each snapshot's row at its point.
    rolled = window_cost_path(truth_pts, held, snaps, inv_s, prior)
    rng = np.random.default_rng(1)
    tris = rob.triangles(rob.link_index(link_name))
    cand = surface_points(tris, 4000, rng)
    near_cloud = surface_points(tris, 40000, rng)
    near_cloud = near_cloud[np.linalg.norm(near_cloud - p_true, axis=1) < 0.015][:400]
    cand = np.vstack([cand, near_cloud, p_true[None, :]])
    cost = window_cost(cand, snaps, inv_s, prior)
    dist = np.linalg.norm(cand - p_true, axis=1)
    near = dist < 0.01
    far = dist >= 0.02
    i_far = np.flatnonzero(far)[np.argmin(cost[far])]
    # The next link out (a point there near the joint's axis makes that
    # joint no torque: the kinematics of a point of this link).
    next_cost = float("nan")
    chain = list(rob.link_names)
    if link_name in chain and chain.index(link_name) + 1 < len(chain):
        nxt = chain[chain.index(link_name) + 1]
        pts = surface_points(rob.triangles(rob.link_index(nxt)), 4000, rng)
        next_cost = float(window_cost(pts, snaps_of(nxt), inv_s, prior).min())
    span = (res.t >= SPAN_END - 0.5) & (res.t <= SPAN_END)
    thr = res.threshold[span]
    detect = float(np.max(np.abs(res.residual[span]) / np.where(thr > 0, thr, np.inf)))
    return {
        "case": name,
        "link": link_name,
        "held": int(held.sum()),
        "truth": float(cost[-1]),
        "truth_rolled": rolled,
        "near": float(cost[near].min()),
        "far": float(cost[i_far]),
        "far_cm": float(100 * dist[i_far]),
        "margin": float(cost[i_far] - cost[near].min()),
        "next": next_cost,
        "detect": detect,
    }


def window_cost_path(points, held, snaps, inv_s, prior):
    """The cost with snapshot i's row at points[i] (the truth's own path),
    over the snapshots held (the truth on the link)."""
    kept = [snap for snap, ok in zip(snaps, held) if ok]
    return float(window_cost(points[held][None], kept, inv_s, prior)[0])


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("cases", nargs="*")
    ap.add_argument("--out", default=str(ROOT / "out" / "contacts"))
    args = ap.parse_args(argv)
    sim_dir = pathlib.Path(args.out) / "sim"
    names = args.cases or ["press_paper3"] + sorted(
        p.stem for p in sim_dir.glob("press_l23_*.lcmlog")
    )
    cfg = yaml.safe_load(CONFIG.read_text())
    model = pin.buildModelFromUrdf(str(URDF))
    rob = robotmod.load_robot(str(URDF))
    print(
        f"{'case':16} {'link':11} {'truth':>8} {'rolled':>8} {'near':>8} {'far':>8} {'far cm':>7} "
        f"{'margin':>7} {'next':>8} {'|r|/thr':>7}"
    )
    for name in names:
        if not (sim_dir / f"{name}.lcmlog").exists():
            print(f"{name:16} no simulated log in {sim_dir}")
            continue
        r = analyse(name, sim_dir, cfg, model, rob)
        print(
            f"{r['case']:16} {r['link']:11} {r['truth']:8.1f} {r['truth_rolled']:8.1f} "
            f"{r['near']:8.1f} {r['far']:8.1f} {r['far_cm']:7.1f} {r['margin']:7.1f} "
            f"{r['next']:8.1f} {r['detect']:7.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
