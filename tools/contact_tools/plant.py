"""The simulated plant and its controller: rigid-body dynamics with Pinocchio.

The plant integrates (M(q) + B) qdd + h(q, v) = tau - tau_fric(v) + J_c^T f
with Pinocchio's forward dynamics (ABA with an external force on one joint;
B = model.armature, the reflected rotor inertia, zero on the ideal plant)
and a fixed-step RK4. Two controllers, both on the nominal model:

- ideal plant: a joint-space computed-torque PD law (gains on accelerations);
- geared plant: a motor-side joint PD in N m/rad, critically damped on the
  nominal M(q0) + B, with inverse-dynamics feed-forward (the LWR4+'s
  position control, without its joint elasticity).

The torque is held constant over one sample period (a digital controller
with zero-order hold), so the commanded torque of a sample is exactly the
motor torque the plant felt over that period.
"""

import numpy as np
import pinocchio as pin

from contact_tools.scenario import joint_vector


def load_model(urdf_path):
    """The nominal Pinocchio model of a URDF (revolute/prismatic joints)."""
    model = pin.buildModelFromUrdf(str(urdf_path))
    if model.nq != model.nv:
        raise ValueError(f"{urdf_path}: nq != nv; only 1-dof joints are supported")
    return model


def inertia_is_physical(mass, inertia_com, tol=1e-12):
    """True if a body (mass kg, 3x3 inertia about its COM, kg m^2) exists:
    mass > 0, the tensor symmetric and positive definite, and its principal
    moments obey the triangle inequalities (each <= the sum of the others)."""
    inertia_com = np.asarray(inertia_com, dtype=float)
    if not mass > 0.0 or not np.allclose(inertia_com, inertia_com.T, rtol=0, atol=tol):
        return False
    lam = np.linalg.eigvalsh(inertia_com)
    if lam[0] <= 0.0:
        return False
    return bool(lam[2] <= lam[0] + lam[1] + tol * lam[2])


def _rotation(axis, angle):
    return pin.exp3(np.asarray(axis, dtype=float) * angle)


def mismatched_model(model, mismatch):
    """A copy of `model` with the bodies of a scenario.MismatchConfig.

    Returns (plant model, draws): draws has one dict per joint body (index
    1..n) with the random draw's mass_factor, com_shift (3,) m,
    moment_factors (3,) (on the principal moments in ascending order),
    axis (3,) and angle_deg; all neutral without a random draw. The draw
    is rejected and repeated (same stream) until the body is physically
    consistent (inertia_is_physical), so it is reproducible by seed.
    Raises ValueError for an explicit entry that is not physical.
    """
    plant = model.copy()
    scale = mismatch.scale
    if scale != 1.0:
        for i in range(1, plant.njoints):
            body = plant.inertias[i]
            plant.inertias[i] = pin.Inertia(
                body.mass * scale, body.lever.copy(), body.inertia * scale
            )
    for entry in mismatch.links:
        if not model.existFrame(entry.link):
            raise ValueError(f"plant.mismatch.links.{entry.link}: no such link in the model")
        jid = model.frames[model.getFrameId(entry.link)].parentJoint
        if jid == 0:
            raise ValueError(f"plant.mismatch.links.{entry.link}: the base does not move")
        body = plant.inertias[jid]
        mass = body.mass * entry.mass
        lever = body.lever + np.asarray(entry.com, dtype=float)
        if entry.inertia is None:
            inertia = body.inertia.copy()
        else:
            ixx, iyy, izz, ixy, ixz, iyz = entry.inertia
            inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        if not inertia_is_physical(mass, inertia):
            raise ValueError(
                f"plant.mismatch.links.{entry.link}: not a physical body (mass > 0, "
                "positive definite inertia, triangle inequalities)"
            )
        plant.inertias[jid] = pin.Inertia(mass, lever, inertia)

    draws = []
    rng = np.random.default_rng(mismatch.seed)
    for i in range(1, plant.njoints):
        draw = {
            "mass_factor": 1.0,
            "com_shift": np.zeros(3),
            "moment_factors": np.ones(3),
            "axis": np.array([0.0, 0.0, 1.0]),
            "angle_deg": 0.0,
        }
        if mismatch.random:
            body = plant.inertias[i]
            lam, axes = np.linalg.eigh(body.inertia)
            for _ in range(1000):
                mass_factor = 1.0 + mismatch.mass * rng.uniform(-1.0, 1.0)
                com_shift = mismatch.com * rng.uniform(-1.0, 1.0, 3)
                factors = 1.0 + mismatch.inertia * rng.uniform(-1.0, 1.0, 3)
                axis = rng.standard_normal(3)
                axis /= np.linalg.norm(axis)
                angle_deg = mismatch.rotation_deg * rng.uniform(-1.0, 1.0)
                R = axes @ _rotation(axis, np.radians(angle_deg))
                inertia = R @ np.diag(lam * factors) @ R.T
                inertia = 0.5 * (inertia + inertia.T)
                if inertia_is_physical(body.mass * mass_factor, inertia):
                    break
            else:  # pragma: no cover - bounds are limited to 50 %
                raise ValueError(f"plant.mismatch: no physical draw for body {i}")
            plant.inertias[i] = pin.Inertia(
                body.mass * mass_factor, body.lever + com_shift, inertia
            )
            draw.update(
                mass_factor=mass_factor,
                com_shift=com_shift,
                moment_factors=factors,
                axis=axis,
                angle_deg=angle_deg,
            )
        draws.append(draw)
    return plant, draws


class Plant:
    """The simulated robot: state, friction, contact force and RK4 stepping.

    State: q, v (size n), rad and rad/s.
    """

    def __init__(self, model, plant_config, force=None):
        """model: the plant's Pinocchio model (already scaled if mismatch is
        wanted); plant_config: scenario.PlantConfig; force: ContactForce or
        None."""
        self.model = model
        self.data = model.createData()
        self._fk_data = model.createData()
        n = model.nv
        self.viscous = joint_vector(plant_config.viscous_friction, n, "plant.viscous_friction")
        self.coulomb = joint_vector(plant_config.coulomb_friction, n, "plant.coulomb_friction")
        self.coulomb_smoothing = plant_config.coulomb_smoothing
        self._has_friction = bool(np.any(self.viscous) or np.any(self.coulomb))
        self.force = force
        self._fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            self._fext.append(pin.Force.Zero())

    def friction_step_limit(self, q):
        """Largest RK4 step, s, that resolves the friction's time constant.

        Near v = 0 friction acts like a damper D = viscous + coulomb /
        smoothing; dv/dt = -M^-1 D v then has rates up to the largest
        eigenvalue of M^-1 D. The step keeps that rate times h <= 1 (RK4 is
        stable to 2.8). Returns inf without friction.
        """
        if not self._has_friction:
            return np.inf
        damping = self.viscous + self.coulomb / self.coulomb_smoothing
        M = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        M = np.triu(M) + np.triu(M, 1).T
        rate = np.max(np.abs(np.linalg.eigvals(np.linalg.solve(M, np.diag(damping)))))
        return 1.0 / rate if rate > 0.0 else np.inf

    def friction(self, v):
        """Joint friction torque (size n), N m: viscous + smoothed Coulomb."""
        if not self._has_friction:
            return np.zeros_like(v)
        return self.viscous * v + self.coulomb * np.tanh(v / self.coulomb_smoothing)

    @property
    def rotor_inertia(self):
        """B (size n), kg m^2: the model's armature (zero on the ideal plant)."""
        return np.asarray(self.model.armature, dtype=float)

    def acceleration(self, t, q, v, tau, with_force=True):
        """qdd (size n), rad/s^2, under motor torque tau at time t."""
        tau_net = tau - self.friction(v) if self._has_friction else tau
        if with_force and self.force is not None:
            jid = self.force.joint_id
            pin.forwardKinematics(self.model, self._fk_data, q)
            R_B_J = self._fk_data.oMi[jid].rotation
            self._fext[jid] = self.force.joint_force(t, R_B_J)
            return pin.aba(self.model, self.data, q, v, tau_net, self._fext)
        return pin.aba(self.model, self.data, q, v, tau_net)

    def step(self, t, q, v, tau, h):
        """One RK4 step of length h from (q, v) at t with tau held: (q, v)."""
        force = self.force is not None and self.force.active_between(t, t + h)
        h2 = 0.5 * h
        a1 = self.acceleration(t, q, v, tau, force)
        q2, v2 = q + h2 * v, v + h2 * a1
        a2 = self.acceleration(t + h2, q2, v2, tau, force)
        q3, v3 = q + h2 * v2, v + h2 * a2
        a3 = self.acceleration(t + h2, q3, v3, tau, force)
        q4, v4 = q + h * v3, v + h * a3
        a4 = self.acceleration(t + h, q4, v4, tau, force)
        q_next = q + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v_next = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return q_next, v_next


class ComputedTorqueController:
    """tau = RNEA_nominal(q, v, qdd_d + Kp (q_d - q) + Kd (qdot_d - v))."""

    def __init__(self, model, trajectory, controller_config):
        self.model = model
        self.data = model.createData()
        self.trajectory = trajectory
        n = model.nv
        self.kp = joint_vector(controller_config.kp, n, "controller.kp")
        self.kd = joint_vector(controller_config.kd, n, "controller.kd")

    def torque(self, t, q, v, desired=None):
        """Commanded joint torque (size n), N m, for the state (q, v) at t
        (desired: trajectory.evaluate(t) when the caller has it)."""
        q_d, qd_d, qdd_d = desired if desired is not None else self.trajectory.evaluate(t)
        a_ref = qdd_d + self.kp * (q_d - q) + self.kd * (qd_d - v)
        return pin.rnea(self.model, self.data, q, v, a_ref).copy()


class GearedJointController:
    """tau = ID_nominal(q, v, qdd_d) + K (q_d - q) + D (qdot_d - v).

    ID_nominal is Pinocchio's RNEA on the nominal model with its armature B
    (so the feed-forward includes B qdd_d); K in N m/rad per joint and
    D = 2 sqrt(K (M_jj(q0) + B_j)), critically damped on the nominal
    diagonal inertia at the trajectory's start.
    """

    def __init__(self, model, trajectory, stiffness):
        self.model = model
        self.data = model.createData()
        self.trajectory = trajectory
        n = model.nv
        self.kp = joint_vector(stiffness, n, "plant.joint_stiffness")
        q0 = trajectory.evaluate(0.0)[0]
        M = pin.crba(model, model.createData(), q0)  # includes the armature
        self.kd = 2.0 * np.sqrt(self.kp * np.diag(M))

    def torque(self, t, q, v, desired=None):
        """Commanded motor torque (size n), N m, for the state (q, v) at t
        (desired: trajectory.evaluate(t) when the caller has it)."""
        q_d, qd_d, qdd_d = desired if desired is not None else self.trajectory.evaluate(t)
        tau_ff = pin.rnea(self.model, self.data, q, v, qdd_d)
        return tau_ff + self.kp * (q_d - q) + self.kd * (qd_d - v)


def contact_jacobian(model, data, q, frame_id, point_L):
    """Contact point p_B (3,), m, and its linear Jacobian J_c (3, n).

    J_c = J_v - S(p_B - o_B) J_w from the frame Jacobian in
    LOCAL_WORLD_ALIGNED (velocity of the frame origin o_B, base axes).
    """
    J = pin.computeFrameJacobian(model, data, q, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    oMf = data.oMf[frame_id]
    p_B = oMf.act(np.asarray(point_L, dtype=float))
    r = p_B - oMf.translation
    J_c = J[:3] - pin.skew(r) @ J[3:]
    return p_B, oMf.rotation.copy(), J_c
