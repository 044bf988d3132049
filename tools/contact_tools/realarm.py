"""An arm "like the LWR4+" and its identification, for contact-demo and
bench/real_arm.py.

The arm is config/scenarios/lwr4plus_like.yaml (the geared plant with a
seeded per-link mismatch and seeded torque-sensor offsets and drift); `arm`
moves any scenario mapping onto it with a given seed (plant and
measurement sections; the trajectory, force, duration and noise seed stay).
The excitation is config/excitation/lwr4plus.yaml, written by
`contact-excite config/lwr4plus/lwr4plus.urdf --restarts 1 --maxiter 3 --out
config/excitation/lwr4plus` (a short optimisation, 2 min on a loaded
machine: condition number of the base regressor 57.9; the default 3 x 40
iterations reach about 40); the first line of the file says so;
the validation motion is per-joint cosines that differ from it and from the
paper's trajectory (13).
"""

import copy
import os
import pathlib
import time

import numpy as np
import yaml

from contact_tools import identify
from contact_tools import scenario as scn
from contact_tools import sim as simmod

ROOT = pathlib.Path(os.environ.get("CONTACT_ROOT", pathlib.Path(__file__).resolve().parents[2]))
SCENARIOS = ROOT / "config" / "scenarios"
LIKE = SCENARIOS / "lwr4plus_like.yaml"
EXCITATION = ROOT / "config" / "excitation" / "lwr4plus.yaml"
CONFIG = ROOT / "config" / "lwr4plus.yaml"

#: A contact-free motion for contact-identify --validate (not the excitation).
VALIDATION = {
    "type": "cosine",
    "q0": [0.0, 0.0, 0.0, 1.5707963, 0.0, 0.0, 0.7853982],
    "amplitude": [0.4, 0.3, 0.4, 0.3, 0.5, 0.4, 0.5],
    "omega": [0.9, 1.3, 0.7, 1.1, 1.5, 0.8, 1.2],
}


def like_dict():
    """The like-LWR4+ scenario file as a mapping."""
    return yaml.safe_load(LIKE.read_text())


def arm(d, seed):
    """The scenario mapping d moved onto the like-LWR4+ arm of `seed`: its plant
    and measurement sections, plant.mismatch.seed and
    measurement.torque_bias_random.seed = seed; d keeps its trajectory, force,
    duration and noise seed; its targets and controller are dropped."""
    like = like_dict()
    d = copy.deepcopy(d)
    d["plant"] = copy.deepcopy(like["plant"])
    d["plant"]["mismatch"]["seed"] = int(seed)
    d["measurement"] = copy.deepcopy(like["measurement"])
    d["measurement"]["torque_bias_random"]["seed"] = int(seed)
    d.pop("controller", None)
    d.pop("targets", None)
    return d


def motion(seed, trajectory, duration, noise_seed):
    """A contact-free run of the arm of `seed` along `trajectory` (a mapping)."""
    d = arm(like_dict(), seed)
    d["trajectory"] = copy.deepcopy(trajectory)
    d["duration"] = float(duration)
    d["seed"] = int(noise_seed)
    d["force"] = None
    return d


def excitation(seed, duration=60.0, coefficients=EXCITATION):
    """The excitation run of the arm of `seed` (noise seed 1000 + seed)."""
    traj = {"type": "fourier", "file": str(pathlib.Path(coefficients).resolve())}
    return motion(seed, traj, duration, 1000 + seed)


def validation(seed, duration=20.0):
    """The validation run of the arm of `seed` (noise seed 4000 + seed)."""
    return motion(seed, VALIDATION, duration, 4000 + seed)


def simulate(name, d, path, start=0.0):
    """Simulate the scenario mapping d into the LCM log `path` (JOINT_STATE
    and the ground truth, as contact-sim writes them); kept if it exists.
    start: the samples before it (s) are simulated but not written (a rest
    log without the simulation's start transient: the plant is placed at
    rest at the trajectory's start, where the mismatched arm is not quite
    in equilibrium under the nominal feed-forward, and settles in ~0.15 s)."""
    path = pathlib.Path(path)
    if path.exists():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    sc = scn.scenario_from_dict(d, str(SCENARIOS), name=name)
    return simmod.write_log(simmod.build_simulation(sc), path, start)


def identify_arm(excite_log, validate_log, out_dir, config=CONFIG):
    """contact-identify EXCITE --validate VALIDATE --offsets --config CONFIG
    --out OUT_DIR (the library call); returns (report, wall time s). The
    report gets "cpu_s", the process's CPU time of the call (on a loaded
    machine the wall time measures the load as well)."""
    t0, c0 = time.perf_counter(), time.process_time()
    report = identify.run(
        [excite_log], config, out_dir, validate=[validate_log], offsets=True, log=lambda m: None
    )
    report["cpu_s"] = time.process_time() - c0
    return report, time.perf_counter() - t0


def true_model(seed):
    """(Simulation of the arm of `seed`, its true inertial parameters pi (10 per
    link, Pinocchio's order), the nominal Pinocchio model)."""
    sc = scn.scenario_from_dict(arm(like_dict(), seed), str(SCENARIOS), name="arm")
    sim = simmod.Simulation(sc)
    pi = np.concatenate(
        [sim.plant.model.inertias[i].toDynamicParameters() for i in range(1, sim.model.njoints)]
    )
    return sim, pi, sim.model
