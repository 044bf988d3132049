"""The tools' view of the robot: the URDF's links and their surface meshes.

One loader for every tool (contact-plot, the simulator's contact force,
benchmarks), on Pinocchio's URDF and geometry loading (meshes read through
coal/assimp), with the rules of the C++ loader (core/src/robot_model.cpp),
so that both sides see the same triangles on every link:

* a link's surface is its collision meshes; its visual meshes only when it
  has no collision mesh; primitive shapes (box, cylinder, ...) are ignored;
* links hanging from a moving link by fixed joints are folded into it:
  their meshes join its surface, in its frame;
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


def _surface_urdf(urdf_path, packages):
    """The URDF text with every link's surface meshes (collision, else
    visual) as its only collision elements, mesh file names absolute."""
    try:
        root = ET.parse(urdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"{urdf_path}: cannot read the URDF: {exc}") from exc
    for link in root.findall("link"):
        chosen = []
        for tag in ("collision", "visual"):
            for element in link.findall(tag):
                mesh = element.find("geometry/mesh")
                if mesh is not None:
                    chosen.append(element)
            if chosen:
                break
        for tag in ("collision", "visual"):
            for element in link.findall(tag):
                link.remove(element)
        for element in chosen:
            element.tag = "collision"
            mesh = element.find("geometry/mesh")
            mesh.set(
                "filename",
                str(resolve_mesh(urdf_path, link.get("name"), mesh.get("filename", ""), packages)),
            )
            link.append(element)
    return ET.tostring(root, encoding="unicode")


class Robot:
    """A URDF's kinematic model (Pinocchio) and link surfaces.

    Attributes:
        urdf: the URDF path.
        model: pin.Model (joints 1..n: the moving links).
        link_names: link_names[i] is the URDF name of link i (0: the root).
    """

    def __init__(self, urdf, packages=None):
        import pinocchio as pin

        self.urdf = pathlib.Path(urdf)
        self.packages = dict(packages or {})
        try:
            self.model = pin.buildModelFromUrdf(str(self.urdf))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{self.urdf}: {exc}") from exc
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
        text = _surface_urdf(self.urdf, self.packages)
        try:
            geom = pin.buildGeomFromUrdfString(self.model, text, pin.COLLISION)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{self.urdf}: {exc}") from exc
        per_link = [[] for _ in range(self.model.njoints)]
        files = [[] for _ in range(self.model.njoints)]
        for obj in geom.geometryObjects:
            g = obj.geometry
            if not hasattr(g, "num_tris") or g.num_tris == 0:
                continue
            vertices = np.asarray(g.vertices(), dtype=float)
            index = np.array(
                [[g.tri_indices(i)[k] for k in range(3)] for i in range(g.num_tris)],
                dtype=np.int64,
            )
            R, p = obj.placement.rotation, obj.placement.translation
            per_link[obj.parentJoint].append(vertices[index] @ R.T + p)
            files[obj.parentJoint].append(pathlib.Path(obj.meshPath))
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
        triangles). Triangles of zero area count, as in the meshes."""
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
