"""The MuJoCo plant (scenario `engine: mujoco`): a probe touches the arm and
MuJoCo's contact solver decides where and how hard.

The arm is the geared plant of contact_tools.plant, rebuilt in MuJoCo:

* bodies, joint placements, axes and inertias from the URDF (through the
  same Pinocchio model the other engine uses), armature = the rotor inertia
  B, no joint damping, friction loss, limits or springs; the plant's own
  viscous / smoothed Coulomb friction (plant.viscous_friction, ...) is
  applied as a generalized force, exactly as plant.Plant does;
* the links' collision geometry is the convex pieces of
  `make_lwr4plus.py --convex` (<urdf folder>/convex/pieces.txt) -- MuJoCo
  collides a mesh through its convex hull, and one hull of a housing lies up
  to 33 mm off the STL; a robot without pieces falls back to one hull per
  link mesh, and the per-run surface report below says how far off that is;
* the links never collide with each other: only explicit probe-link pairs
  exist (contype = conaffinity = 0 everywhere);
* the controller is plant.GearedJointController on the nominal model (with
  B), fed with the measured (quantised, noisy) state at 1 kHz and held over
  the sample (zero-order hold), and the torque sensors are link-side:
  tau_J = tau_m - tau_fric - B qdd, qdd MuJoCo's acceleration at the sample.

The probe is a sphere (or a capsule fingertip along the push) of its own mass
on three slide joints along the base axes, gravity-compensated, coupled to a
"hand" through springs: `stiffness_across` (N/m) across the push direction d,
towards the path point P(t), and `stiffness_along` along d towards the hand's
set point, which a force loop (time constant `force_time_constant`, speed
limit `approach_speed`) moves until the spring pushes with the commanded
force F(t). A push approaches from `gap` m before its onset, pushes from
onset to end (trapezoid of `ramp`, optional sinusoidal modulation), then
retracts; between pushes the probe is parked out of reach (moved while out
of contact). The path (`path.type`): `hold` (the hand goes with the push's
point on the moving link, pushing along a direction fixed in the base frame
at the onset: the link turns under the fingertip, which rolls), `slide` (the
same point moving along the link at `speed` m/s), `follow` (point and
direction fixed on the link) or `base` (point and direction fixed in the
base frame: the link moves away under the hand, which then slips).

Friction (mujoco.friction_model): "bristle" (default) takes the normal force
from MuJoCo's contact (condim 1) and applies a stick-slip friction at the
same point, on the probe and (through J^T) on the link: a tangential spring
(mujoco.tangential_stiffness) over the slip of the fingertip's material point
relative to the link's since it stuck, capped at friction x f_n (slip); the
contact point itself rolls freely. MuJoCo's own soft
friction ("mujoco", condim 3) solves normal and tangential force as one cost;
a fingertip slipping on the moving arm then bounces off it (measured: 0 to
110 N under a 20 N push, contact lost in 1,260 of 1,700 samples), which a
hand does not.

Truth per sample (CONTACT_TRUTH): for each link the probe touches, the
resultant of MuJoCo's contact forces on the robot at their centre of
pressure (weighted by the normal force), projected onto the link's STL
surface, with `spread` the RMS distance of the contact points from it -- by
default (mujoco.average) over the steps of the sample period, what acted on
the arm since the last sample, with the torque sensor a 1-ms boxcar; the
alternatives carry MuJoCo's individual contacts (link, point, force), so
num_alternatives is their number. Every contact point's distance from the
STL surface is recorded (`surface_report`).
"""

import dataclasses
import math
import pathlib

import numpy as np
import pinocchio as pin

from contact_tools import robot as robotmod
from contact_tools.plant import GearedJointController, load_model, mismatched_model
from contact_tools.plant_force import joint_axis_in_link, tilted_normal
from contact_tools.scenario import ScenarioError, build_trajectory, force_direction, joint_vector

#: A contact point farther than this from the STL surface makes a run
#: unreliable (the bench leaves such a case out and counts it), m.
SURFACE_TOLERANCE = 0.5e-3
#: Where the probe waits between pushes (base frame, m): out of reach.
PARK = np.array([3.0, 3.0, 3.0])


# --------------------------------------------------------------------------
# Scenario sections (parsed by scenario.scenario_from_dict for engine mujoco).


@dataclasses.dataclass(frozen=True)
class MujocoConfig:
    """MuJoCo's own settings."""

    timestep: float = 1e-4  # s, divides the sample period
    contact_timeconst: float = 1e-3  # s, solref[0] of the probe contacts (>= 2 timesteps)
    contact_dampratio: float = 1.0  # solref[1]
    impratio: float = 10.0  # friction-to-normal impedance ratio (elliptic cone)
    #: Truth and torque sensor over the sample period (the steps' contacts,
    #: a 1-ms boxcar of tau_J) instead of at the sample instant.
    average: bool = True
    #: "bristle": MuJoCo's contacts carry the normal force only (condim 1)
    #: and the friction is a stick-slip (bristle) model at the contact point:
    #: a tangential spring to the point where the fingertip stuck, capped at
    #: mu f_n, where it slips; "mujoco": MuJoCo's own soft friction (condim
    #: 3), whose elliptic-cone solve trades normal against tangential force
    #: while sliding: the fingertip bounces off a moving link.
    friction_model: str = "bristle"
    tangential_stiffness: float = 5e4  # N/m, bristle: before slip (0.4 mm at 20 N)


@dataclasses.dataclass(frozen=True)
class ProbeConfig:
    """The probe and the hand that drives it (see the module doc)."""

    shape: str = "sphere"  # sphere | capsule (fingertip along the push)
    radius: float = 0.01  # m
    length: float = 0.04  # m, capsule: cylinder length behind the tip
    mass: float = 0.5  # kg, the moving mass of the fingertip and hand
    stiffness_across: float = 300.0  # N/m, across the push
    stiffness_along: float = 2000.0  # N/m, along the push (hand to fingertip)
    damping_ratio: float = 1.0  # of each spring with the probe mass
    force_time_constant: float = 0.005  # s, the hand's force loop
    approach_speed: float = 0.02  # m/s, the hand's speed approaching and retracting
    max_speed: float = 1.0  # m/s, the hand's speed limit in its force loop
    gap: float = 0.005  # m, approach from this far before the onset
    friction: float = 1.0  # Coulomb coefficient, probe on arm


@dataclasses.dataclass(frozen=True)
class PushConfig:
    """One push of the probe."""

    link: str
    point: tuple  # m, link frame (projected onto the surface)
    magnitude: float  # N
    onset: float  # s
    ramp: float  # s
    end: float  # s
    tilt_deg: float = 0.0  # normal_tilt: about the link's joint axis
    vector: tuple | None = None  # base: push direction in the base frame instead
    modulation_amplitude: float = 0.0  # N, F += A sin(2 pi f (t - onset - ramp)) on the plateau
    modulation_frequency: float = 0.0  # Hz
    path: str = "hold"  # hold | slide | follow | base (see _Push.frame)
    speed: float = 0.0  # m/s, slide
    slide_direction: tuple = (0.0, 0.0, 1.0)  # link frame, projected on the tangent plane
    slide_start: float = 0.0  # s after onset + ramp
    slide_length: float = math.inf  # m, the slide stops after this


def parse_sections(top):
    """(MujocoConfig, ProbeConfig, tuple of PushConfig) from the scenario's
    `mujoco:`, `probe:` and `pushes:` keys (scenario._Section `top`)."""
    mj = top.section("mujoco")
    mcfg = MujocoConfig(
        timestep=mj.number("timestep", 1e-4, low=1e-6, high=1e-3),
        contact_timeconst=mj.number("contact_timeconst", 1e-3, low=1e-5, high=1.0),
        contact_dampratio=mj.number("contact_dampratio", 1.0, low=0.1, high=10.0),
        impratio=mj.number("impratio", 10.0, low=1.0, high=1000.0),
        average=mj.boolean("average", True),
        friction_model=mj.string("friction_model", "bristle", ("bristle", "mujoco")),
        tangential_stiffness=mj.number("tangential_stiffness", 5e4, low=1.0, high=1e7),
    )
    mj.finish()
    if mcfg.contact_timeconst < 2.0 * mcfg.timestep:
        raise ScenarioError("mujoco.contact_timeconst: must be >= 2 x mujoco.timestep")
    pr = top.section("probe")
    pcfg = ProbeConfig(
        shape=pr.string("shape", "sphere", ("sphere", "capsule")),
        radius=pr.number("radius", 0.01, low=1e-4, high=0.1),
        length=pr.number("length", 0.04, low=0.0, high=0.5),
        mass=pr.number("mass", 0.5, low=1e-3, high=100.0),
        stiffness_across=pr.number("stiffness_across", 300.0, low=0.0, high=1e6),
        stiffness_along=pr.number("stiffness_along", 2000.0, low=0.0, high=1e6),
        damping_ratio=pr.number("damping_ratio", 1.0, low=0.0, high=10.0),
        force_time_constant=pr.number("force_time_constant", 0.005, low=1e-4, high=10.0),
        approach_speed=pr.number("approach_speed", 0.02, low=1e-4, high=10.0),
        max_speed=pr.number("max_speed", 1.0, low=1e-4, high=100.0),
        gap=pr.number("gap", 0.005, low=0.0, high=0.5),
        friction=pr.number("friction", 1.0, low=0.0, high=10.0),
    )
    pr.finish()
    raw = top.raw("pushes", None)
    if raw is None:
        raw = []
    if not isinstance(raw, list):
        raise ScenarioError("pushes: expected a list of pushes")
    pushes = []
    for i, entry in enumerate(raw):
        pushes.append(_push(entry, f"pushes[{i}]"))
    approach = pcfg.gap / pcfg.approach_speed
    retract = max(pcfg.gap, 2e-3) / pcfg.approach_speed
    for i, p in enumerate(pushes):
        if p.onset < approach:
            raise ScenarioError(
                f"pushes[{i}].onset: the fingertip approaches for probe.gap / "
                f"probe.approach_speed = {approach:g} s before it: must be >= {approach:g}"
            )
        if i and p.onset - approach < pushes[i - 1].end + retract:
            raise ScenarioError(
                f"pushes[{i}].onset: must be >= the previous end + its retraction "
                f"({retract:g} s) + the approach ({approach:g} s) = "
                f"{pushes[i - 1].end + retract + approach:g}"
            )
    return mcfg, pcfg, tuple(pushes)


def _push(entry, name):
    from contact_tools.scenario import _Section

    sec = _Section(entry, name)
    for key in ("link", "point", "magnitude", "onset", "ramp", "end"):
        if not sec.has(key):
            raise ScenarioError(f"{sec.key(key)}: required")
    link = sec.string("link", None)
    point = sec.vector3("point")
    magnitude = sec.number("magnitude", None, low=0.0, high=1000.0)
    onset = sec.number("onset", None, low=0.0)
    ramp = sec.number("ramp", None, low=0.0)
    end = sec.number("end", None, low=0.0)
    if end < onset + 2.0 * ramp:
        raise ScenarioError(f"{sec.key('end')}: must be >= onset + 2 ramp")
    kind, tilt, vector = force_direction(sec.section("direction"), ("normal_tilt", "base"))
    mod = sec.section("modulation")
    amp = mod.number("amplitude", 0.0, low=0.0, high=1000.0)
    freq = mod.number("frequency", 0.0, low=0.0, high=100.0)
    mod.finish()
    if amp > magnitude:
        raise ScenarioError(f"{mod.key('amplitude')}: larger than the magnitude (force < 0)")
    pa = sec.section("path")
    path = pa.string("type", "hold", ("hold", "slide", "follow", "base"))
    speed = pa.number("speed", 0.0, low=0.0, high=1.0)
    slide_dir = pa.vector3("direction", (0.0, 0.0, 1.0))
    slide_start = pa.number("start", 0.0, low=0.0)
    slide_length = pa.number("length", 1e9, low=0.0)
    pa.finish()
    if path == "slide" and speed <= 0.0:
        raise ScenarioError(f"{pa.key('speed')}: a slide needs a speed > 0")
    sec.finish()
    return PushConfig(
        link=link,
        point=point,
        magnitude=magnitude,
        onset=onset,
        ramp=ramp,
        end=end,
        tilt_deg=tilt,
        vector=vector,
        modulation_amplitude=amp,
        modulation_frequency=freq,
        path=path,
        speed=speed,
        slide_direction=slide_dir,
        slide_start=slide_start,
        slide_length=slide_length,
    )


# --------------------------------------------------------------------------
# Geometry helpers.


class SurfaceQuery:
    """Exact closest point on a link's STL surface, pruned by bounding
    spheres (the brute-force routine of plant_mesh on the few triangles that
    can be closest)."""

    def __init__(self, mesh):
        self.mesh = mesh
        tri = mesh.triangles
        self.centre = tri.mean(axis=1)
        self.radius = np.max(np.linalg.norm(tri - self.centre[:, None], axis=2), axis=1)

    def closest(self, p):
        """(closest point (3,), outward normal (3,), distance m)."""
        from contact_tools.plant_mesh import closest_points_on_triangles

        p = np.asarray(p, float)
        dc = np.linalg.norm(self.centre - p, axis=1)
        upper = np.min(dc + self.radius)
        cand = np.flatnonzero(dc - self.radius <= upper)
        pts = closest_points_on_triangles(p, self.mesh.triangles[cand])
        d2 = np.einsum("ij,ij->i", pts - p, pts - p)
        k = int(np.argmin(d2))
        return pts[k].copy(), self.mesh.normals[cand[k]].copy(), float(np.sqrt(d2[k]))


def convex_pieces(urdf):
    """{link name: [(piece STL path, primitive or None), ...]} from
    <urdf folder>/convex/pieces.txt, or None when the robot has no such
    file. A primitive is ("cylinder", r, from (3,), to (3,)) or ("sphere",
    r, centre (3,)), link frame, m: MuJoCo collides it exactly (smooth),
    where the STL is faceted."""
    listing = pathlib.Path(urdf).parent / "convex" / "pieces.txt"
    if not listing.is_file():
        return None
    out = {}
    for n, line in enumerate(listing.read_text().splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        prim = None
        try:
            if len(parts) == 10 and parts[2] == "cylinder":
                v = [float(x) for x in parts[3:]]
                prim = ("cylinder", v[0], np.array(v[1:4]), np.array(v[4:7]))
            elif len(parts) == 7 and parts[2] == "sphere":
                v = [float(x) for x in parts[3:]]
                prim = ("sphere", v[0], np.array(v[1:4]))
            elif len(parts) != 2:
                raise ValueError
        except ValueError:
            raise ScenarioError(
                f"{listing}: line {n}: expected 'link file [cylinder r x0 y0 z0 x1 y1 z1 | "
                "sphere r x y z]'"
            ) from None
        path = listing.parent.parent / parts[1]
        if not path.is_file():
            raise ScenarioError(f"{listing}: line {n}: {path} does not exist")
        out.setdefault(parts[0], []).append((path, prim))
    return out


def _fmt(v):
    return " ".join("%.17g" % float(x) for x in np.ravel(v))


def _quat(R):
    q = pin.Quaternion(np.asarray(R, float))
    return np.array([q.w, q.x, q.y, q.z])


def build_mjcf(
    model, armature, link_names, urdf, mcfg, pcfg, gravity=(0.0, 0.0, -9.81), capsule_axis=None
):
    """MJCF text of the arm (Pinocchio `model`, its joint bodies) and the
    probe. link_names[i]: URDF link of joint i; capsule_axis: the push
    direction (base) a capsule fingertip lies along. Returns (xml, pieces
    used: "convex" or "hull")."""
    pieces = convex_pieces(urdf)
    rob = robotmod.load_robot(urdf)
    assets, bodies = [], {}
    used = "primitives+convex" if pieces is not None else "hull"
    n = model.njoints - 1
    data = model.createData()
    for j in range(1, n + 1):
        link = link_names[j]
        frame = model.frames[model.getFrameId(link)]
        M_J_L = frame.placement
        geoms = []
        files = pieces.get(link, []) if pieces is not None else []
        if pieces is None:
            tri = rob.triangles(j)
            if len(tri):
                name = f"{link}_hull"
                assets.append(
                    f'<mesh name="{name}" vertex="{_fmt(tri.reshape(-1, 3))}" maxhullvert="-1"/>'
                )
                geoms.append((name, f'type="mesh" mesh="{name}"'))
        else:
            for k, (path, prim) in enumerate(files):
                name = f"{link}_{k}"
                if prim is None:
                    assets.append(f'<mesh name="{name}" file="{path}" maxhullvert="-1"/>')
                    geoms.append((name, f'type="mesh" mesh="{name}"'))
                elif prim[0] == "cylinder":
                    a, b = M_J_L.act(prim[2]), M_J_L.act(prim[3])
                    geoms.append(
                        (
                            name,
                            f'type="cylinder" size="{prim[1]:.17g}" fromto="{_fmt(a)} {_fmt(b)}"',
                        )
                    )
                else:
                    geoms.append(
                        (
                            name,
                            f'type="sphere" size="{prim[1]:.17g}" pos="{_fmt(M_J_L.act(prim[2]))}"',
                        )
                    )
        axis = joint_axis_in_link(model, data, model.getFrameId(link), pin.SE3.Identity())
        # joint_axis_in_link with the identity gives the axis in the joint frame.
        inertia = model.inertias[j]
        I = inertia.inertia
        bodies[j] = {
            "name": link,
            "parent": int(model.parents[j]),
            "pos": model.jointPlacements[j].translation,
            "quat": _quat(model.jointPlacements[j].rotation),
            "axis": axis,
            "mass": inertia.mass,
            "com": inertia.lever,
            "I": (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]),
            "geoms": geoms,
            "geom_pos": M_J_L.translation,
            "geom_quat": _quat(M_J_L.rotation),
            "armature": float(armature[j - 1]),
        }

    def body_xml(j, indent):
        b = bodies[j]
        pad = " " * indent
        out = [
            f'{pad}<body name="{b["name"]}" pos="{_fmt(b["pos"])}" quat="{_fmt(b["quat"])}">',
            f'{pad}  <inertial pos="{_fmt(b["com"])}" mass="{b["mass"]:.17g}" '
            f'fullinertia="{_fmt(b["I"])}"/>',
            f'{pad}  <joint name="j{j}" type="hinge" axis="{_fmt(b["axis"])}" '
            f'armature="{b["armature"]:.17g}" damping="0" frictionloss="0" stiffness="0" '
            'limited="false"/>',
        ]
        for g, spec in b["geoms"]:
            where = (
                f'pos="{_fmt(b["geom_pos"])}" quat="{_fmt(b["geom_quat"])}" '
                if 'type="mesh"' in spec
                else ""
            )
            out.append(
                f'{pad}  <geom name="{g}" {spec} {where}contype="0" conaffinity="0" '
                'group="1" mass="0"/>'
            )
        for c in range(1, n + 1):
            if bodies[c]["parent"] == j:
                out += body_xml(c, indent + 2)
        out.append(f"{pad}</body>")
        return out

    tree = []
    for j in range(1, n + 1):
        if bodies[j]["parent"] == 0:
            tree += body_xml(j, 4)
    if pcfg.shape == "sphere":
        probe_geom = f'<geom name="probe" type="sphere" size="{pcfg.radius:.17g}"'
    else:
        # A capsule from its tip's centre (the body origin) back against the
        # push direction (the probe does not turn).
        axis = np.asarray(capsule_axis if capsule_axis is not None else (0, 0, -1), float)
        back = -pcfg.length * axis / np.linalg.norm(axis)
        probe_geom = (
            f'<geom name="probe" type="capsule" size="{pcfg.radius:.17g}" '
            f'fromto="0 0 0 {_fmt(back)}"'
        )
    probe_geom += ' contype="0" conaffinity="0" mass="0"/>'
    tc, dr = mcfg.contact_timeconst, mcfg.contact_dampratio
    condim = 1 if mcfg.friction_model == "bristle" else 3
    pairs = [
        f'<pair geom1="probe" geom2="{g}" condim="{condim}" friction="{pcfg.friction:.17g} '
        f'{pcfg.friction:.17g} 0.005 0.0001 0.0001" solref="{tc:.17g} {dr:.17g}"/>'
        for j in range(1, n + 1)
        for g, _ in bodies[j]["geoms"]
    ]
    xml = "\n".join(
        [
            '<mujoco model="contact_sim">',
            '  <compiler angle="radian" autolimits="false" boundmass="0" boundinertia="0"'
            ' balanceinertia="false" inertiafromgeom="false"/>',
            f'  <option timestep="{mcfg.timestep:.17g}" gravity="{_fmt(gravity)}" '
            f'integrator="implicitfast" cone="elliptic" impratio="{mcfg.impratio:.17g}">',
            '    <flag contact="enable" energy="disable"/>',
            "  </option>",
            "  <asset>",
            *["    " + a for a in assets],
            "  </asset>",
            "  <worldbody>",
            *tree,
            '    <body name="probe" pos="0 0 0" gravcomp="1">',
            f'      <inertial pos="0 0 0" mass="{pcfg.mass:.17g}" diaginertia="1e-4 1e-4 1e-4"/>',
            '      <joint name="probe_x" type="slide" axis="1 0 0" limited="false"/>',
            '      <joint name="probe_y" type="slide" axis="0 1 0" limited="false"/>',
            '      <joint name="probe_z" type="slide" axis="0 0 1" limited="false"/>',
            "      " + probe_geom,
            "    </body>",
            "  </worldbody>",
            "  <contact>",
            *["    " + p for p in pairs],
            "  </contact>",
            "</mujoco>",
        ]
    )
    return xml, used


# --------------------------------------------------------------------------
# The simulation.


class _Push:
    """A push resolved against the model: point, normal and direction."""

    def __init__(self, cfg, model, rob, q_onset, link_index, radius):
        self.cfg = cfg
        self.link = link_index
        mesh = rob.mesh(link_index)
        closest, normal, _ = mesh.closest_point(np.asarray(cfg.point, float))
        self.point_L = closest
        self.normal_L = normal
        frame_id = model.getFrameId(cfg.link)
        data = model.createData()
        pin.framesForwardKinematics(model, data, np.asarray(q_onset, float))
        oMf = data.oMf[frame_id]
        self.R0 = oMf.rotation.copy()
        self.P0 = oMf.act(closest)
        if cfg.vector is not None:
            d = np.asarray(cfg.vector, float)
            self.d_base = d / np.linalg.norm(d)
            self.d_L = self.R0.T @ self.d_base
        else:
            axis = joint_axis_in_link(
                model, model.createData(), frame_id, model.frames[frame_id].placement
            )
            self.d_L = tilted_normal(-normal, cfg.tilt_deg, axis)
            self.d_base = self.R0 @ self.d_L
        u = np.asarray(cfg.slide_direction, float)
        u = u - np.dot(u, normal) * normal
        if np.linalg.norm(u) < 1e-9:
            if cfg.path == "slide":
                raise ScenarioError(f"pushes ({cfg.link}): path.direction is along the normal")
            u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        self.u_L = u / np.linalg.norm(u)
        self.n_base = self.R0 @ normal
        self.radius = radius
        self.approach_start = cfg.onset

    def force(self, t):
        """Commanded force magnitude at t, N."""
        c = self.cfg
        if t <= c.onset or t >= c.end:
            return 0.0
        shape = 1.0
        if c.ramp > 0.0:
            shape = min((t - c.onset) / c.ramp, (c.end - t) / c.ramp, 1.0)
        f = c.magnitude * shape
        if c.modulation_amplitude > 0.0 and shape >= 1.0:
            tau = t - c.onset - c.ramp
            f += c.modulation_amplitude * math.sin(2.0 * math.pi * c.modulation_frequency * tau)
        return f

    def frame(self, t, R_link, p_link):
        """(path point P (3,), push direction d (3,), outward normal n (3,),
        path point on the link (3,) link frame or None, its speed along the
        link (3,) base) in the base frame at t; R_link, p_link: the link's
        current pose.

        hold: P is the push's point on the link as it moves (the hand goes
        with the arm), d and the fingertip's offset n fixed in the base frame
        at the onset pose: the link turns under the fingertip, which rolls. slide: the same, with P
        moving along the link. follow: P and d fixed on the link. base: P
        and d fixed in the base frame (the link moves away under the hand)."""
        c = self.cfg
        if c.path == "base":
            return self.P0, self.d_base, self.n_base, None, np.zeros(3)
        point = self.point_L
        speed = np.zeros(3)
        if c.path == "slide":
            start = c.onset + c.ramp + c.slide_start
            stop = min(c.end - c.ramp, start + c.slide_length / c.speed)
            s = min(max(t - start, 0.0), max(stop - start, 0.0))
            point = self.point_L + s * c.speed * self.u_L
            if start < t < stop:
                speed = c.speed * (R_link @ self.u_L)
        if c.path == "follow":
            return p_link + R_link @ point, R_link @ self.d_L, R_link @ self.normal_L, point, speed
        # The hand holds the fingertip's centre at the onset's offset (radius
        # x normal, fixed in the base frame) from the moving point.
        return p_link + R_link @ point, self.d_base, self.n_base, point, speed


class MujocoSimulation:
    """A scenario with engine: mujoco, made runnable (the interface of
    sim.Simulation: samples(), n, dt, num_samples, force = None)."""

    def __init__(self, scenario):
        import mujoco

        self.mujoco = mujoco
        self.scenario = scenario
        pc = scenario.plant
        if pc.model != "geared":
            raise ScenarioError("engine mujoco: needs plant.model: geared (the arm's plant model)")
        if scenario.force is not None:
            raise ScenarioError("engine mujoco: the probe's pushes replace force (set force: null)")
        self.model = load_model(scenario.urdf)
        n = self.model.nv
        self.n = n
        self.trajectory = build_trajectory(scenario.trajectory, n)
        mis = pc.mismatch
        self.mismatch_draws = None
        if mis.scale != 1.0 or mis.links or mis.random:
            plant_model, self.mismatch_draws = mismatched_model(self.model, mis)
        else:
            plant_model = self.model.copy()
        self.rotor = joint_vector(pc.rotor_inertia, n, "plant.rotor_inertia")
        plant_model.armature = self.rotor.copy()
        self.plant_model = plant_model
        self.control_model = self.model.copy()
        self.control_model.armature = self.rotor.copy()
        self.controller = GearedJointController(
            self.control_model, self.trajectory, pc.joint_stiffness
        )
        self.viscous = joint_vector(pc.viscous_friction, n, "plant.viscous_friction")
        self.coulomb = joint_vector(pc.coulomb_friction, n, "plant.coulomb_friction")
        self.coulomb_smoothing = pc.coulomb_smoothing
        self._has_friction = bool(np.any(self.viscous) or np.any(self.coulomb))
        self.robot = robotmod.load_robot(scenario.urdf)
        self.link_names = self.robot.link_names
        self.mcfg, self.pcfg, push_cfgs = scenario.mujoco
        self.force = None  # no scripted force: the probe decides
        self.pushes = []
        for pcfg in push_cfgs:
            try:
                index = self.robot.link_index(pcfg.link)
            except robotmod.ModelError as exc:
                raise ScenarioError(f"pushes: {exc}") from None
            if index == 0:
                raise ScenarioError(f"pushes: {pcfg.link} does not move")
            q_onset = self.trajectory.evaluate(pcfg.onset)[0]
            self.pushes.append(
                _Push(pcfg, self.model, self.robot, q_onset, index, self.pcfg.radius)
            )
        xml, self.geometry = build_mjcf(
            plant_model,
            self.rotor,
            self.link_names,
            scenario.urdf,
            self.mcfg,
            self.pcfg,
            gravity=tuple(self.model.gravity.linear),
            capsule_axis=self.pushes[0].d_base if self.pushes else None,
        )
        self.xml = xml
        self.m = mujoco.MjModel.from_xml_string(xml)
        self.d = mujoco.MjData(self.m)
        self.probe_geom = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, "probe")
        self.probe_body = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, "probe")
        self.link_body = np.zeros(n + 1, dtype=int)
        for j in range(1, n + 1):
            self.link_body[j] = mujoco.mj_name2id(
                self.m, mujoco.mjtObj.mjOBJ_BODY, self.link_names[j]
            )
        self.body_link = {int(b): j for j, b in enumerate(self.link_body) if j > 0}
        self.surfaces = {}
        meas = scenario.measurement
        self.dt = meas.sample_period
        self.num_samples = int(math.floor(scenario.duration / self.dt + 1e-9)) + 1
        self.num_substeps = max(1, int(round(self.dt / self.mcfg.timestep)))
        if abs(self.num_substeps * self.mcfg.timestep - self.dt) > 1e-12:
            raise ScenarioError("mujoco.timestep: must divide measurement.sample_period")
        self.h = self.mcfg.timestep
        self.bias = joint_vector(meas.torque_bias, n, "measurement.torque_bias")
        self.bias_drift = (
            joint_vector(meas.torque_bias_drift, n, "measurement.torque_bias_drift") / 60.0
        )
        k = self.pcfg.stiffness_across
        ka = self.pcfg.stiffness_along
        zeta, mp = self.pcfg.damping_ratio, self.pcfg.mass
        self.c_across = 2.0 * zeta * math.sqrt(k * mp)
        # With stiffness_along 0 (a force source) the damping along the push
        # is that of 2000 N/m.
        self.c_along = 2.0 * zeta * math.sqrt((ka or 2000.0) * mp)
        #: Every contact point's distance from the STL surface, m (one per
        #: contact and sample).
        self.surface_distances = []
        self.max_contacts = 0
        self.average = self.mcfg.average

    # ---- the probe ---------------------------------------------------------

    @property
    def link_index(self):
        """1-based link of the first push (0 without pushes), as sim.Simulation."""
        return self.pushes[0].link if self.pushes else 0

    def _active_push(self, t):
        """The push whose [approach, retract] span contains t, else None."""
        for p in self.pushes:
            c = p.cfg
            start = c.onset - self.pcfg.gap / self.pcfg.approach_speed
            stop = c.end + max(self.pcfg.gap, 2e-3) / self.pcfg.approach_speed
            if start <= t < stop:
                return p, start
        return None, None

    def _probe_start(self, push, t):
        """The probe centre gap off the surface at the push's point (along
        the outward normal), at the link's pose now (a held point is fixed
        in the base frame at the onset pose, which the link reaches later)."""
        R, p = self._link_pose(push.link)
        return p + R @ (push.point_L + (self.pcfg.radius + self.pcfg.gap) * push.normal_L)

    def _link_pose(self, j):
        b = self.link_body[j]
        return self.d.xmat[b].reshape(3, 3).copy(), self.d.xpos[b].copy()

    def _probe_force(self, t, dt):
        """Set the probe's generalized force for the next step; integrates
        the hand's along-push set point h over dt."""
        push, start = self._active_push(t)
        d = self.d
        probe = slice(self.n, self.n + 3)
        if push is not self._push:
            # Between pushes: park, or take up the next push (out of contact).
            self._push = push
            if push is None:
                d.qpos[probe] = PARK
            else:
                d.qpos[probe] = self._probe_start(push, t)
                self._h = -self.pcfg.gap
            d.qvel[probe] = 0.0
            self.mujoco.mj_forward(self.m, d)
            if push is not None and self.pcfg.gap > 0.0:
                touching = sorted({c[0] for c in self.contacts()})
                if touching:
                    names = ", ".join(self.link_names[j] for j in touching)
                    raise ScenarioError(
                        f"pushes ({push.cfg.link} at {push.cfg.onset:g} s): the probe's start "
                        f"position, {self.pcfg.gap:g} m off the surface, already touches {names}"
                    )
        if push is None:
            d.qfrc_applied[probe] = 0.0
            return
        pc = self.pcfg
        R, pl = self._link_pose(push.link)
        P, dvec, n_out, on_link, speed = push.frame(t, R, pl)
        vel = speed if on_link is None else speed + self._point_velocity(push.link, P)
        # The probe centre when it touches at P; the hand pushes along d
        # from there (the approach runs along the normal).
        rest = P + pc.radius * n_out
        c = push.cfg
        if t < c.onset or t >= c.end:
            dvec = -n_out  # approach and retract along the normal
        x = d.qpos[probe].copy()
        v = d.qvel[probe].copy()
        e = x - rest
        along = float(np.dot(e, dvec))
        F_cmd = push.force(t)
        if pc.stiffness_along == 0.0:
            # A pure force source along the push; the hand moves at its
            # approach speed before the onset and after the end.
            v_ref = vel
            dv = d.qvel[probe] - v_ref
            dv_along = float(np.dot(dv, dvec))
            if c.onset <= t < c.end:
                f_along = F_cmd - self.c_along * dv_along
            elif t < c.onset and along < 0.0:
                f_along = self.c_along * (pc.approach_speed - dv_along)
            elif t >= c.end:
                f_along = -self.c_along * (pc.approach_speed + dv_along)
            else:
                f_along = -self.c_along * dv_along
            across = e - along * dvec
            d.qfrc_applied[probe] = (
                f_along * dvec
                - pc.stiffness_across * across
                - self.c_across * (dv - dv_along * dvec)
            )
            return
        f_spring = pc.stiffness_along * (self._h - along)
        if t < c.onset:
            rate = pc.approach_speed if self._h < 0.0 else 0.0
        elif t < c.end:
            rate = (F_cmd - f_spring) / (pc.stiffness_along * pc.force_time_constant)
            # Not yet touching: the hand still approaches at its speed.
            top = pc.max_speed if self._normal_contacts() else pc.approach_speed
            rate = min(max(rate, -pc.max_speed), top)
        else:
            rate = -pc.approach_speed
        self._h += rate * dt
        if t < c.onset:
            self._h = min(self._h, 0.0)
        across = e - along * dvec
        v_ref = vel
        dv = v - v_ref
        dv_along = float(np.dot(dv, dvec))
        F = (
            f_spring * dvec
            - pc.stiffness_across * across
            - self.c_across * (dv - dv_along * dvec)
            - self.c_along * dv_along * dvec
        )
        d.qfrc_applied[probe] = F

    def _point_velocity(self, j, point):
        """Velocity (base) of the point (base) fixed on link j."""
        jacp = np.zeros((3, self.m.nv))
        self.mujoco.mj_jac(self.m, self.d, jacp, None, point, self.link_body[j])
        return jacp @ self.d.qvel

    # ---- truth -------------------------------------------------------------

    def surface(self, j):
        if j not in self.surfaces:
            self.surfaces[j] = SurfaceQuery(self.robot.mesh(j))
        return self.surfaces[j]

    def contacts(self):
        """MuJoCo's probe contacts now: list of (link, point base (3,),
        force on the robot base (3,) -- MuJoCo's, plus the bristle friction
        at its point --, normal force N)."""
        mj, m, d = self.mujoco, self.m, self.d
        out = []
        f6 = np.zeros(6)
        for i in range(d.ncon):
            con = d.contact[i]
            if con.geom1 == self.probe_geom:
                other, sign = con.geom2, 1.0
            elif con.geom2 == self.probe_geom:
                other, sign = con.geom1, -1.0
            else:
                continue
            if con.exclude != 0 or con.efc_address < 0:
                continue  # within the detection margin but not touching
            mj.mj_contactForce(m, d, i, f6)
            frame = con.frame.reshape(3, 3)  # rows: normal, tangent 1, tangent 2
            # f6 is the force of geom1 on geom2 in the contact frame (the
            # normal points from geom1 to geom2).
            f_on_geom2 = frame.T @ f6[:3]
            f_robot = sign * f_on_geom2
            link = self.body_link[int(m.geom_bodyid[other])]
            out.append((link, con.pos.copy(), f_robot, float(f6[0])))
        for link, (point, f_robot) in self._friction.items():
            # The bristle friction acts at the link's deepest contact point:
            # it belongs to that contact.
            mine = [i for i, c in enumerate(out) if c[0] == link]
            if not mine:
                out.append((link, point.copy(), f_robot.copy(), 0.0))
                continue
            i = min(mine, key=lambda i: np.linalg.norm(out[i][1] - point))
            out[i] = (link, out[i][1], out[i][2] + f_robot, out[i][3])
        return out

    def _normal_contacts(self):
        """{link: (normal force N, contact point base (3,), unit normal from
        the probe into the link (3,))} of MuJoCo's probe contacts now (the
        deepest one per link)."""
        mj, m, d = self.mujoco, self.m, self.d
        out = {}
        f6 = np.zeros(6)
        for i in range(d.ncon):
            con = d.contact[i]
            if con.exclude != 0 or con.efc_address < 0:
                continue
            if con.geom1 == self.probe_geom:
                other, sign = con.geom2, 1.0
            elif con.geom2 == self.probe_geom:
                other, sign = con.geom1, -1.0
            else:
                continue
            link = self.body_link[int(m.geom_bodyid[other])]
            mj.mj_contactForce(m, d, i, f6)
            if link not in out or con.dist < out[link][3]:
                out[link] = (float(f6[0]), con.pos.copy(), sign * con.frame[:3].copy(), con.dist)
        return out

    def _apply_friction(self, fn_prev, dt):
        """The bristle friction for the coming step: sets self._friction
        {link: (point base, force on the robot)} and returns the generalized
        forces (arm, probe). fn_prev: {link: normal force} of the last solve
        (the friction lags the normal force by one step); dt: the step the
        bristle's deflection is integrated over (0 at a sample's re-solve).

        The deflection delta (base frame, in the tangent plane) integrates the
        tangential velocity of the fingertip's material point relative to the
        link's at the contact (the fingertip does not turn), so the contact
        point rolls freely; the force is -k delta - c v_rel, capped at mu f_n,
        where delta is reset to the cap (slip)."""
        mj, m, d = self.mujoco, self.m, self.d
        n = self.n
        arm_q = np.zeros(m.nv)
        probe_f = np.zeros(3)
        self._friction = {}
        if self.mcfg.friction_model != "bristle":
            return arm_q[:n], probe_f
        touching = self._normal_contacts()
        for link in list(self._anchor):
            if link not in touching:
                del self._anchor[link]  # the contact broke: a new one sticks afresh
        mu = self.pcfg.friction
        kt = self.mcfg.tangential_stiffness
        ct = 2.0 * math.sqrt(kt * self.pcfg.mass)
        v = d.qvel[n : n + 3]
        for link, (_, point, normal, _) in touching.items():
            jacp = np.zeros((3, m.nv))
            mj.mj_jac(m, d, jacp, None, point, self.link_body[link])
            vrel = v - jacp @ d.qvel
            vrel -= np.dot(vrel, normal) * normal
            delta = self._anchor.get(link, np.zeros(3)) + vrel * dt
            delta -= np.dot(delta, normal) * normal
            f_probe = -kt * delta - ct * vrel
            limit = mu * max(fn_prev.get(link, 0.0), 0.0)
            mag = np.linalg.norm(f_probe)
            if mag > limit:
                # Slip: the force on the cone, the deflection that holds it.
                f_probe = f_probe * (limit / mag)
                delta = -f_probe / kt
                if dt > 0.0:
                    self._slips += 1
            self._anchor[link] = delta
            f_robot = -f_probe
            qf = np.zeros(m.nv)
            mj.mj_applyFT(m, d, f_robot, np.zeros(3), point, self.link_body[link], qf)
            arm_q += qf
            probe_f += f_probe
            self._friction[link] = (point, f_robot)
        return arm_q[:n], probe_f

    def _normal_forces(self):
        return {link: v[0] for link, v in self._normal_contacts().items()}

    def link_contacts(self, weight=1.0):
        """The probe contacts now in link coordinates: list of (link, point
        link frame (3,), force on the robot in the base frame (3,), normal
        force N, weight)."""
        out = []
        for link, p, f, fn in self.contacts():
            R, o = self._link_pose(link)
            out.append((link, R.T @ (p - o), f, fn, weight))
        return out

    def truth(self, items, raw_items):
        """The truth of a sample from contacts gathered over it (items, each
        with a weight: the share of the sample period it acted over) and the
        individual contacts to report (raw_items, the last step's).

        Per touched link: dict(link_index, link_name, point_link, point_base,
        force_base (the weighted sum), spread, count); the centre of pressure
        weighs the points by normal force x weight and is projected onto the
        STL surface. raw: dicts of the individual contacts, with their
        distance from the STL surface (recorded for surface_report)."""
        per_link = {}
        for link, p_L, f, fn, w in items:
            per_link.setdefault(link, []).append((p_L, f, fn, w))
        out, raw = [], []
        for link, group in sorted(per_link.items()):
            R, o = self._link_pose(link)
            pts = np.array([g[0] for g in group])
            fs = np.array([g[1] * g[3] for g in group])
            wn = np.array([max(g[2], 0.0) * g[3] for g in group])
            w = wn / wn.sum() if wn.sum() > 0.0 else np.full(len(group), 1.0 / len(group))
            cop = w @ pts
            surf = self.surface(link)
            cop_L, _, _ = surf.closest(cop)
            spread = float(np.sqrt(w @ np.sum((pts - cop) ** 2, axis=1)))
            out.append(
                {
                    "link_index": link,
                    "link_name": self.link_names[link],
                    "point_link": cop_L,
                    "point_base": o + R @ cop_L,
                    "force_base": fs.sum(axis=0),
                    "spread": spread,
                    "count": sum(1 for r in raw_items if r[0] == link),
                }
            )
        for link, p_L, f, _, _ in raw_items:
            R, o = self._link_pose(link)
            _, _, dist = self.surface(link).closest(p_L)
            self.surface_distances.append(dist)
            raw.append(
                {
                    "link_index": link,
                    "link_name": self.link_names[link],
                    "point_link": p_L,
                    "point_base": o + R @ p_L,
                    "force_base": f,
                    "distance": dist,
                }
            )
        self.max_contacts = max(self.max_contacts, len(raw))
        return out, raw

    def surface_report(self):
        """{"contacts": n, "max_mm", "p99_mm", "over": count beyond
        SURFACE_TOLERANCE, "geometry": convex | hull}."""
        dist = np.asarray(self.surface_distances)
        return {
            "contacts": int(dist.size),
            "max_mm": float(dist.max() * 1e3) if dist.size else 0.0,
            "p99_mm": float(np.percentile(dist, 99) * 1e3) if dist.size else 0.0,
            "over": int(np.count_nonzero(dist > SURFACE_TOLERANCE)),
            "geometry": self.geometry,
        }

    # ---- running -----------------------------------------------------------

    def friction(self, v):
        """The plant's joint friction (size n), N m, as plant.Plant.friction."""
        if not self._has_friction:
            return np.zeros(self.n)
        return self.viscous * v + self.coulomb * np.tanh(v / self.coulomb_smoothing)

    def torque_bias(self, t):
        return self.bias + self.bias_drift * t

    def reset(self):
        """The arm at q_d(0) at rest, the probe parked."""
        mj = self.mujoco
        mj.mj_resetData(self.m, self.d)
        self.d.qpos[: self.n] = self.trajectory.evaluate(0.0)[0]
        self.d.qpos[self.n : self.n + 3] = PARK
        self._push = None
        self._h = 0.0
        self._anchor = {}  # link -> bristle deflection (base frame), m
        self._friction = {}
        self._fn = {}
        self._slips = 0  # steps that slipped
        mj.mj_forward(self.m, self.d)

    def samples(self):
        """Yield a sim.Sample per sample period, with the MuJoCo truth."""
        from contact_tools.sim import Sample, measurement_noise

        sc = self.scenario
        meas = sc.measurement
        n, k_total = self.n, self.num_samples
        tau_noise, vel_noise = measurement_noise(sc, n, k_total)
        quantum = meas.position_quantum
        feedback_true = sc.controller.feedback == "true"
        mj, m, d = self.mujoco, self.m, self.d
        self.reset()
        arm = slice(0, n)
        probe = slice(n, n + 3)
        bristle = self.mcfg.friction_model == "bristle"
        # What the steps since the last sample gathered (self.average).
        acc_items, acc_last = [], []
        acc_ext, acc_fric, acc_cmd = np.zeros(n), np.zeros(n), np.zeros(n)
        v_prev = d.qvel[arm].copy()
        for k in range(k_total):
            t = k * self.dt
            q = d.qpos[arm].copy()
            v = d.qvel[arm].copy()
            q_meas = np.round(q / quantum) * quantum if quantum > 0 else q
            v_meas = v + vel_noise[k]
            if feedback_true:
                tau_cmd = self.controller.torque(t, q, v)
            else:
                tau_cmd = self.controller.torque(t, q_meas, v_meas)
            d.qfrc_applied[arm] = tau_cmd - self.friction(v)
            self._probe_force(t, 0.0)
            mj.mj_forward(m, d)
            if bristle:
                fa, fp = self._apply_friction(self._fn, 0.0)
                d.qfrc_applied[arm] += fa
                d.qfrc_applied[probe] += fp
                mj.mj_forward(m, d)
                self._fn = self._normal_forces()
            qdd = d.qacc[arm].copy()
            now = self.link_contacts()
            if self.average and k > 0:
                # What the arm felt over the last sample period: the contacts
                # of its steps, weighted by step; the link-side torque as a
                # 1-ms boxcar (B times the mean acceleration).
                items, raw_items = acc_items, acc_last
                tau_ext = acc_ext / self.num_substeps
                tau_sensor = (
                    acc_cmd - acc_fric / self.num_substeps - self.rotor * (v - v_prev) / self.dt
                )
            else:
                items, raw_items = now, now
                tau_ext = d.qfrc_constraint[arm].copy()
                tau_sensor = tau_cmd - self.friction(v) - self.rotor * qdd
            tau_meas = tau_sensor + tau_noise[k] + self.torque_bias(t)
            truth, raw = self.truth(items, raw_items)
            if truth:
                force_base, point_base = truth[0]["force_base"], truth[0]["point_base"]
            else:
                force_base, point_base = np.zeros(3), np.zeros(3)
            sample = Sample(
                index=k,
                t=t,
                q=q_meas.copy(),
                v=v_meas,
                tau_meas=tau_meas,
                q_true=q,
                v_true=v,
                q_des=self.trajectory.evaluate(t)[0],
                tau_cmd=tau_cmd,
                tau_ext=tau_ext,
                force_base=np.asarray(force_base),
                point_base=np.asarray(point_base),
                qdd_true=qdd,
                tau_sensor=tau_sensor,
                truth_contacts=truth,
                raw_contacts=raw,
            )
            yield sample
            if k + 1 < k_total:
                acc_items, acc_last = [], []
                acc_ext = np.zeros(n)
                acc_fric = np.zeros(n)
                acc_cmd, v_prev = tau_cmd, v
                w = 1.0 / self.num_substeps
                for s in range(self.num_substeps):
                    ts = t + s * self.h
                    fric = self.friction(d.qvel[arm])
                    d.qfrc_applied[arm] = tau_cmd - fric
                    self._probe_force(ts, self.h)
                    mj.mj_step1(m, d)
                    if bristle:
                        fa, fp = self._apply_friction(self._fn, self.h)
                        d.qfrc_applied[arm] += fa
                        d.qfrc_applied[probe] += fp
                    mj.mj_step2(m, d)
                    if bristle:
                        self._fn = self._normal_forces()
                    if self.average:
                        # mj_step's contacts and poses are those of the state
                        # it stepped from: the forces that acted over the step.
                        step = self.link_contacts(w)
                        acc_items += step
                        acc_last = step or acc_last
                        acc_ext += d.qfrc_constraint[arm]
                        acc_fric += fric
