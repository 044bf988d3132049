"""The tools' view of the robot: the URDF's links and their surface meshes.

One loader for every tool (contact-plot, the simulator's contact force,
benchmarks), on Pinocchio's URDF and geometry loading (meshes read through
coal/assimp), with the rules of the C++ loader (core/src/robot_model.cpp),
so that both sides see the same triangles on every link:

* a link's surface is its collision geometry (meshes and box, cylinder,
  sphere primitives, tessellated as core/src/mesh_reader.cpp does); its
  visual geometry only when it has no collision element (or the other way
  round with ``geometry="visual"``, the config's ``robot.geometry``);
* mesh files in STL, OBJ, DAE, glTF/GLB, PLY (read through coal's assimp
  loader), with the C++ conventions: a DAE's ``<unit>`` and ``<up_axis>``
  apply, glTF's Y up becomes Z up;
* the estimated chain runs from the root to the tip link (``tip_link``,
  default the single leaf of the revolute chain); every other joint is
  locked (Pinocchio's buildReducedModel) at its ``fixed_positions`` value
  (default 0) and its links are folded into their parent, as are links
  hanging by fixed joints; massless links without geometry are dropped;
* a mesh's scale and its element's origin are applied;
* mesh file names: ``package://PKG/REST`` is REST in the folder the package
  map gives PKG (a contactd config's ``robot.packages``, see
  `packages_from_config`), else in PKG under a folder of $ROS_PACKAGE_PATH,
  else an error; ``file://PATH`` is PATH; a relative name is relative to
  the URDF's folder.

Link indices are those of the estimator's messages: 1..n are the moving
links from the root (Pinocchio's joint ids on a serial chain), 0 is the
root link with what is fixed to it.
"""

import functools
import os
import pathlib
import xml.etree.ElementTree as ET

import numpy as np

#: As core/include/contact/mesh_reader.hpp.
CIRCLE_SEGMENTS = 32
SPHERE_STACKS = 16
MESH_FORMATS = {
    ".stl": "STL",
    ".obj": "OBJ",
    ".dae": "DAE",
    ".gltf": "glTF",
    ".glb": "GLB",
    ".ply": "PLY",
}

#: The reference robot's URDF, relative to the repository root.
DEFAULT_URDF = pathlib.Path("config") / "lwr4plus" / "lwr4plus.urdf"


class ModelError(ValueError):
    """A URDF, mesh or link that cannot be used."""


def find_urdf(explicit=None):
    """The URDF path: explicit, else $CONTACT_ROOT/<default>, else the
    repository holding this package, else ./<default>."""
    if explicit:
        return pathlib.Path(explicit)
    roots = []
    if os.environ.get("CONTACT_ROOT"):
        roots.append(pathlib.Path(os.environ["CONTACT_ROOT"]))
    roots.append(pathlib.Path(__file__).resolve().parents[2])
    roots.append(pathlib.Path.cwd())
    for root in roots:
        if (root / DEFAULT_URDF).is_file():
            return root / DEFAULT_URDF
    return roots[0] / DEFAULT_URDF


def packages_from_config(config_path):
    """(URDF path, package map) of a contactd config file: robot.urdf and
    robot.packages, relative paths taken from the config's folder."""
    import yaml

    config_path = pathlib.Path(config_path)
    try:
        robot = (yaml.safe_load(config_path.read_text()) or {}).get("robot") or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ModelError(f"{config_path}: {exc}") from exc
    base = config_path.parent
    urdf = robot.get("urdf")
    packages = robot.get("packages") or {}
    if not isinstance(packages, dict):
        raise ModelError(f"{config_path}: robot.packages must map package names to folders")
    return (
        (base / urdf) if urdf else None,
        {str(k): str(base / v) for k, v in packages.items()},
    )


def resolve_mesh(urdf_path, link, filename, packages=None):
    """Absolute path of a URDF mesh file name (the C++ loader's rules)."""
    urdf_path = pathlib.Path(urdf_path)
    packages = packages or {}
    where = f"{urdf_path}: link '{link}' mesh '{filename}'"
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        if "/" not in rest:
            raise ModelError(f"{where}: package URI has no path")
        pkg, rel = rest.split("/", 1)
        candidate = None
        if pkg in packages:
            candidate = pathlib.Path(packages[pkg]) / rel
        else:
            for folder in os.environ.get("ROS_PACKAGE_PATH", "").split(":"):
                if folder and (pathlib.Path(folder) / pkg / rel).exists():
                    candidate = pathlib.Path(folder) / pkg / rel
                    break
        if candidate is None:
            raise ModelError(
                f"{where}: package '{pkg}' is not in the package map or ROS_PACKAGE_PATH"
            )
    elif filename.startswith("file://"):
        candidate = pathlib.Path(filename[len("file://") :])
    else:
        candidate = pathlib.Path(filename)
        if not candidate.is_absolute():
            candidate = urdf_path.parent / candidate
    if not candidate.is_file():
        raise ModelError(f"{where}: file not found: {candidate}")
    return pathlib.Path(os.path.normpath(candidate.absolute()))


def _wind_outward(v, f):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) < 0
    f[flip] = f[flip][:, [0, 2, 1]]
    return v[f]


def box_triangles(size):
    """(12, 3, 3) triangles of a box of full sizes `size` on the origin."""
    h = 0.5 * np.asarray(size, float)
    v = (
        np.array(
            [[(1 if i & 1 else -1), (1 if i & 2 else -1), (1 if i & 4 else -1)] for i in range(8)]
        )
        * h
    )
    f = np.array(
        [[0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5]]
    )  # fmt: skip
    return _wind_outward(v, f)


def cylinder_triangles(radius, length):
    """Triangles of a cylinder along z on the origin (as the C++)."""
    n, h = CIRCLE_SEGMENTS, 0.5 * length
    a = 2 * np.pi * np.arange(n) / n
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    v = np.concatenate(
        [[[0, 0, -h], [0, 0, h]], np.c_[ring, np.full(n, -h)], np.c_[ring, np.full(n, h)]]
    )
    f = []
    for k in range(n):
        b0, b1, t0, t1 = 2 + k, 2 + (k + 1) % n, 2 + n + k, 2 + n + (k + 1) % n
        f += [[0, b1, b0], [1, t0, t1], [b0, b1, t1], [b0, t1, t0]]
    return _wind_outward(v, np.array(f))


def sphere_triangles(radius):
    """Triangles of a UV sphere on the origin (as the C++)."""
    n, s = CIRCLE_SEGMENTS, SPHERE_STACKS
    v = [[0, 0, radius], [0, 0, -radius]]
    for j in range(1, s):
        th = np.pi * j / s
        for k in range(n):
            a = 2 * np.pi * k / n
            v.append(
                [
                    radius * np.sin(th) * np.cos(a),
                    radius * np.sin(th) * np.sin(a),
                    radius * np.cos(th),
                ]
            )

    def ring(j, k):
        return 2 + (j - 1) * n + k % n

    f = []
    for k in range(n):
        f += [[0, ring(1, k), ring(1, k + 1)], [1, ring(s - 1, k + 1), ring(s - 1, k)]]
        for j in range(1, s - 1):
            f += [
                [ring(j, k), ring(j + 1, k), ring(j + 1, k + 1)],
                [ring(j, k), ring(j + 1, k + 1), ring(j, k + 1)],
            ]
    return _wind_outward(np.array(v, float), np.array(f))


def _dae_convention(path):
    """(unit in m, 3x3 rotation to Z up) of a COLLADA file."""
    unit, up = 1.0, "Y_UP"
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"DAE file '{path}': cannot read it: {exc}") from exc
    for el in root.iter():
        tag = el.tag.rsplit("}", 1)[-1]
        if tag == "unit" and el.get("meter"):
            unit = float(el.get("meter"))
        elif tag == "up_axis" and el.text:
            up = el.text.strip()
    rot = {
        "Z_UP": np.eye(3),
        "Y_UP": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float),
        "X_UP": np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], float),
    }[up]
    return unit, rot


def read_mesh(path):
    """Triangles (t, 3, 3) of a mesh file in the C++ loader's conventions."""
    import coal

    path = pathlib.Path(path)
    fmt = MESH_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ModelError(f"mesh file '{path}': unknown mesh format '{path.suffix}'")
    try:
        g = coal.MeshLoader().load(str(path), np.ones(3))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{fmt} file '{path}': {exc}") from exc
    v = np.asarray(g.vertices(), dtype=float)
    f = np.array(
        [[g.tri_indices(i)[k] for k in range(3)] for i in range(g.num_tris)], dtype=np.int64
    )
    # coal leaves out assimp's root node transform, where assimp puts a DAE's
    # unit and up axis: apply them here; glTF is Y up.
    if fmt == "DAE":
        unit, rot = _dae_convention(path)
        v = unit * v @ rot.T
    elif fmt in ("glTF", "GLB"):
        v = v @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float).T
    return v[f] if len(f) else np.zeros((0, 3, 3))


def _choose_geometry(link, geometry):
    """The link's elements that make its surface: the preferred tag's, else the other's."""
    order = ("visual", "collision") if geometry == "visual" else ("collision", "visual")
    for tag in order:
        chosen = [
            e
            for e in link.findall(tag)
            if e.find("geometry") is not None and len(e.find("geometry"))
        ]
        if chosen:
            return chosen
    return []


def _surface_urdf(urdf_path, packages, geometry="collision"):
    """The URDF text with every link's surface geometry (see _choose_geometry)
    as its only collision elements, mesh file names absolute."""
    try:
        root = ET.parse(urdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"{urdf_path}: cannot read the URDF: {exc}") from exc
    for link in root.findall("link"):
        chosen = _choose_geometry(link, geometry)
        for tag in ("collision", "visual"):
            for element in link.findall(tag):
                link.remove(element)
        for element in chosen:
            element.tag = "collision"
            mesh = element.find("geometry/mesh")
            if mesh is not None:
                mesh.set(
                    "filename",
                    str(
                        resolve_mesh(
                            urdf_path, link.get("name"), mesh.get("filename", ""), packages
                        )
                    ),
                )
            link.append(element)
    return ET.tostring(root, encoding="unicode")


def select_chain(urdf_path, tip_link=None):
    """The C++ loader's chain rules on the URDF's XML: (tip link, links from
    the root to it, joints off it {name: (type, parent, child)}, dropped
    dummy joints {name: (type, parent, child)})."""
    try:
        root = ET.parse(urdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"{urdf_path}: cannot read the URDF: {exc}") from exc
    links = {lk.get("name"): lk for lk in root.findall("link")}
    joints = {}
    children = {name: [] for name in links}
    parent_of = {}
    for j in root.findall("joint"):
        parent, child = j.find("parent").get("link"), j.find("child").get("link")
        joints[j.get("name")] = (j.get("type"), parent, child)
        children.setdefault(parent, []).append(j.get("name"))
        parent_of[child] = j.get("name")
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        raise ModelError(f"{urdf_path}: {len(roots)} root links")

    def empty(name):
        lk = links[name]
        inertial = lk.find("inertial/mass")
        if name == tip_link or (inertial is not None and float(inertial.get("value", 0)) != 0.0):
            return False
        if lk.find("collision") is not None or lk.find("visual") is not None:
            return False
        return all(empty(joints[j][2]) for j in children.get(name, []))

    dropped = {}

    def find_dummies(name):
        for j in children.get(name, []):
            if joints[j][0] != "fixed" and empty(joints[j][2]):
                dropped[j] = joints[j]
            else:
                find_dummies(joints[j][2])

    find_dummies(roots[0])

    def revolute(j):
        return joints[j][0] in ("revolute", "continuous")

    def revolute_below(name):
        return any(
            revolute(j) or revolute_below(joints[j][2])
            for j in children.get(name, [])
            if j not in dropped
        )

    if not tip_link:
        leaves = []

        def walk(name):
            for j in children.get(name, []):
                if j in dropped:
                    continue
                if revolute(j) and not revolute_below(joints[j][2]):
                    leaves.append(joints[j][2])
                walk(joints[j][2])

        walk(roots[0])
        if len(leaves) != 1:
            raise ModelError(
                f"{urdf_path}: the moving chain has {len(leaves)} leaves {leaves}: name the tip"
            )
        tip_link = leaves[0]
    if tip_link not in links:
        raise ModelError(f"{urdf_path}: tip_link '{tip_link}' is not a link of the URDF")
    path = [tip_link]
    while path[-1] in parent_of:
        path.append(joints[parent_of[path[-1]]][1])
    on_path = set(path)
    off = {
        name: j
        for name, j in joints.items()
        if name not in dropped and j[2] not in on_path and j[0] != "fixed"
    }
    return tip_link, on_path, off, dropped


class Robot:
    """A URDF's kinematic model (Pinocchio) and link surfaces.

    Attributes:
        urdf: the URDF path.
        model: pin.Model (joints 1..n: the moving links).
        link_names: link_names[i] is the URDF name of link i (0: the root).
    """

    def __init__(
        self, urdf, packages=None, geometry="collision", tip_link=None, fixed_positions=None
    ):
        import coal
        import pinocchio as pin

        self.urdf = pathlib.Path(urdf)
        self.packages = dict(packages or {})
        if geometry not in ("collision", "visual"):
            raise ModelError(f"geometry must be collision or visual, got {geometry!r}")
        fixed_positions = dict(fixed_positions or {})
        self.tip_link, on_path, off, dropped = select_chain(self.urdf, tip_link)
        try:
            full = pin.buildModelFromUrdf(str(self.urdf))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{self.urdf}: {exc}") from exc
        text = _surface_urdf(self.urdf, self.packages, geometry)
        try:
            geom = pin.buildGeomFromUrdfString(full, text, pin.COLLISION)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{self.urdf}: {exc}") from exc
        # Lock every movable joint off the chain at its fixed position.
        lock = [n for n, j in {**off, **dropped}.items() if j[0] != "fixed"]
        unknown = set(fixed_positions) - set(off)
        if unknown:
            raise ModelError(
                f"{self.urdf}: fixed_positions names {sorted(unknown)}, not joints off the chain"
            )
        q = pin.neutral(full)
        for name in lock:
            jid = full.getJointId(name)
            i, value = full.joints[jid].idx_q, float(fixed_positions.get(name, 0.0))
            if full.joints[jid].nq == 2:  # continuous: cos, sin
                q[i : i + 2] = np.cos(value), np.sin(value)
            else:
                q[i] = value
        self.folded = [f"{n} ({off[n][0]}) at {fixed_positions.get(n, 0.0):g}" for n in off]
        self.dropped = [f"{dropped[n][2]} (joint {n})" for n in dropped]
        if lock:
            self.model, geom = pin.buildReducedModel(
                full, geom, [full.getJointId(n) for n in lock], q
            )
        else:
            self.model = full
        names = [self.model.names[j] for j in range(self.model.njoints)]
        self.link_names = []
        for j, joint_name in enumerate(names):
            # The link of joint j is the body frame whose parent frame is
            # the joint (the URDF child link); for the universe, the root.
            body = [
                f.name
                for f in self.model.frames
                if f.type == pin.FrameType.BODY
                and f.parentJoint == j
                and (j == 0 or self.model.frames[f.parentFrame].name == joint_name)
            ]
            self.link_names.append(body[0] if body else joint_name)
        per_link = [[] for _ in range(self.model.njoints)]
        files = [[] for _ in range(self.model.njoints)]
        for obj in geom.geometryObjects:
            g = obj.geometry
            if isinstance(g, coal.Box):
                tri = box_triangles(2 * np.asarray(g.halfSide))
            elif isinstance(g, coal.Cylinder):
                tri = cylinder_triangles(g.radius, 2 * g.halfLength)
            elif isinstance(g, coal.Sphere):
                tri = sphere_triangles(g.radius)
            elif hasattr(g, "num_tris"):
                tri = read_mesh(obj.meshPath) * np.asarray(obj.meshScale)
                files[obj.parentJoint].append(pathlib.Path(obj.meshPath))
            else:
                raise ModelError(
                    f"{self.urdf}: {obj.name}: geometry {type(g).__name__} is not supported"
                )
            area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
            tri = tri[area > 0]  # as the C++: a triangle of zero area has no normal
            R, p = obj.placement.rotation, obj.placement.translation
            per_link[obj.parentJoint].append(tri @ R.T + p)
        self._triangles = [np.concatenate(t) if t else np.zeros((0, 3, 3)) for t in per_link]
        self.mesh_files = files

    @property
    def num_links(self):
        """Number of moving links."""
        return self.model.njoints - 1

    def link_index(self, link):
        """Index of a link given by index or URDF name (a moving link or
        the root)."""
        if isinstance(link, (int, np.integer)):
            if not 0 <= int(link) < len(self.link_names):
                raise ModelError(f"{self.urdf}: no link {int(link)}")
            return int(link)
        if link in self.link_names:
            return self.link_names.index(link)
        if self.model.existFrame(link):
            frame = self.model.frames[self.model.getFrameId(link)]
            raise ModelError(
                f"{self.urdf}: link {link!r} is fixed to "
                f"{self.link_names[frame.parentJoint]!r}; its mesh is part of that link"
            )
        raise ModelError(f"{self.urdf}: no link named {link!r}")

    def triangles(self, link):
        """Triangles (t, 3, 3) of a link's surface in its frame, m
        (t may be 0: a link without meshes)."""
        return self._triangles[self.link_index(link)]

    def mesh(self, link):
        """The link's surface as a plant_mesh.TriangleMesh."""
        from contact_tools.plant_mesh import TriangleMesh

        tri = self.triangles(link)
        if len(tri) == 0:
            raise ModelError(f"{self.urdf}: link {link!r} has no mesh geometry")
        return TriangleMesh(tri)

    def surface_stats(self, link):
        """{"triangles": count, "area": m^2, "lo": (3,), "hi": (3,)} of a
        link's surface (the bounding box in the link frame; None without
        triangles)."""
        tri = self.triangles(link)
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        pts = tri.reshape(-1, 3)
        return {
            "triangles": len(tri),
            "area": float(area.sum()),
            "lo": pts.min(axis=0) if len(pts) else None,
            "hi": pts.max(axis=0) if len(pts) else None,
        }


@functools.lru_cache(maxsize=8)
def _cached(urdf, packages):
    return Robot(urdf, dict(packages))


def load_robot(urdf=None, packages=None):
    """The Robot of a URDF (default `find_urdf()`), cached per process."""
    path = pathlib.Path(find_urdf(urdf)).resolve()
    return _cached(str(path), tuple(sorted((packages or {}).items())))
