"""The scripted external force of a scenario, resolved against the model.

A pure force (no moment) acts at a point fixed in one link. Its magnitude
follows a trapezoid in time; its direction is constant either in the base
frame or in the link frame. The "normal_tilt" direction is the inward
surface normal at the point, tilted sideways about the link's own axis -- the
axis of the joint that moves the link (z for links 1, 3, 5, 7 of the LWR4+,
the joint-2/4/6 axis for the housings of links 2, 4, 6) -- fixed in the base
frame at the link pose the trajectory has at the onset.  A push exactly along
the normal of a housing that wraps that axis has no moment about it, so the
joint's residual would stay in the noise; the tilt gives it one.

Tilt sign convention: with n the inward unit normal and a the link's joint
axis, both in the link frame, t = (a x n) / |a x n| and the direction is
d = cos(tilt) n + sin(tilt) t: a positive tilt turns the push right-
handedly about +a. Where n points at the axis (a cylinder about it) the
push's moment about +a is then -r |f| sin(tilt), r the distance from the
axis: a positive tilt twists the link clockwise seen from +a. Elsewhere the
normal itself may have a moment about a and the tilt adds to it or takes
from it.
"""

import numpy as np
import pinocchio as pin

from contact_tools import robot


class ContactForce:
    """A scripted force resolved against a Pinocchio model.

    Attributes:
        link_name: URDF link the force acts on.
        frame_id: Pinocchio frame of that link.
        joint_id: Pinocchio joint that moves it (1-based: link index).
        point_L: (3,) contact point in the link frame, m (after projection).
        normal_L: (3,) outward unit surface normal at the point, link frame,
            or None when no mesh was consulted.
        direction: "base" or "link": the frame d_ is constant in.
        d_: (3,) unit force direction in that frame.
        projection_distance: m, how far the given point moved onto the mesh.
    """

    def __init__(self, config, model, urdf_path, q_onset=None):
        """Resolve `config` (scenario.ForceConfig) on `model`.

        q_onset: the configuration at the onset, needed to fix a normal_tilt
        direction in the base frame.
        """
        if not model.existFrame(config.link):
            raise ValueError(f"force.link: {config.link!r} is not a frame of the model")
        self.link_name = config.link
        self.frame_id = model.getFrameId(config.link)
        frame = model.frames[self.frame_id]
        self.joint_id = int(frame.parentJoint)
        if self.joint_id == 0:
            raise ValueError(f"force.link: {config.link!r} does not move")
        # Link frame L relative to the joint frame J (identity in this URDF,
        # but handled generally).
        self.M_J_L = frame.placement
        self.magnitude = float(config.magnitude)
        self.onset = float(config.onset)
        self.ramp = float(config.ramp)
        self.end = float(config.end)

        point_L = np.array(config.point, dtype=float)
        self.normal_L = None
        self.projection_distance = 0.0
        if config.project_to_surface or config.direction == "normal_tilt":
            mesh = robot.load_robot(urdf_path).mesh(config.link)
            closest, normal, distance = mesh.closest_point(point_L)
            self.normal_L = normal
            if config.project_to_surface:
                point_L = closest
                self.projection_distance = distance
        self.point_L = point_L
        self.point_J = self.M_J_L.act(point_L)
        self._S_p_J = pin.skew(self.point_J)  # moment = S(p_J) f_J

        if config.direction == "normal_tilt":
            if q_onset is None:
                raise ValueError("normal_tilt needs the onset configuration")
            data = model.createData()
            d_L = tilted_normal(
                -self.normal_L,
                config.tilt_deg,
                joint_axis_in_link(model, data, self.frame_id, self.M_J_L),
            )
            pin.framesForwardKinematics(model, data, np.asarray(q_onset))
            self.direction = "base"
            self.d_ = data.oMf[self.frame_id].rotation @ d_L
        elif config.direction == "base":
            self.direction = "base"
            self.d_ = _unit(config.vector)
        else:
            self.direction = "link"
            self.d_ = _unit(config.vector)
        self._R_J_L = self.M_J_L.rotation

    def magnitude_at(self, t):
        """|f| at time t (scalar or array), N: the trapezoid profile."""
        if isinstance(t, float):  # the fast path of the integrator
            if t <= self.onset or t >= self.end:
                return 0.0
            if self.ramp > 0.0:
                shape = min((t - self.onset) / self.ramp, (self.end - t) / self.ramp, 1.0)
                return self.magnitude * shape
            return self.magnitude
        t = np.asarray(t, dtype=float)
        if self.ramp > 0.0:
            up = (t - self.onset) / self.ramp
            down = (self.end - t) / self.ramp
            shape = np.clip(np.minimum(up, down), 0.0, 1.0)
        else:
            shape = ((t >= self.onset) & (t < self.end)).astype(float)
        return self.magnitude * shape

    def active_between(self, t0, t1):
        """True if the force can be non-zero somewhere in [t0, t1]."""
        return self.magnitude > 0.0 and t1 > self.onset and t0 < self.end

    def force_base(self, t, R_B_L):
        """f_B (3,), N: the force on the robot in the base frame at time t,
        with R_B_L the link's orientation."""
        f = self.magnitude_at(t) * self.d_
        return f if self.direction == "base" else R_B_L @ f

    def joint_force(self, t, R_B_J):
        """The force as a pin.Force in the LOCAL frame of its joint.

        f_J = R_B_J^T f_B and moment p_J x f_J, p_J the point in the joint
        frame; R_B_J is the joint's orientation in the base frame.
        """
        mag = self.magnitude_at(t)
        if self.direction == "base":
            f_J = R_B_J.T @ (mag * self.d_)
        else:
            f_J = self._R_J_L @ (mag * self.d_)
        return pin.Force(f_J, self._S_p_J @ f_J)


def joint_axis_in_link(model, data, frame_id, M_J_L):
    """Unit axis (link frame) of the revolute joint that moves the frame's link."""
    jid = model.frames[frame_id].parentJoint
    q0 = pin.neutral(model)
    pin.computeJointJacobians(model, data, q0)
    J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL)
    axis_J = J[3:, model.joints[jid].idx_v]
    return _unit(M_J_L.rotation.T @ axis_J)


def tilted_normal(n_in, tilt_deg, axis=(0.0, 0.0, 1.0)):
    """Inward normal n_in (link frame) tilted by tilt_deg about `axis`.

    d = cos(a) n + sin(a) t with t = (axis x n) / |axis x n|: see the module
    docstring for the sign convention.
    """
    n = _unit(n_in)
    t = np.cross(_unit(axis), n)
    norm = np.linalg.norm(t)
    if norm < 1e-3:
        # On a face across the axis (an end cap) the push has no moment
        # about the axis whatever the tilt: tilt towards a fixed perpendicular.
        other = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        t = np.cross(other, n)
        norm = np.linalg.norm(t)
    t /= norm
    a = np.deg2rad(tilt_deg)
    return _unit(np.cos(a) * n + np.sin(a) * t)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)
