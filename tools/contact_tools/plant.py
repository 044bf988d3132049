"""The simulated plant and its controller: rigid-body dynamics with Pinocchio.

The plant integrates M(q) qdd + h(q, v) = tau - tau_fric(v) + J_c^T f with
Pinocchio's forward dynamics (ABA with an external force on one joint) and a
fixed-step RK4. The controller is a joint-space computed-torque PD law on the
nominal model; its torque is held constant over one sample period (a
digital controller with zero-order hold), so the commanded torque of a
sample is exactly the torque the plant felt over that period.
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


def scaled_model(model, factor):
    """A copy of `model` with every body's mass and rotational inertia
    multiplied by `factor` (centres of mass unchanged)."""
    plant = model.copy()
    for i in range(1, plant.njoints):
        inertia = plant.inertias[i]
        plant.inertias[i] = pin.Inertia(
            inertia.mass * factor, inertia.lever.copy(), inertia.inertia * factor
        )
    return plant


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

    def torque(self, t, q, v):
        """Commanded joint torque (size n), N m, for the state (q, v) at t."""
        q_d, qd_d, qdd_d = self.trajectory.evaluate(t)
        a_ref = qdd_d + self.kp * (q_d - q) + self.kd * (qd_d - v)
        return pin.rnea(self.model, self.data, q, v, a_ref).copy()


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
