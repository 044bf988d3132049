"""Cross-check of the core's dynamics against Pinocchio on the same URDF.

At 1,000 random states (q within the joint limits, |qdot| up to 2 rad/s) the
inertia matrix M, gravity g, C qdot, C^T qdot and every link Jacobian from
build/tests/dynamics_probe agree with Pinocchio's to 1e-9, relative to the
size of each quantity.
"""

import os
import subprocess

import numpy as np
import pinocchio as pin

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
URDF = os.path.join(ROOT, "config", "lwr4plus", "lwr4plus.urdf")
BUILD = os.environ.get("CONTACT_BUILD_DIR", os.path.join(ROOT, "build"))
PROBE = os.path.join(BUILD, "tests", "dynamics_probe")
N_STATES = 1000
RTOL = 1e-9


def pinocchio_quantities(model, data, q, v):
    n = model.nv
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    g = pin.computeGeneralizedGravity(model, data, q)
    Cqd = pin.nonLinearEffects(model, data, q, v) - g
    C = pin.computeCoriolisMatrix(model, data, q, v)
    CTqd = C.T @ v
    pin.computeJointJacobians(model, data, q)
    jac = []
    for j in range(1, n + 1):
        J = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        jac.append(J)  # rows: linear, then angular, like ours
    return M, g, Cqd, CTqd, jac


def test_dynamics_agree_with_pinocchio():
    assert os.path.exists(PROBE), "%s missing: build the C++ tree first (scripts/setup.sh)" % PROBE
    model = pin.buildModelFromUrdf(URDF)
    data = model.createData()
    n = model.nv
    assert n == 7
    rng = np.random.default_rng(20261213)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    qs = rng.uniform(lo, hi, size=(N_STATES, n))
    vs = rng.uniform(-2.0, 2.0, size=(N_STATES, n))
    text = "\n".join(" ".join("%.17g" % x for x in np.concatenate([q, v])) for q, v in zip(qs, vs))
    out = subprocess.run(
        [PROBE, URDF], input=text, capture_output=True, text=True, check=True
    ).stdout
    rows = [np.array(line.split(), dtype=float) for line in out.strip().splitlines()]
    assert len(rows) == N_STATES

    worst = {}
    for q, v, row in zip(qs, vs, rows):
        M, g, Cqd, CTqd, jac = pinocchio_quantities(model, data, q, v)
        k = 0
        ours = {}
        ours["M"] = row[k : k + n * n].reshape(n, n)
        k += n * n
        ours["g"] = row[k : k + n]
        k += n
        ours["Cqd"] = row[k : k + n]
        k += n
        ours["CTqd"] = row[k : k + n]
        k += n
        for j in range(n):
            ours["J%d" % (j + 1)] = row[k : k + 6 * n].reshape(6, n)
            k += 6 * n
        theirs = {"M": M, "g": g, "Cqd": Cqd, "CTqd": CTqd}
        theirs.update({"J%d" % (j + 1): jac[j] for j in range(n)})
        for name, ref in theirs.items():
            err = np.linalg.norm(ours[name] - ref) / max(
                np.linalg.norm(ref), 1e-12 if name[0] != "C" else 1.0
            )
            worst[name] = max(worst.get(name, 0.0), err)
    print("worst relative disagreement with Pinocchio over %d states:" % N_STATES)
    for name, err in worst.items():
        print("  %-5s %.2e" % (name, err))
    for name, err in worst.items():
        assert err < RTOL, "%s differs from Pinocchio by %.3e relative" % (name, err)
