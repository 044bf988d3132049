"""Simulation scenarios: strict YAML loading and the reference trajectories.

A scenario file (config/scenarios/*.yaml) names the robot model, the
trajectory the controller tracks, the controller gains, the integration and
measurement settings, optional plant/model mismatch, an optional scripted
contact force and the evaluation targets of the run (`targets:`, method ->
metric -> bound, see contact_tools.evaluate). Every key is documented in
the shipped scenario files (the geared plant's and the mismatch's in
geared_contact_free.yaml). Unknown keys and out-of-range values are errors
that name the key.

Old keys, kept as aliases only because callers still write them:
plant.inertia_scale multiplies plant.mismatch.scale, and
measurement.torque_offset_joint / torque_offset add that joint's bias to
measurement.torque_bias. The shipped scenarios use the new keys.
"""

import dataclasses
import math
import pathlib

import numpy as np
import yaml

#: The paper's start configuration (eq. 13) in URDF convention, rad.
PAPER_Q0 = (0.0, 0.0, 0.0, math.pi / 2.0, 0.0, 0.0, math.pi / 4.0)
#: The paper's trajectory amplitude, rad, and angular frequency, rad/s.
PAPER_AMPLITUDE = 0.1
PAPER_OMEGA = 1.0
#: The paper's trajectory length, s.
PAPER_DURATION = 12.6

#: A joint parameter: one value for every joint, or one per joint.
JointValue = float | tuple[float, ...]


class ScenarioError(ValueError):
    """A scenario file that is malformed; the message names the key."""


@dataclasses.dataclass(frozen=True)
class TrajectoryConfig:
    """q(t) = q0 + amplitude * (1 - cos(omega t)), per joint, or a Fourier series.

    kind is "paper" (eq. 13), "hold" (amplitude 0), "cosine" (from YAML) or
    "fourier" (the coefficients file of contact-excite, `file`, played from
    t = 0 and repeated with its period).
    """

    kind: str = "paper"
    q0: JointValue = PAPER_Q0  # rad
    amplitude: JointValue = PAPER_AMPLITUDE  # rad
    omega: JointValue = PAPER_OMEGA  # rad/s
    file: pathlib.Path | None = None  # fourier: contact-excite's YAML, resolved


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Joint-space computed torque: RNEA(q, v, qdd_d + kp e + kd e_dot)."""

    kp: JointValue = 4000.0  # 1/s^2 (omega_n = 63.2 rad/s = 10.1 Hz)
    kd: JointValue = 126.5  # 1/s (critically damped: 2 sqrt(kp))
    feedback: str = "measured"  # "measured" (quantised q, noisy v) or "true"


@dataclasses.dataclass(frozen=True)
class IntegrationConfig:
    """Fixed-step RK4; the step is shortened to divide the sample period."""

    substep: float = 0.25e-3  # s, upper bound of the RK4 step


@dataclasses.dataclass(frozen=True)
class MeasurementConfig:
    """What the simulated sensors report at every sample."""

    sample_period: float = 1e-3  # s
    torque_noise_std: float = 0.1  # N m, Gaussian, on tau_m
    velocity_noise_std: float = 1e-3  # rad/s, Gaussian, on qdot
    position_quantum: float = 1e-5  # rad, q rounded to it; 0 = off
    torque_bias: JointValue = 0.0  # N m, torque-sensor offset at t = 0
    torque_bias_drift: JointValue = 0.0  # N m per minute, linear drift of it
    #: s, the torque sensors' clock at the run's t = 0: the offset at t is
    #: torque_bias + torque_bias_drift * (sensor_clock_start + t), so a run
    #: can continue the sensor time line of an earlier one (a rest log, the
    #: excitation) instead of starting its drift again.
    sensor_clock_start: float = 0.0
    #: (1-based joint, N m) from the old keys torque_offset_joint /
    #: torque_offset, added to torque_bias; (0, 0.0) = none.
    old_torque_offset: tuple[int, float] = (0, 0.0)
    #: A seeded random draw added to torque_bias / torque_bias_drift
    #: (measurement.torque_bias_random): per joint U(-bias, bias) N m and
    #: U(-drift, drift) N m per minute from numpy's default_rng(seed).
    bias_random: "BiasRandomConfig" = None


@dataclasses.dataclass(frozen=True)
class BiasRandomConfig:
    """measurement.torque_bias_random: seed and bounds of the offset draw."""

    seed: int = 0
    bias: float = 0.0  # N m, |offset at t = 0| <= bias
    drift: float = 0.0  # N m per minute, |drift| <= drift

    def draw(self, n):
        """(bias (n,) N m, drift (n,) N m per minute): the first n draws of
        the stream are the biases, the next n the drifts, so the same seed
        gives the same arm for any bounds."""
        rng = np.random.default_rng(self.seed)
        u = rng.uniform(-1.0, 1.0, 2 * n)
        return self.bias * u[:n], self.drift * u[n:]


@dataclasses.dataclass(frozen=True)
class LinkMismatch:
    """Explicit changes to one body of the plant (the joint's whole body).

    mass: factor; com: shift of the centre of mass, m, body frame;
    inertia: (ixx, iyy, izz, ixy, ixz, iyz), kg m^2 about the (shifted)
    centre of mass, replacing the body's, or None.
    """

    link: str
    mass: float = 1.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, ...] | None = None


@dataclasses.dataclass(frozen=True)
class MismatchConfig:
    """The plant's bodies differ from the nominal model ("an arm like it").

    Applied in this order to every body: the factor `scale` on mass and
    inertia; the explicit `links` entries; a random draw from `seed` with
    the relative bounds mass and inertia (principal moments, each uniform
    in +-bound), com (m, uniform per axis) and rotation_deg (principal axes
    turned by a uniform angle in +-bound about a uniform random axis).
    """

    scale: float = 1.0
    links: tuple[LinkMismatch, ...] = ()
    seed: int = 0
    mass: float = 0.0
    com: float = 0.0  # m
    inertia: float = 0.0
    rotation_deg: float = 0.0  # deg

    @property
    def random(self):
        """True if a random draw is configured."""
        return any(b > 0.0 for b in (self.mass, self.com, self.inertia, self.rotation_deg))


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    """The simulated plant and its differences from the nominal model.

    model "ideal": rigid links under a computed-torque controller, the
    measured torque is the commanded one. model "geared": reflected rotor
    inertia, a stiff motor-side joint PD with inverse-dynamics feed-forward
    and link-side torque sensors (or, torque_source "motor_current", the
    motor torque as measurement). Friction is the plant's only (ideal) or the
    motor side's (geared).
    """

    model: str = "geared"  # "geared" (the default) or "ideal"
    torque_source: str = "link_sensor"  # geared: "link_sensor" or "motor_current"
    rotor_inertia: JointValue = 0.2  # kg m^2, geared: reflected rotor inertia B
    joint_stiffness: JointValue = 4000.0  # N m/rad, geared: motor-side PD
    viscous_friction: JointValue = 0.0  # N m s/rad
    coulomb_friction: JointValue = 0.0  # N m
    coulomb_smoothing: float = 0.05  # rad/s, tanh(v / this) for sign(v)
    mismatch: MismatchConfig = MismatchConfig()


@dataclasses.dataclass(frozen=True)
class ForceConfig:
    """A scripted pure force at a point of one link.

    The magnitude ramps linearly from 0 at `onset` to `magnitude` at
    onset + ramp, stays there, and ramps back to 0 between end - ramp and end.
    """

    link: str
    point: tuple[float, float, float]  # m, link frame
    magnitude: float  # N
    onset: float  # s
    ramp: float  # s
    end: float  # s
    project_to_surface: bool = False
    direction: str = "normal_tilt"  # "normal_tilt", "base" or "link"
    vector: tuple[float, float, float] | None = None  # for base / link
    tilt_deg: float = 0.0  # deg, for normal_tilt


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A loaded scenario, with paths resolved."""

    name: str
    path: pathlib.Path | None
    description: str
    urdf: pathlib.Path
    duration: float  # s
    seed: int
    trajectory: TrajectoryConfig
    controller: ControllerConfig
    integration: IntegrationConfig
    measurement: MeasurementConfig
    plant: PlantConfig
    force: ForceConfig | None
    #: method -> metric -> bound (contact_tools.evaluate), {} for none.
    targets: dict = dataclasses.field(default_factory=dict)
    #: "pinocchio" (ideal scripted force) or "mujoco" (a probe touches the
    #: arm: contact_tools.plant_mujoco).
    engine: str = "pinocchio"
    #: engine mujoco: (MujocoConfig, ProbeConfig, pushes) of plant_mujoco.
    mujoco: tuple | None = None


class CosineTrajectory:
    """q_d(t) = q0 + a (1 - cos(w t)) per joint, with its derivatives.

    Starts at rest: q_d(0) = q0, qdot_d(0) = 0.
    """

    def __init__(self, q0, amplitude, omega):
        self.q0 = np.array(q0, dtype=float)
        n = self.q0.size
        self.amplitude = _broadcast(amplitude, n, "trajectory.amplitude")
        self.omega = _broadcast(omega, n, "trajectory.omega")

    def evaluate(self, t):
        """(q_d, qdot_d, qddot_d), each of size n, rad, rad/s, rad/s^2."""
        wt = self.omega * t
        a = self.amplitude
        return (
            self.q0 + a * (1.0 - np.cos(wt)),
            a * self.omega * np.sin(wt),
            a * self.omega**2 * np.cos(wt),
        )

    def position(self, t):
        """q_d at the times t (shape (k,)): (k, n), rad."""
        t = np.asarray(t, dtype=float)[..., None]
        return self.q0 + self.amplitude * (1.0 - np.cos(self.omega * t))

    def evaluate_many(self, t):
        """evaluate at the times t (shape (k,)): three (k, n) arrays."""
        wt = self.omega * np.asarray(t, dtype=float)[:, None]
        a = self.amplitude
        return (
            self.q0 + a * (1.0 - np.cos(wt)),
            a * self.omega * np.sin(wt),
            a * self.omega**2 * np.cos(wt),
        )


class FourierPlayback:
    """A contact-excite Fourier series (excite.FourierTrajectory) with the
    evaluate / position interface of CosineTrajectory; periodic in t."""

    def __init__(self, series):
        self.series = series
        self.q0 = np.asarray(series.q0, dtype=float)

    def evaluate(self, t):
        """(q_d, qdot_d, qddot_d), each of size n, rad, rad/s, rad/s^2."""
        q, qd, qdd = self.series.evaluate(np.array([float(t)]))
        return q[0], qd[0], qdd[0]

    def position(self, t):
        """q_d at the times t (shape (k,)): (k, n), rad."""
        t = np.asarray(t, dtype=float)
        return self.series.evaluate(t.reshape(-1))[0].reshape(t.shape + (-1,))

    def evaluate_many(self, t):
        """evaluate at the times t (shape (k,)): three (k, n) arrays."""
        return self.series.evaluate(np.asarray(t, dtype=float).reshape(-1))


def load_fourier(path, nq=None):
    """The excite.FourierTrajectory of a contact-excite YAML file; errors
    name the file and the key."""
    from contact_tools import excite

    path = pathlib.Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f"trajectory.file: {path}: {exc}") from None
    try:
        series = excite.FourierTrajectory.from_dict(data)
    except (KeyError, TypeError, ValueError) as exc:
        raise ScenarioError(
            f"trajectory.file: {path}: not a contact-excite coefficients file ({exc!r})"
        ) from None
    if not (series.period > 0.0 and math.isfinite(series.period)):
        raise ScenarioError(f"trajectory.file: {path}: period must be > 0")
    arrays = (series.a, series.b, series.q_offset, series.q0)
    if not all(np.all(np.isfinite(x)) for x in arrays) or series.a.shape != series.b.shape:
        raise ScenarioError(f"trajectory.file: {path}: a, b, q_offset, q0 must be finite, a ~ b")
    if nq is not None and series.a.shape[0] != nq:
        raise ScenarioError(
            f"trajectory.file: {path}: {series.a.shape[0]} joints, the model has {nq}"
        )
    return series


def build_trajectory(config, nq):
    """The trajectory (CosineTrajectory, FourierPlayback) of a
    TrajectoryConfig for nq joints."""
    if config.kind == "fourier":
        return FourierPlayback(load_fourier(config.file, nq))
    q0 = _broadcast(config.q0, nq, "trajectory.q0")
    if config.kind == "hold":
        return CosineTrajectory(q0, 0.0, 0.0)
    return CosineTrajectory(q0, config.amplitude, config.omega)


def joint_vector(value, n, key):
    """A JointValue as an array of size n; the error names `key`."""
    return _broadcast(value, n, key)


def _broadcast(value, n, key):
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ScenarioError(f"{key}: expected one value or {n}, got {arr.size}")
    return arr


# --------------------------------------------------------------------------
# Strict YAML loading.


class _Section:
    """One mapping of the YAML file; every key read is ticked off."""

    def __init__(self, data, name):
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ScenarioError(f"{name or 'scenario'}: expected a mapping")
        self._data = data
        self._name = name
        self._used = set()

    def key(self, key):
        return f"{self._name}.{key}" if self._name else key

    def has(self, key):
        return key in self._data

    def raw(self, key, default=None):
        self._used.add(key)
        return self._data.get(key, default)

    def section(self, key):
        return _Section(self.raw(key), self.key(key))

    def number(self, key, default, low=None, high=None, low_open=False):
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{self.key(key)}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"{self.key(key)}: must be finite")
        if low is not None and (value < low or (low_open and value == low)):
            bound = ">" if low_open else ">="
            raise ScenarioError(f"{self.key(key)}: must be {bound} {low}, got {value}")
        if high is not None and value > high:
            raise ScenarioError(f"{self.key(key)}: must be <= {high}, got {value}")
        return value

    def integer(self, key, default, low=None):
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{self.key(key)}: expected an integer, got {value!r}")
        if low is not None and value < low:
            raise ScenarioError(f"{self.key(key)}: must be >= {low}")
        return value

    def boolean(self, key, default):
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise ScenarioError(f"{self.key(key)}: expected true or false")
        return value

    def string(self, key, default, choices=None):
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise ScenarioError(f"{self.key(key)}: expected a string")
        if choices is not None and value not in choices:
            raise ScenarioError(f"{self.key(key)}: {value!r} is not one of {', '.join(choices)}")
        return value

    def joint_value(self, key, default, low=None):
        """A number or a list of numbers, returned as float or tuple."""
        value = self.raw(key, default)
        values = value if isinstance(value, (list, tuple)) else [value]
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(
                    f"{self.key(key)}: expected a number or a list of numbers, got {value!r}"
                )
            if low is not None and v < low:
                raise ScenarioError(f"{self.key(key)}: values must be >= {low}")
        if isinstance(value, (list, tuple)):
            if not value:
                raise ScenarioError(f"{self.key(key)}: empty list")
            return tuple(float(v) for v in value)
        return float(value)

    def vector3(self, key, default=None):
        value = self.raw(key, default)
        if value is None:
            return None
        if (
            not isinstance(value, (list, tuple))
            or len(value) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
        ):
            raise ScenarioError(f"{self.key(key)}: expected [x, y, z]")
        return tuple(float(v) for v in value)

    def finish(self):
        unknown = sorted(set(self._data) - self._used, key=str)
        if unknown:
            names = ", ".join(self.key(str(k)) for k in unknown)
            raise ScenarioError(f"unknown key(s): {names}")


def load_scenario(path):
    """Load and validate a scenario YAML file; paths relative to the file."""
    path = pathlib.Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from exc
    try:
        return scenario_from_dict(data, base_dir=path.parent, name=path.stem, path=path)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def scenario_from_dict(data, base_dir, name="scenario", path=None):
    """Build a Scenario from a parsed YAML mapping (see load_scenario)."""
    top = _Section(data, "")
    description = top.string("description", "")

    model = top.section("model")
    urdf_text = model.string("urdf", None) if model.has("urdf") else None
    if urdf_text is None:
        raise ScenarioError("model.urdf: required")
    urdf = (pathlib.Path(base_dir) / urdf_text).resolve()
    model.finish()

    traj = top.section("trajectory")
    kind = traj.string("type", "paper", ("paper", "hold", "cosine", "fourier"))
    if kind == "paper":
        trajectory = TrajectoryConfig()
    elif kind == "fourier":
        if not traj.has("file"):
            raise ScenarioError("trajectory.file: required for type fourier")
        file = (pathlib.Path(base_dir) / traj.string("file", None)).resolve()
        load_fourier(file)  # checked now: the error names the scenario file
        trajectory = TrajectoryConfig(kind="fourier", q0=(), amplitude=0.0, omega=0.0, file=file)
    elif kind == "hold":
        trajectory = TrajectoryConfig(
            kind="hold", q0=traj.joint_value("q0", PAPER_Q0), amplitude=0.0, omega=0.0
        )
    else:
        trajectory = TrajectoryConfig(
            kind="cosine",
            q0=traj.joint_value("q0", PAPER_Q0),
            amplitude=traj.joint_value("amplitude", PAPER_AMPLITUDE),
            omega=traj.joint_value("omega", PAPER_OMEGA),
        )
    traj.finish()

    duration = top.number("duration", PAPER_DURATION, low=0.0, low_open=True)
    seed = top.integer("seed", 0, low=0)

    ctl = top.section("controller")
    controller = ControllerConfig(
        kp=ctl.joint_value("kp", ControllerConfig.kp, low=0.0),
        kd=ctl.joint_value("kd", ControllerConfig.kd, low=0.0),
        feedback=ctl.string("feedback", "measured", ("measured", "true")),
    )
    ctl.finish()

    integ = top.section("integration")
    integration = IntegrationConfig(
        substep=integ.number("substep", 0.25e-3, low=0.0, low_open=True, high=0.1)
    )
    integ.finish()

    meas = top.section("measurement")
    measurement = MeasurementConfig(
        sample_period=meas.number("sample_period", 1e-3, low=0.0, low_open=True, high=1.0),
        torque_noise_std=meas.number("torque_noise_std", 0.1, low=0.0),
        velocity_noise_std=meas.number("velocity_noise_std", 1e-3, low=0.0),
        position_quantum=meas.number("position_quantum", 1e-5, low=0.0, high=0.1),
        torque_bias=meas.joint_value("torque_bias", 0.0),
        torque_bias_drift=meas.joint_value("torque_bias_drift", 0.0),
        sensor_clock_start=meas.number("sensor_clock_start", 0.0, low=0.0),
        old_torque_offset=_old_torque_offset(meas),
        bias_random=_bias_random(meas),
    )
    meas.finish()
    if measurement.sample_period > duration:
        raise ScenarioError("measurement.sample_period: longer than duration")

    plant = _plant_from_section(top.section("plant"))

    force = None
    if top.raw("force") is not None:
        force = _force_from_section(top.section("force"))
    engine = top.string("engine", "pinocchio", ("pinocchio", "mujoco"))
    mujoco = None
    if engine == "mujoco":
        from contact_tools import plant_mujoco

        mujoco = plant_mujoco.parse_sections(top)
    else:
        for key in ("mujoco", "probe", "pushes"):
            if top.has(key):
                raise ScenarioError(f"{key}: only with engine: mujoco")
    from contact_tools import evaluate

    try:
        targets = evaluate.check_targets(top.raw("targets"))
    except evaluate.TargetsError as exc:
        raise ScenarioError(str(exc)) from None
    top.finish()

    return Scenario(
        name=name,
        path=path,
        description=description,
        urdf=urdf,
        duration=duration,
        seed=seed,
        trajectory=trajectory,
        controller=controller,
        integration=integration,
        measurement=measurement,
        plant=plant,
        force=force,
        targets=targets,
        engine=engine,
        mujoco=mujoco,
    )


def _bias_random(meas):
    """measurement.torque_bias_random (seed, bias N m in [0, 5], drift N m
    per minute in [0, 5]) or None."""
    if meas.raw("torque_bias_random") is None:
        return None
    sec = meas.section("torque_bias_random")
    cfg = BiasRandomConfig(
        seed=sec.integer("seed", 0, low=0),
        bias=sec.number("bias", 0.0, low=0.0, high=5.0),
        drift=sec.number("drift", 0.0, low=0.0, high=5.0),
    )
    sec.finish()
    return cfg


def _old_torque_offset(meas):
    """The old keys measurement.torque_offset_joint / torque_offset (one
    joint's bias), an alias kept for callers that still write them: the
    bias adds to that joint's torque_bias. (joint, N m); joint 0 = none."""
    joint = meas.integer("torque_offset_joint", 0, low=0)
    offset = meas.number("torque_offset", 0.0)
    return (joint, offset) if joint else (0, 0.0)


def _plant_from_section(pl):
    model = pl.string("model", "geared", ("ideal", "geared"))
    geared = model == "geared"
    for key in ("torque_source", "rotor_inertia", "joint_stiffness"):
        if pl.has(key) and not geared:
            raise ScenarioError(f"{pl.key(key)}: only with plant.model: geared")
    mis = pl.section("mismatch")
    links = []
    raw_links = mis.raw("links", None) or {}
    if not isinstance(raw_links, dict):
        raise ScenarioError(f"{mis.key('links')}: expected a mapping link -> changes")
    for link, entry in raw_links.items():
        sec = _Section(entry, f"{mis.key('links')}.{link}")
        inertia = sec.raw("inertia", None)
        if inertia is not None:
            if (
                not isinstance(inertia, (list, tuple))
                or len(inertia) != 6
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in inertia)
            ):
                raise ScenarioError(
                    f"{sec.key('inertia')}: expected [ixx, iyy, izz, ixy, ixz, iyz]"
                )
            inertia = tuple(float(v) for v in inertia)
        links.append(
            LinkMismatch(
                link=str(link),
                mass=sec.number("mass", 1.0, low=0.0, low_open=True, high=10.0),
                com=sec.vector3("com", (0.0, 0.0, 0.0)),
                inertia=inertia,
            )
        )
        sec.finish()
    scale = mis.number("scale", 1.0, low=0.0, low_open=True, high=10.0)
    # Old key, an alias: its factor multiplies plant.mismatch.scale.
    scale *= pl.number("inertia_scale", 1.0, low=0.0, low_open=True, high=10.0)
    mismatch = MismatchConfig(
        scale=scale,
        links=tuple(links),
        seed=mis.integer("seed", 0, low=0),
        mass=mis.number("mass", 0.0, low=0.0, high=0.5),
        com=mis.number("com", 0.0, low=0.0, high=0.05),
        inertia=mis.number("inertia", 0.0, low=0.0, high=0.5),
        rotation_deg=mis.number("rotation_deg", 0.0, low=0.0, high=45.0),
    )
    mis.finish()
    plant = PlantConfig(
        model=model,
        torque_source=pl.string("torque_source", "link_sensor", ("link_sensor", "motor_current")),
        rotor_inertia=pl.joint_value("rotor_inertia", PlantConfig.rotor_inertia, low=0.0),
        joint_stiffness=pl.joint_value("joint_stiffness", PlantConfig.joint_stiffness, low=0.0),
        viscous_friction=pl.joint_value("viscous_friction", 0.0, low=0.0),
        coulomb_friction=pl.joint_value("coulomb_friction", 0.0, low=0.0),
        coulomb_smoothing=pl.number("coulomb_smoothing", 0.05, low=0.0, low_open=True),
        mismatch=mismatch,
    )
    pl.finish()
    return plant


def force_direction(d, kinds=("normal_tilt", "base", "link")):
    """A force's direction section (`type` in kinds, `tilt_deg` or `vector`);
    finished. Returns (type, tilt_deg, vector or None)."""
    kind = d.string("type", "normal_tilt", kinds)
    vector = None
    tilt_deg = 0.0
    if kind == "normal_tilt":
        tilt_deg = d.number("tilt_deg", 0.0, low=-89.0, high=89.0)
    else:
        if not d.has("vector"):
            raise ScenarioError(f"{d.key('vector')}: required for {kind}")
        vector = d.vector3("vector")
        if np.linalg.norm(vector) < 1e-9:
            raise ScenarioError(f"{d.key('vector')}: zero vector")
    d.finish()
    return kind, tilt_deg, vector


def _force_from_section(sec):
    for key in ("link", "point", "magnitude", "onset", "ramp", "end"):
        if not sec.has(key):
            raise ScenarioError(f"{sec.key(key)}: required")
    link = sec.string("link", None)
    point = sec.vector3("point")
    magnitude = sec.number("magnitude", None, low=0.0)
    onset = sec.number("onset", None, low=0.0)
    ramp = sec.number("ramp", None, low=0.0)
    end = sec.number("end", None, low=0.0)
    if end < onset + 2.0 * ramp:
        raise ScenarioError(f"{sec.key('end')}: must be >= onset + 2 ramp")
    project = sec.boolean("project_to_surface", False)

    kind, tilt_deg, vector = force_direction(sec.section("direction"))
    sec.finish()
    return ForceConfig(
        link=link,
        point=point,
        magnitude=magnitude,
        onset=onset,
        ramp=ramp,
        end=end,
        project_to_surface=project,
        direction=kind,
        vector=vector,
        tilt_deg=tilt_deg,
    )


def with_overrides(scenario, duration=None, seed=None, noise=True):
    """A copy of the scenario with the command-line overrides applied.

    noise=False turns off the torque and velocity noise and the position
    quantisation (the torque bias, its drift and the plant mismatch stay).
    """
    changes = {}
    if duration is not None:
        if not duration > 0.0:
            raise ScenarioError("duration: must be > 0")
        changes["duration"] = float(duration)
    if seed is not None:
        changes["seed"] = int(seed)
    if not noise:
        changes["measurement"] = dataclasses.replace(
            scenario.measurement, torque_noise_std=0.0, velocity_noise_std=0.0, position_quantum=0.0
        )
    return dataclasses.replace(scenario, **changes)
