"""The generated 12-joint arm (config/generate/make_serial12.py,
config/serial12/) of the joint-count benchmark: the committed files are the
generator's output, and the model is a physical 12-joint chain."""

import subprocess
import sys

import numpy as np
import pinocchio as pin

from contact_tools.plant import inertia_is_physical


def test_generated_files_are_current(repo_root):
    script = repo_root / "config" / "generate" / "make_serial12.py"
    proc = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_serial12_model(repo_root):
    model = pin.buildModelFromUrdf(str(repo_root / "config" / "serial12" / "serial12.urdf"))
    assert model.nq == model.nv == 12
    masses = [model.inertias[i].mass for i in range(1, model.njoints)]
    assert masses[0] == 3.0 and masses[-1] == 0.4
    assert np.isclose(sum(masses), 20.4, atol=1e-6)  # 3.0 kg down to 0.4 kg
    for i in range(1, model.njoints):
        assert inertia_is_physical(model.inertias[i].mass, model.inertias[i].inertia)
    # Not planar: at a bent pose the 12 columns of the Jacobian at the tip
    # span all 6 directions.
    data = model.createData()
    q = np.array([0.2 if j % 2 == 0 else 0.35 for j in range(12)])
    J = pin.computeJointJacobian(model, data, q, model.njoints - 1)
    assert np.linalg.matrix_rank(J, tol=1e-6) == 6
    # The mass matrix is positive definite and gravity loads the pitch joints.
    M = pin.crba(model, data, q)
    assert np.min(np.linalg.eigvalsh(0.5 * (M + M.T))) > 0.0
    g = pin.computeGeneralizedGravity(model, data, q)
    assert abs(g[1]) > 10.0  # N m at the first pitch joint
