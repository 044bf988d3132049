"""The momentum residual on the simulated plant, through contactd --replay.

For a push on each link 1..7 the residual tracks the true external torque
J_c^T f within the noise, and the true link is always among the candidates
(isolated link <= true link: links isolated..n stay candidates); the
contact-free run of the paper's whole trajectory raises no detection.
"""

import copy
import os
import subprocess

import numpy as np
import pytest
import yaml

from contact_tools import contract, logdata
from contact_tools import scenario as scn
from contact_tools import sim as simmod

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("CONTACT_BUILD_DIR", os.path.join(ROOT, "build"))
CONTACTD = os.path.join(BUILD, "daemon", "contactd")
CONFIG = os.path.join(ROOT, "config", "lwr4plus.yaml")
SCEN = os.path.join(ROOT, "config", "scenarios")

# A side-wall point of each link (link frame, m), pushed along its inward
# normal tilted 25 deg about the link's joint axis.
POINTS = {
    1: (0.0, -0.06, 0.10),
    2: (0.06, 0.0, 0.12),
    3: (-0.032, -0.052, 0.061),
    4: (0.06, 0.0, 0.12),
    5: (0.0, -0.06, 0.10),
    6: (-0.043, -0.0495, -0.023),
    7: (0.04, 0.0, -0.015),
}


def write_log(sim, samples, path):
    with logdata.LogWriter(path) as ev:
        for s in samples:
            utime = int(round(s.t * 1e6))
            joint, truth = simmod._encode_sample(sim, s, utime)
            ev.write_event(utime, contract.JOINT_STATE, joint)
            ev.write_event(utime, contract.CONTACT_TRUTH, truth)


def run_case(d, tmp_path, name):
    """(estimator log data, the plant's SimResult) of one scenario dict."""
    assert os.path.exists(CONTACTD), "%s missing: build first (scripts/setup.sh)" % CONTACTD
    sc = scn.scenario_from_dict(d, SCEN, name=name)
    sim = simmod.build_simulation(sc)
    samples = list(sim.samples())
    sim_log, est_log = tmp_path / (name + ".sim.lcmlog"), tmp_path / (name + ".lcmlog")
    write_log(sim, samples, sim_log)
    subprocess.run(
        [
            CONTACTD,
            "--config",
            CONFIG,
            "--replay",
            str(sim_log),
            "--output",
            str(est_log),
            "--quiet",
        ],
        check=True,
    )
    return logdata.read_log(str(est_log)), simmod.collect(sim, samples)


@pytest.mark.parametrize("link", range(1, 8))
def test_residual_tracks_the_external_torque_and_keeps_the_true_link(link, tmp_path):
    with open(os.path.join(SCEN, "paper_link6.yaml")) as f:
        d = yaml.safe_load(f)
    d = copy.deepcopy(d)
    d["duration"] = 2.0
    d["integration"] = {"substep": 0.001}
    d["force"].update(
        {
            "link": "lwr_link_%d" % link,
            "point": list(POINTS[link]),
            "project_to_surface": True,
            "magnitude": 25.0,
            "onset": 0.5,
            "ramp": 0.2,
            "end": 10.0,
        }
    )
    d["force"]["direction"] = {"type": "normal_tilt", "tilt_deg": 25.0}
    data, truth = run_case(d, tmp_path, "link%d" % link)
    utime = np.round(truth.t * 1e6).astype(np.int64)
    res = data.residual
    idx = {u: k for k, u in enumerate(res.utime)}
    steady = [k for k, u in enumerate(utime) if truth.t[k] > 0.8 and u in idx]
    r = np.array([res.residual[idx[utime[k]]] for k in steady])
    tau = truth.tau_ext_true[steady]
    err = r - tau
    rms = np.sqrt(np.mean(err**2, axis=0))
    thr = np.array([res.threshold[idx[utime[k]]] for k in steady])
    # Within the noise: the tracking error's RMS is below the predicted noise
    # level (threshold / k_sigma, the threshold holding 5 sigma), joint by joint.
    assert np.all(rms < np.mean(thr, axis=0) / 5.0 * 1.5 + 0.02), "link %d: rms %s" % (link, rms)
    # The push is seen, and the true link is among the candidates.
    inc = np.array([res.in_contact[idx[utime[k]]] for k in steady]).astype(bool)
    iso = np.array([res.link_index[idx[utime[k]]] for k in steady])
    assert inc.mean() > 0.99, "link %d: in contact on %.1f %% of the samples" % (
        link,
        100 * inc.mean(),
    )
    assert np.all((iso[inc] >= 1) & (iso[inc] <= link)), "link %d: isolated %s" % (
        link,
        np.unique(iso[inc]),
    )


def test_the_contact_free_trajectory_raises_no_detection(tmp_path):
    with open(os.path.join(SCEN, "contact_free.yaml")) as f:
        d = yaml.safe_load(f)
    d["integration"] = {"substep": 0.001}
    data, _ = run_case(d, tmp_path, "free")
    assert len(data.residual.utime) >= 12600
    assert int(np.sum(data.residual.in_contact)) == 0
    assert int(np.sum(data.cpf.num_contacts > 0)) == 0
    assert int(np.sum(data.pinv.num_contacts > 0)) == 0
