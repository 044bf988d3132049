"""contact-sim: the plant simulator that feeds the contact estimator.

Simulates the robot of a scenario (config/scenarios/*.yaml; plant.model
ideal: a computed-torque controller; geared: rotor inertia, a stiff joint PD
and link-side torque sensors) tracking the scenario's trajectory, with an
optional scripted contact force, and writes what the robot's sensors would
report (joint_state_v2_t by default: a source id, random per run unless
--source-id is given, and sequence numbers 1, 2, 3, ...; with --auth-key an
HMAC-SHA256; --legacy-joint-state for joint_state_t) and the ground truth
(contact_estimate_t, METHOD_GROUND_TRUTH) to an LCM log, or publishes them
in real time.

The library part (build_simulation, Simulation.samples, run_simulation)
needs no LCM, so evaluation and benchmark scripts can call it directly.
"""

import argparse
import dataclasses
import math
import os
import pathlib
import sys
import time

import numpy as np

from contact_tools.plant import (
    ComputedTorqueController,
    GearedJointController,
    Plant,
    contact_jacobian,
    load_model,
    mismatched_model,
)
from contact_tools.plant_force import ContactForce
from contact_tools.scenario import (
    ScenarioError,
    build_trajectory,
    joint_vector,
    load_scenario,
    with_overrides,
)


def measurement_noise(sc, n, k_total):
    """The torque and velocity noise of every sample (k_total, n), drawn up
    front from the scenario's seed, so a run is reproducible whatever is done
    with the samples (the same stream for every engine)."""
    rng = np.random.default_rng(sc.seed)
    tau_noise = rng.standard_normal((k_total, n)) * sc.measurement.torque_noise_std
    vel_noise = rng.standard_normal((k_total, n)) * sc.measurement.velocity_noise_std
    return tau_noise, vel_noise


@dataclasses.dataclass
class Sample:
    """One sample of the simulation (all sizes n unless noted).

    t: s. q, v, tau_meas: what the sensors report (rad, rad/s, N m).
    q_true, v_true: the plant state. q_des: the trajectory. tau_cmd: the
    commanded (= applied motor) torque, N m. tau_ext: true external joint
    torque J_c^T f, N m. force_base, point_base: (3,) N, m (the point is
    reported even while the force is zero). qdd_true: the plant's
    acceleration at t under tau_cmd (the first RK4 stage of the next step),
    rad/s^2. tau_sensor: what the torque sensor measures before noise and
    bias, N m (ideal: tau_cmd; geared, link_sensor: tau_J = tau_cmd -
    tau_fric - B qdd_true; geared, motor_current: tau_cmd).
    """

    index: int
    t: float
    q: np.ndarray
    v: np.ndarray
    tau_meas: np.ndarray
    q_true: np.ndarray
    v_true: np.ndarray
    q_des: np.ndarray
    tau_cmd: np.ndarray
    tau_ext: np.ndarray
    force_base: np.ndarray
    point_base: np.ndarray
    qdd_true: np.ndarray | None = None
    tau_sensor: np.ndarray | None = None
    #: engine mujoco: the truth per touched link (dicts, plant_mujoco) and
    #: MuJoCo's individual contacts; None on the Pinocchio engine.
    truth_contacts: list | None = None
    raw_contacts: list | None = None


@dataclasses.dataclass
class SimResult:
    """A whole run as arrays: time along the first axis (k samples).

    t (k,) s; q, v, tau_meas (k, n) measured; q_true, v_true, q_des,
    tau_cmd, tau_ext_true (k, n); force_base, point_base (k, 3) N, m;
    point_link (3,) m (None without a force); link_name, link_index (1-based,
    0 without a force); qdd_true, tau_sensor (k, n) as in Sample.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau_meas: np.ndarray
    q_true: np.ndarray
    v_true: np.ndarray
    q_des: np.ndarray
    tau_cmd: np.ndarray
    tau_ext_true: np.ndarray
    force_base: np.ndarray
    point_base: np.ndarray
    point_link: np.ndarray | None
    link_name: str
    link_index: int
    qdd_true: np.ndarray | None = None
    tau_sensor: np.ndarray | None = None

    @property
    def contact_active(self):
        """(k,) bool: the applied force is non-zero."""
        return np.linalg.norm(self.force_base, axis=1) > 0.0

    def summary(self):
        """One line: samples, max tracking error, peak force."""
        err = np.max(np.abs(self.q_true - self.q_des)) if len(self.t) else 0.0
        peak = np.max(np.linalg.norm(self.force_base, axis=1)) if len(self.t) else 0.0
        end = self.t[-1] if len(self.t) else 0.0
        return (
            f"{len(self.t)} samples, {end:.3f} s, max tracking error "
            f"{err:.3e} rad, peak force {peak:.2f} N"
        )


class Simulation:
    """A scenario made runnable: models, plant, controller, force, noise.

    reference: integrate with plant.Plant in Python (the reference path)
    instead of its C++ twin fastplant.FastPlant with the controller
    (the same trajectories to rounding, several times faster; compiled on
    first use). Where the C++ plant
    cannot be built the Python one is used and a line on stderr says why.
    """

    #: Samples per C++ call of the fast path (a run streams in chunks).
    CHUNK = 250

    def __init__(self, scenario, reference=False):
        self.scenario = scenario
        self.model = load_model(scenario.urdf)
        n = self.model.nv
        self.n = n
        self.trajectory = build_trajectory(scenario.trajectory, n)
        pc = scenario.plant
        mis = pc.mismatch
        self.mismatch_draws = None
        if mis.scale != 1.0 or mis.links or mis.random:
            try:
                plant_model, self.mismatch_draws = mismatched_model(self.model, mis)
            except ValueError as exc:
                raise ScenarioError(str(exc)) from None
        else:
            plant_model = self.model
        self.geared = pc.model == "geared"
        self.motor_current = self.geared and pc.torque_source == "motor_current"
        if self.geared:
            rotor = joint_vector(pc.rotor_inertia, n, "plant.rotor_inertia")
            if plant_model is self.model:
                plant_model = self.model.copy()
            plant_model.armature = rotor.copy()
            #: The controller's model: nominal links, the rotor inertia B.
            self.control_model = self.model.copy()
            self.control_model.armature = rotor.copy()
        else:
            self.control_model = self.model
        self.force = None
        if scenario.force is not None:
            q_onset = self.trajectory.evaluate(scenario.force.onset)[0]
            self.force = ContactForce(scenario.force, plant_model, scenario.urdf, q_onset)
        self.plant = Plant(plant_model, scenario.plant, self.force)
        if self.geared:
            self.controller = GearedJointController(
                self.control_model, self.trajectory, pc.joint_stiffness
            )
        else:
            self.controller = ComputedTorqueController(
                self.model, self.trajectory, scenario.controller
            )
        self._kin_data = plant_model.createData()
        #: fastplant.FastPlant, or None on the reference path.
        self.fast_plant = None
        if not reference:
            from contact_tools import fastplant

            try:
                self.fast_plant = fastplant.FastPlant(self.plant)
                self.fast_plant.set_controller(self.controller)
            except fastplant.Unavailable as exc:
                self.fast_plant = None
                print(
                    f"contact-sim: the C++ plant is unavailable, using the Python one: {exc}",
                    file=sys.stderr,
                )

        meas = scenario.measurement
        self.dt = meas.sample_period
        self.num_samples = int(math.floor(scenario.duration / self.dt + 1e-9)) + 1
        substep = min(
            scenario.integration.substep,
            self.plant.friction_step_limit(self.trajectory.evaluate(0.0)[0]),
        )
        self.num_substeps = max(1, int(math.ceil(self.dt / substep - 1e-9)))
        self.h = self.dt / self.num_substeps
        #: Torque-sensor bias at t = 0, N m, and its drift, N m/s.
        self.bias = joint_vector(meas.torque_bias, n, "measurement.torque_bias")
        drift = joint_vector(meas.torque_bias_drift, n, "measurement.torque_bias_drift")
        if meas.bias_random is not None:
            drawn_bias, drawn_drift = meas.bias_random.draw(n)
            self.bias = self.bias + drawn_bias
            drift = drift + drawn_drift
        self.bias_drift = drift / 60.0
        #: The sensors' clock at t = 0 (measurement.sensor_clock_start), s.
        self.sensor_clock_start = float(meas.sensor_clock_start)
        old_joint, old_offset = meas.old_torque_offset
        if old_joint:
            if old_joint > n:
                raise ScenarioError(f"measurement.torque_offset_joint: the robot has {n} joints")
            self.bias[old_joint - 1] += old_offset

    def torque_bias(self, t):
        """The torque sensors' bias at the run's t (size n), N m: self.bias is
        its value at the sensors' clock 0, which is sensor_clock_start before
        the run's t = 0."""
        return self.bias + self.bias_drift * (self.sensor_clock_start + t)

    @property
    def link_index(self):
        """1-based index of the contact link (its joint), 0 without force."""
        return self.force.joint_id if self.force is not None else 0

    def samples(self):
        """Yield a Sample per sample period, from t = 0 to the duration."""
        if self.fast_plant is None:
            yield from self._samples_reference()
            return
        for c in self.sample_chunks():
            k0 = c["k0"]
            q_meas, v_meas, tau_meas = c["q_meas"], c["v_meas"], c["tau_meas"]
            q_true, v_true, q_des, tau_cmd = c["q_true"], c["v_true"], c["q_des"], c["tau_cmd"]
            tau_ext, force_base, point_base = c["tau_ext"], c["force_base"], c["point_base"]
            qdd, tau_sensor = c["qdd"], c["tau_sensor"]
            for j in range(len(q_meas)):
                yield Sample(
                    index=k0 + j,
                    t=(k0 + j) * self.dt,
                    q=q_meas[j],
                    v=v_meas[j],
                    tau_meas=tau_meas[j],
                    q_true=q_true[j],
                    v_true=v_true[j],
                    q_des=q_des[j],
                    tau_cmd=tau_cmd[j],
                    tau_ext=tau_ext[j],
                    force_base=force_base[j],
                    point_base=point_base[j],
                    qdd_true=qdd[j],
                    tau_sensor=tau_sensor[j],
                )

    def sample_chunks(self):
        """The samples of the C++ plant (fast_plant) a chunk at a time: yield
        dicts of (k, ...) arrays, rows = samples k0 .. k0 + k - 1 (key k0,
        times (k,) s, and the Sample fields: q_meas, v_meas, tau_meas,
        q_true, v_true, q_des, tau_cmd, tau_ext, force_base, point_base, qdd,
        tau_sensor). samples() yields their rows."""
        if self.fast_plant is None:
            raise RuntimeError("sample_chunks needs the C++ plant (fast_plant)")
        # The same computation as _samples_reference, in chunks of samples:
        # the trajectory and the torque-sensor bias vectorised, the
        # controller and the plant of each sample (measured state, command,
        # acceleration, truth, the RK4 substeps) in one C++ call per chunk.
        sc = self.scenario
        meas = sc.measurement
        n, k_total = self.n, self.num_samples
        tau_noise, vel_noise = measurement_noise(sc, n, k_total)
        link_sensor = self.geared and not self.motor_current
        plant, dt = self.plant, self.dt
        rotor = plant.rotor_inertia
        state = [self.trajectory.evaluate(0.0)[0], np.zeros(n)]
        for k0 in range(0, k_total, self.CHUNK):
            k1 = min(k_total, k0 + self.CHUNK)
            times = np.arange(k0, k1) * dt
            desired = self.trajectory.evaluate_many(times)
            r = self.fast_plant.run(
                k0,
                k1,
                k_total,
                dt,
                self.h,
                self.num_substeps,
                meas.position_quantum,
                sc.controller.feedback == "true",
                state,
                desired,
                vel_noise[k0:k1],
            )
            tau_cmd, qdd = r["tau_cmd"], r["qdd"]
            if link_sensor:
                tau_sensor = tau_cmd - plant.friction(r["v_true"]) - rotor * qdd
            else:
                tau_sensor = tau_cmd.copy()
            bias = self.bias + self.bias_drift * (self.sensor_clock_start + times[:, None])
            tau_meas = tau_sensor + tau_noise[k0:k1] + bias
            yield {
                "k0": k0,
                "times": times,
                "q_meas": r["q_meas"],
                "v_meas": r["v_meas"],
                "tau_meas": tau_meas,
                "q_true": r["q_true"],
                "v_true": r["v_true"],
                "q_des": desired[0],
                "tau_cmd": tau_cmd,
                "tau_ext": r["tau_ext"],
                "force_base": r["force_base"],
                "point_base": r["point_base"],
                "qdd": qdd,
                "tau_sensor": tau_sensor,
            }

    def _samples_reference(self):
        """samples() with the Python plant (plant.Plant): the reference path."""
        sc = self.scenario
        meas = sc.measurement
        n, k_total = self.n, self.num_samples
        tau_noise, vel_noise = measurement_noise(sc, n, k_total)
        quantum = meas.position_quantum
        feedback_true = sc.controller.feedback == "true"
        plant = self.plant

        q, v = self.trajectory.evaluate(0.0)[0], np.zeros(n)
        for k in range(k_total):
            t = k * self.dt
            q_meas = np.round(q / quantum) * quantum if quantum > 0 else q
            v_meas = v + vel_noise[k]
            desired = self.trajectory.evaluate(t)
            if feedback_true:
                tau_cmd = self.controller.torque(t, q, v, desired)
            else:
                tau_cmd = self.controller.torque(t, q_meas, v_meas, desired)
            qdd = plant.acceleration(t, q, v, tau_cmd, self.force is not None)
            if self.geared and not self.motor_current:
                tau_sensor = tau_cmd - self.plant.friction(v) - self.plant.rotor_inertia * qdd
            else:
                tau_sensor = tau_cmd
            tau_meas = tau_sensor + tau_noise[k] + self.torque_bias(t)

            force_base = np.zeros(3)
            point_base = np.zeros(3)
            tau_ext = np.zeros(n)
            if self.force is not None:
                point_base, R_B_L, J_c = contact_jacobian(
                    self.plant.model, self._kin_data, q, self.force.frame_id, self.force.point_L
                )
                force_base = self.force.force_base(t, R_B_L)
                tau_ext = J_c.T @ force_base

            yield Sample(
                index=k,
                t=t,
                q=q_meas.copy(),
                v=v_meas,
                tau_meas=tau_meas,
                q_true=q.copy(),
                v_true=v.copy(),
                q_des=desired[0],
                tau_cmd=tau_cmd,
                tau_ext=tau_ext,
                force_base=force_base,
                point_base=point_base,
                qdd_true=qdd.copy(),
                tau_sensor=tau_sensor.copy(),
            )

            if k + 1 < k_total:
                for s in range(self.num_substeps):
                    q, v = self.plant.step(t + s * self.h, q, v, tau_cmd, self.h)


def build_simulation(scenario_or_path, duration=None, seed=None, noise=True, reference=False):
    """A Simulation from a Scenario or a scenario file, with overrides
    (reference: the Python plant, see Simulation)."""
    scenario = scenario_or_path
    if not hasattr(scenario, "measurement"):
        scenario = load_scenario(scenario_or_path)
    scenario = with_overrides(scenario, duration=duration, seed=seed, noise=noise)
    if scenario.engine == "mujoco":
        from contact_tools.plant_mujoco import MujocoSimulation

        return MujocoSimulation(scenario)
    return Simulation(scenario, reference=reference)


#: SimResult's per-sample arrays: (field, Sample attribute, sample_chunks()
#: key, width: None for one per joint).
_RESULT_ARRAYS = (
    ("q", "q", "q_meas", None),
    ("v", "v", "v_meas", None),
    ("tau_meas", "tau_meas", "tau_meas", None),
    ("q_true", "q_true", "q_true", None),
    ("v_true", "v_true", "v_true", None),
    ("q_des", "q_des", "q_des", None),
    ("tau_cmd", "tau_cmd", "tau_cmd", None),
    ("tau_ext_true", "tau_ext", "tau_ext", None),
    ("force_base", "force_base", "force_base", 3),
    ("point_base", "point_base", "point_base", 3),
    ("qdd_true", "qdd_true", "qdd", None),
    ("tau_sensor", "tau_sensor", "tau_sensor", None),
)


def _sim_result(simulation, t, column):
    """The SimResult of times t whose arrays column(Sample attribute,
    sample_chunks() key, width) gives."""
    force = simulation.force
    arrays = {
        field: column(attr, key, simulation.n if width is None else width)
        for field, attr, key, width in _RESULT_ARRAYS
    }
    return SimResult(
        t=t,
        point_link=None if force is None else force.point_L.copy(),
        link_name="" if force is None else force.link_name,
        link_index=simulation.link_index,
        **arrays,
    )


def collect(simulation, samples):
    """Stack an iterable of Sample into a SimResult."""
    samples = list(samples)

    def stack(attr, _key, width):
        if not samples:
            return np.zeros((0, width))
        return np.array([getattr(s, attr) for s in samples])

    return _sim_result(simulation, np.array([s.t for s in samples]), stack)


def collect_chunks(simulation, chunks):
    """collect() of the samples of sample_chunks() chunks, from the chunks'
    arrays (the same SimResult, without a Sample per sample)."""
    chunks = list(chunks)

    def stack(_attr, key, width):
        if not chunks:
            return np.zeros((0, width))
        return np.concatenate([c[key] for c in chunks])

    t = np.concatenate([c["times"] for c in chunks]) if chunks else np.zeros(0)
    return _sim_result(simulation, t, stack)


def run_simulation(scenario_or_path, duration=None, seed=None, noise=True):
    """Run a scenario to the end and return its SimResult (no LCM)."""
    sim = build_simulation(scenario_or_path, duration=duration, seed=seed, noise=noise)
    return collect(sim, sim.samples())


# --------------------------------------------------------------------------
# Command line.


def write_log(sim, path, start=0.0, generated=False):
    """Run the simulation `sim` into the LCM log `path` (JOINT_STATE and
    CONTACT_TRUTH per sample, as contact-sim writes them), through a
    temporary file renamed at the end, so that a log that exists is whole.
    start: samples before it (s) are simulated but not written. generated:
    encode through the generated LCM classes (the same bytes, slower: the
    reference, see _encode_sample)."""
    from contact_tools import contract, logdata

    path = pathlib.Path(path)
    tmp = path.with_suffix(".%d.tmp" % os.getpid())
    bulk = not generated and getattr(sim, "fast_plant", None) is not None
    with logdata.LogWriter(tmp) as ev:
        if bulk:  # the same events, a chunk of samples at a time
            for c in sim.sample_chunks():
                keep = c["times"] >= start - 1e-9
                data, channels = _chunk_events(sim, c, keep, ev.next_number)
                ev.write_encoded(data, channels)
        else:
            for s in sim.samples():
                if s.t < start - 1e-9:
                    continue
                utime = int(round(s.t * 1e6))
                joint, truth = _encode_sample(sim, s, utime, generated=generated)
                ev.write_event(utime, contract.JOINT_STATE, joint)
                ev.write_event(utime, contract.CONTACT_TRUTH, truth)
    os.replace(tmp, path)
    return path


def _chunk_events(
    sim,
    chunk,
    keep,
    number,
    joint=None,
    joint_channel=None,
    truth_channel=None,
    start_utime=0,
):
    """(bytes, channels) of the JOINT_STATE and CONTACT_TRUTH events of the
    rows `keep` of a sample_chunks() chunk, event numbers from `number`:
    what write_event(utime, ..., _encode_sample(...)) writes for each of
    those samples, built as numpy records (one per sample and kind: with a
    contact or without) instead of message by message.

    joint: None for joint_state_t (contract.pack_joint_state's bytes), or a
    JointStateV2Encoder (its bytes: its source, its next sequence numbers,
    which it advances by the rows written, its MAC key); joint_channel,
    truth_channel: the channels (default JOINT_STATE, CONTACT_TRUTH);
    start_utime: added to every utime and log timestamp (us)."""
    from contact_tools import contract, logdata

    types = contract.lcm_types()
    rows = np.flatnonzero(keep)
    if rows.size == 0:
        return b"", []
    n = sim.n
    # utime as int(round(t * 1e6)) of t = (k0 + j) * dt: both round half to even.
    utime = np.round(chunk["times"][rows] * 1e6).astype(np.int64) + np.int64(start_utime)
    contact = np.zeros(rows.size, dtype=bool)
    if sim.force is not None:
        contact = np.linalg.norm(chunk["force_base"][rows], axis=1) > 0.0
    joint_name = joint_channel or contract.JOINT_STATE
    truth_name = truth_channel or contract.CONTACT_TRUTH
    joint_ch, truth_ch = joint_name.encode("ascii"), truth_name.encode("ascii")
    v2 = joint is not None
    mac_size = 32 if v2 and joint.key is not None else 0
    joint_data = 8 + 8 + 4 + 24 * n + (8 + 8 + 4 + mac_size if v2 else 0)

    def header(prefix, channel, datalen):
        fields = [
            (prefix + "sync", ">u4"),
            (prefix + "number", ">i8"),
            (prefix + "stamp", ">i8"),
            (prefix + "chlen", ">i4"),
            (prefix + "datalen", ">i4"),
            (prefix + "channel", "S%d" % len(channel)),
        ]
        return fields, {prefix + "chlen": len(channel), prefix + "datalen": datalen}

    name = sim.force.link_name.encode("utf-8") if sim.force is not None else b""
    point = [
        ("link_index", ">i4"),
        ("name_length", ">u4"),
        ("name", "S%d" % (len(name) + 1)),
        ("values", ">f8", (11,)),
    ]
    layouts = {}
    for with_contact in (False, True):
        truth_data = 8 + 29 + (8 + len(name) + 1 + 88 if with_contact else 0) + 4
        jf, jc = header("j_", joint_ch, joint_data)
        tf, tc = header("t_", truth_ch, truth_data)
        fields = jf + [("j_fp", "S8"), ("j_utime", ">i8")]
        if v2:
            fields += [("source_id", ">i8"), ("sequence", ">i8")]
        fields += [
            ("num_joints", ">i4"),
            ("q", ">f8", (n,)),
            ("v", ">f8", (n,)),
            ("tau", ">f8", (n,)),
        ]
        if v2:
            fields += [("mac_length", ">i4")] + ([("mac", "S32")] if mac_size else [])
        fields += tf + [
            ("t_fp", "S8"),
            ("t_utime", ">i8"),
            ("method", "i1"),
            ("fit_error", ">f8"),
            ("condition_number", ">f8"),
            ("num_contacts", ">i4"),
        ]
        fields += (point if with_contact else []) + [("num_alternatives", ">i4")]
        layouts[with_contact] = (np.dtype(fields), {**jc, **tc})
    parts = []
    # Runs of samples of one kind, in order.
    cuts = np.concatenate([[0], np.flatnonzero(np.diff(contact.astype(np.int8))) + 1, [rows.size]])
    for a, b in zip(cuts[:-1].tolist(), cuts[1:].tolist()):
        with_contact = bool(contact[a])
        dtype, constants = layouts[with_contact]
        rec = np.zeros(b - a, dtype=dtype)
        for key, value in constants.items():
            rec[key] = value
        at = rows[a:b]
        ids = number + 2 * np.arange(a, b, dtype=np.int64)
        rec["j_sync"] = rec["t_sync"] = logdata.SYNC
        rec["j_number"], rec["t_number"] = ids, ids + 1
        rec["j_stamp"] = rec["t_stamp"] = rec["j_utime"] = rec["t_utime"] = utime[a:b]
        rec["j_channel"], rec["t_channel"] = joint_ch, truth_ch
        rec["num_joints"] = n
        rec["q"], rec["v"], rec["tau"] = (
            chunk["q_meas"][at],
            chunk["v_meas"][at],
            chunk["tau_meas"][at],
        )
        if v2:
            rec["j_fp"] = types.joint_state_v2_t._get_packed_fingerprint()
            rec["source_id"] = joint.source_id
            rec["sequence"] = joint.sequence + 1 + np.arange(a, b, dtype=np.int64)
            rec["mac_length"] = mac_size
            if mac_size:
                _sign_records(rec, joint.key, joint_name)
        else:
            rec["j_fp"] = types.joint_state_t._get_packed_fingerprint()
        rec["t_fp"] = types.contact_estimate_t._get_packed_fingerprint()
        rec["method"] = types.contact_estimate_t.METHOD_GROUND_TRUTH
        if with_contact:
            rec["num_contacts"] = 1
            rec["link_index"] = sim.link_index
            rec["name_length"] = len(name) + 1
            rec["name"] = name
            values = rec["values"]
            values[:, 0:3] = np.asarray(sim.force.point_L, dtype=float)
            values[:, 3:6] = chunk["point_base"][at]
            values[:, 6:9] = chunk["force_base"][at]
            values[:, 9] = 1.0  # probability
            values[:, 10] = 0.0  # spread
        parts.append(rec.tobytes())
    if v2:
        joint.sequence += int(rows.size)
    channels = [joint_name, truth_name] * rows.size
    return b"".join(parts), channels


def _sign_records(rec, key, channel):
    """Fill rec["mac"] of _chunk_events' joint_state_v2_t records:
    contract.joint_state_mac of each message's bytes before mac_length, one
    record at a time."""
    from contact_tools import contract

    dtype = rec.dtype
    start = dtype.fields["j_fp"][1]
    end = dtype.fields["mac_length"][1]
    size = dtype.itemsize
    raw = rec.tobytes()
    mac = rec["mac"]
    for i in range(rec.size):
        base = i * size
        mac[i] = contract.joint_state_mac(key, channel, raw[base + start : base + end])


def _encode_sample(sim, sample, utime, encode_joint=None, generated=False):
    """(joint state bytes, contact_estimate_t bytes) of one sample.

    encode_joint: callable(utime, q, v, tau) -> bytes (default
    joint_state_t). The messages are packed by one struct.pack each
    (contract.pack_joint_state, pack_ground_truth); generated: through the
    generated LCM classes instead (contract.encode_joint_state,
    encode_ground_truth of make_contact_point), the reference for the same
    bytes."""
    from contact_tools import contract

    if encode_joint is None:
        encode_joint = contract.encode_joint_state if generated else contract.pack_joint_state
    joint = encode_joint(utime, sample.q, sample.v, sample.tau_meas)
    if sample.truth_contacts is not None:
        return joint, _encode_mujoco_truth(sample, utime)
    contact = None
    if sim.force is not None and np.linalg.norm(sample.force_base) > 0.0:
        contact = (
            sim.link_index,
            sim.force.link_name,
            sim.force.point_L,
            sample.point_base,
            sample.force_base,
        )
    if generated:
        contacts = [] if contact is None else [contract.make_contact_point(*contact)]
        return joint, contract.encode_ground_truth(utime, contacts)
    return joint, contract.pack_ground_truth(utime, contact)


def _encode_mujoco_truth(sample, utime):
    """CONTACT_TRUTH of the MuJoCo engine: one contact per touched link (the
    resultant at the centre of pressure on the STL surface, spread = the
    contact points' RMS distance from it) and MuJoCo's individual contacts
    as the alternatives."""
    from contact_tools import contract

    def point(c, spread=0.0):
        return contract.make_contact_point(
            c["link_index"],
            c["link_name"],
            c["point_link"],
            c["point_base"],
            c["force_base"],
            spread=spread,
        )

    contacts = [point(c, c["spread"]) for c in sample.truth_contacts]
    raw = [point(c) for c in sample.raw_contacts]
    return contract.encode_ground_truth(utime, contacts, alternatives=raw)


def random_source_id():
    """A random non-zero int64 (a publisher identity for one run)."""
    while True:
        value = int.from_bytes(os.urandom(8), "big", signed=True)
        if value != 0:
            return value


class JointStateV2Encoder:
    """callable(utime, q, v, tau) -> joint_state_v2_t bytes of one source:
    sequence 1, 2, 3, ... per call; MAC with key (bytes) on channel."""

    def __init__(self, source_id, key=None, channel=None):
        from contact_tools import contract

        self.source_id = int(source_id)
        if self.source_id == 0:
            raise ValueError("source id must be non-zero")
        self.key = key
        self.channel = channel or contract.JOINT_STATE
        self.sequence = 0

    def __call__(self, utime, q, v, tau):
        from contact_tools import contract

        self.sequence += 1
        return contract.encode_joint_state_v2(
            utime, q, v, tau, self.source_id, self.sequence, key=self.key, channel=self.channel
        )


class LcmPublisher:
    """Publishes events on an LCM URL (the utime argument is unused)."""

    def __init__(self, url):
        import lcm

        self.url = url
        self._lcm = lcm.LCM(url)

    def publish(self, channel, utime, data):
        del utime
        self._lcm.publish(channel, data)

    def close(self):
        self._lcm = None


def parse_args(argv=None):
    from contact_tools import contract

    parser = argparse.ArgumentParser(
        prog="contact-sim",
        description="Simulate the robot of a scenario under a scripted "
        "contact force and write its joint states and the "
        "ground truth as LCM messages (log file or live).",
    )
    parser.add_argument("scenario", help="scenario YAML file (config/scenarios/*.yaml)")
    out = parser.add_mutually_exclusive_group(required=True)
    out.add_argument(
        "-o", "--output", metavar="FILE.lcmlog", help="write an LCM log file (overwritten)"
    )
    out.add_argument(
        "--live", action="store_true", help="publish in real time at the sample rate instead"
    )
    parser.add_argument(
        "--lcm-url",
        default=contract.DEFAULT_LCM_URL,
        help="LCM URL for --live (default %(default)s)",
    )
    parser.add_argument(
        "--joint-channel",
        default=contract.JOINT_STATE,
        help="channel of the joint states (default %(default)s)",
    )
    joint = parser.add_mutually_exclusive_group()
    joint.add_argument(
        "--legacy-joint-state",
        action="store_true",
        help="publish joint_state_t instead of joint_state_v2_t",
    )
    joint.add_argument(
        "--source-id",
        type=int,
        metavar="ID",
        help="joint_state_v2_t source id, a non-zero int64 (default: random per run)",
    )
    parser.add_argument(
        "--auth-key",
        metavar="FILE",
        help="key file (mode 600) for the joint_state_v2_t HMAC-SHA256 (default: no MAC)",
    )
    parser.add_argument(
        "--truth-channel",
        default=contract.CONTACT_TRUTH,
        help="channel of the ground truth contact_estimate_t (default %(default)s)",
    )
    parser.add_argument(
        "--duration", type=float, metavar="S", help="simulated time, s (default: the scenario's)"
    )
    parser.add_argument("--seed", type=int, help="noise seed (default: the scenario's)")
    parser.add_argument(
        "--start-utime",
        type=int,
        default=0,
        metavar="US",
        help="utime of the first sample, us (default 0)",
    )
    parser.add_argument(
        "--no-noise",
        action="store_true",
        help="turn off torque/velocity noise and position quantisation",
    )
    parser.add_argument(
        "--python-plant",
        action="store_true",
        help="integrate with the Python plant (the reference path, about 3x slower) "
        "instead of its C++ twin (contact_tools/fastplant.py)",
    )
    parser.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="no progress on stderr (the final one-line summary is still printed)",
    )
    args = parser.parse_args(argv)
    if args.start_utime < 0:
        parser.error("--start-utime must be >= 0")
    if args.source_id is not None and not (
        args.source_id != 0 and -(2**63) <= args.source_id < 2**63
    ):
        parser.error("--source-id must be a non-zero int64")
    if args.auth_key and args.legacy_joint_state:
        parser.error("--auth-key needs joint_state_v2_t (not --legacy-joint-state)")
    return args


#: contact-sim writes a log in chunks (_chunk_events) where it can; False:
#: a sample at a time (_encode_sample), the reference the tests hold it to.
BULK_LOG = True


def main(argv=None):
    """Entry point of contact-sim; returns the exit status."""
    args = parse_args(argv)
    from contact_tools import contract, logdata

    def say(text, always=False):
        if always or not args.quiet:
            print(f"contact-sim: {text}", file=sys.stderr, flush=True)

    try:
        sim = build_simulation(
            args.scenario,
            duration=args.duration,
            seed=args.seed,
            noise=not args.no_noise,
            reference=args.python_plant,
        )
        contract.lcm_types()
        if args.legacy_joint_state:
            encode_joint = None
        else:
            key = contract.read_key_file(args.auth_key) if args.auth_key else None
            encode_joint = JointStateV2Encoder(
                args.source_id if args.source_id is not None else random_source_id(),
                key=key,
                channel=args.joint_channel,
            )
    except (ScenarioError, ValueError, OSError, ImportError) as exc:
        print(f"contact-sim: error: {exc}", file=sys.stderr)
        return 2
    sc = sim.scenario
    say(
        f"{sc.name}: {sc.duration:g} s, {sim.num_samples} samples at "
        f"{1.0 / sim.dt:g} Hz, RK4 step {sim.h * 1e3:g} ms, seed {sc.seed}"
    )
    if sim.force is not None and sim.force.projection_distance > 0.0:
        p = sim.force.point_L
        moved = sim.force.projection_distance * 1e3
        say(
            f"contact point projected {moved:.2f} mm onto "
            f"{sim.force.link_name}: ({p[0]:.5f}, {p[1]:.5f}, {p[2]:.5f}) m"
        )

    try:
        sink = LcmPublisher(args.lcm_url) if args.live else logdata.LogWriter(args.output)
    except (OSError, ValueError, RuntimeError) as exc:
        print(f"contact-sim: error: {exc}", file=sys.stderr)
        return 2
    kept = []
    late = 0
    wall0 = time.perf_counter()
    next_report = 1.0
    failed = False

    def progress(t):
        say(f"{t:.1f} / {sc.duration:g} s simulated ({time.perf_counter() - wall0:.1f} s wall)")

    # To a file with the C++ plant: the same events a chunk at a time
    # (_chunk_events), without a Sample per sample.
    bulk = BULK_LOG and not args.live and getattr(sim, "fast_plant", None) is not None
    try:
        for chunk in sim.sample_chunks() if bulk else ():
            data, channels = _chunk_events(
                sim,
                chunk,
                np.ones(len(chunk["times"]), dtype=bool),
                sink.next_number,
                joint=encode_joint,
                joint_channel=args.joint_channel,
                truth_channel=args.truth_channel,
                start_utime=args.start_utime,
            )
            sink.write_encoded(data, channels)
            kept.append(chunk)
            t_last = float(chunk["times"][-1])
            if t_last >= next_report:
                progress(t_last)
                next_report = math.floor(t_last) + 1.0
        for sample in () if bulk else sim.samples():
            utime = args.start_utime + int(round(sample.t * 1e6))
            joint, truth = _encode_sample(sim, sample, utime, encode_joint)
            if args.live:
                # Absolute deadlines from one start time: no drift.
                wait = wall0 + sample.t - time.perf_counter()
                if wait > 0.0:
                    time.sleep(wait)
                elif wait < -sim.dt:
                    late += 1
            sink.publish(args.joint_channel, utime, joint)
            sink.publish(args.truth_channel, utime, truth)
            kept.append(sample)
            if sample.t >= next_report:
                progress(sample.t)
                next_report += 1.0
    except KeyboardInterrupt:
        say("interrupted")
    except logdata.LogWriteError as exc:
        print(f"contact-sim: error: {exc}", file=sys.stderr)
        failed = True
    finally:
        try:
            sink.close()
        except logdata.LogWriteError as exc:
            print(f"contact-sim: error: {exc}", file=sys.stderr)
            failed = True
    if failed:
        return 1
    result = collect_chunks(sim, kept) if bulk else collect(sim, kept)
    wall = time.perf_counter() - wall0
    where = args.lcm_url if args.live else args.output
    if late:
        say(f"{late} samples published more than one period late")
    say(f"{result.summary()}; {wall:.1f} s wall; -> {where}", always=True)
    if hasattr(sim, "surface_report"):
        rep = sim.surface_report()
        say(
            f"MuJoCo contact points from the STL surface ({rep['geometry']} pieces): "
            f"{rep['contacts']} contacts, max {rep['max_mm']:.3f} mm, p99 {rep['p99_mm']:.3f} mm, "
            f"{rep['over']} beyond {1e3 * 0.5e-3:g} mm",
            always=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
