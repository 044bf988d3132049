#!/usr/bin/env python3
"""How much of a held contact's path on the link the rolling law explains
(cpf.rolling, README "The filter that follows contacts that move").

A fingertip that keeps its orientation while the link turns under it moves
on the link without slip by -rho dTheta x n (dTheta: the link's turn in its
own frame, n: the normal). For each MuJoCo case named, from its simulated
log (bench/contacts.py keeps them in out/contacts/sim): the truth's centre
of pressure in the link frame over the hold (from 0.7 s after the push's
onset to 0.2 s before its end), Theta integrated from the link's body
angular velocity (Pinocchio, the logged joint positions and velocities),
n from the truth force at the end (mostly normal), and the one rho that
fits the path best by least squares. Prints the path's rms about its end
point and what the fitted law leaves of it.

  python3 bench/contacts_rolling.py [--sim out/contacts/sim] press_r10_0 press_r20_1 ...
"""

import argparse
import pathlib
import sys

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from contact_tools import logdata  # noqa: E402

URDF = ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"


def rolling_fit(model, data, log):
    """(link name, path rms m, residual rms m, rho m) of one log's push."""
    tr, j = log.truth, log.joint
    pl = np.asarray(tr.point_link)
    li = np.asarray(tr.link_index)
    fb = np.asarray(tr.force_base)
    if pl.ndim == 3:  # per contact slot: the first
        pl, li, fb = pl[:, 0, :], li[:, 0], fb[:, 0, :]
    tt = np.asarray(tr.t)
    idx = np.where(np.asarray(tr.has_contact).astype(bool))[0]
    if idx.size == 0:
        raise ValueError("no contact in the truth")
    name = log.link_names[int(li[idx[0]])]
    fid = model.getFrameId(name)
    tj, q, qd = np.asarray(j.t), np.asarray(j.position), np.asarray(j.velocity)
    theta = np.zeros((len(tj), 3))
    for k in range(1, len(tj)):
        pin.forwardKinematics(model, data, q[k], qd[k])
        pin.updateFramePlacements(model, data)
        w = pin.getFrameVelocity(model, data, fid, pin.LOCAL).angular
        theta[k] = theta[k - 1] + w * (tj[k] - tj[k - 1])
    th = np.stack([np.interp(tt, tj, theta[:, c]) for c in range(3)], axis=1)
    sel = idx[(tt[idx] > tt[idx[0]] + 0.7) & (tt[idx] < tt[idx[-1]] - 0.2)]
    end = sel[-1]
    kj = min(np.searchsorted(tj, tt[end]), len(tj) - 1)
    pin.forwardKinematics(model, data, q[kj])
    pin.updateFramePlacements(model, data)
    n = -data.oMf[fid].rotation.T @ fb[end]
    n /= np.linalg.norm(n)
    dp = pl[sel] - pl[end]  # where the point was, from where it ends
    x = np.cross(th[end] - th[sel], n)  # the law's direction, per unit rho
    rho = float((x * dp).sum() / max((x * x).sum(), 1e-300))
    res = dp - rho * x
    rms = lambda a: float(np.sqrt((a**2).sum(axis=1).mean()))  # noqa: E731
    return name, rms(dp), rms(res), rho


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--sim", default=str(ROOT / "out" / "contacts" / "sim"))
    ap.add_argument("cases", nargs="+", help="case names, e.g. press_r10_0")
    args = ap.parse_args(argv)
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    print("| case | link | path rms mm | left by the law mm | rho mm |")
    print("|---|---|---|---|---|")
    for case in args.cases:
        path = pathlib.Path(args.sim) / (case + ".lcmlog")
        name, path_rms, left, rho = rolling_fit(model, data, logdata.read_log(str(path)))
        print(f"| {case} | {name} | {1e3 * path_rms:.2f} | {1e3 * left:.2f} | {1e3 * rho:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
