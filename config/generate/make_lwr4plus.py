#!/usr/bin/env python3
"""Generate the reference KUKA LWR4+ model: one closed STL mesh per link and the URDF.

Everything in config/lwr4plus/ is written by this script, so the model can be
rebuilt and audited from the repository:

    python3 config/generate/make_lwr4plus.py            # writes config/lwr4plus/
    python3 config/generate/make_lwr4plus.py --check    # fails if the files differ
    python3 config/generate/make_lwr4plus.py --convex [--check]   # also the convex pieces

--convex also writes config/lwr4plus/convex/: each link as the convex
primitives its solid is the union of (cylinders, spheres, the clipped wrist
sphere), one STL each, for physics engines that collide convex hulls
(MuJoCo: contact_tools.plant_mujoco). A single hull of a housing stands up
to 33 mm off its surface; the pieces' outer faces are the STL surface.

Geometry follows ../shared/lwr4plus-facts.md (link frames, extents, shapes):
links 1-5 are cylinders of radius 0.06 m about their own z axis with a
housing around the next joint's axis; link 6 is a wrist sphere of radius
0.071 m clipped at its flanges; link 7 is the flange disc.  The solids are
unions built with manifold3d (robust booleans, watertight result).

Inertial parameters are a documented model assumption: the vendor publishes
none.  Each link is a uniform-density solid of its own mesh, scaled to the
mass below, so the inertia is physically consistent (positive definite, the
triangle inequality holds) by construction.  Needs: numpy, manifold3d, trimesh.
"""

import argparse
import filecmp
import os
import struct
import sys
import tempfile

import manifold3d as m3d
import numpy as np
import trimesh

SEGMENTS = 96  # facets around a cylinder or sphere
R = 0.06  # link 1-5 housing radius, m
BULGE = 0.094  # how far a joint housing reaches along +-y, m

# Joint origins along the parent's z axis and axes, from the facts sheet.
JOINTS = [
    # name, parent, child, z offset, axis, limit deg, effort N m, velocity deg/s
    ("lwr_joint_1", "lwr_base", "lwr_link_1", 0.11, (0, 0, 1), 170, 176, 110),
    ("lwr_joint_2", "lwr_link_1", "lwr_link_2", 0.2005, (0, -1, 0), 120, 176, 110),
    ("lwr_joint_3", "lwr_link_2", "lwr_link_3", 0.20, (0, 0, 1), 170, 100, 128),
    ("lwr_joint_4", "lwr_link_3", "lwr_link_4", 0.20, (0, 1, 0), 120, 100, 128),
    ("lwr_joint_5", "lwr_link_4", "lwr_link_5", 0.20, (0, 0, 1), 170, 100, 204),
    ("lwr_joint_6", "lwr_link_5", "lwr_link_6", 0.19, (0, -1, 0), 120, 38, 184),
    ("lwr_joint_7", "lwr_link_6", "lwr_link_7", 0.078, (0, 0, 1), 170, 38, 184),
]

# Link masses, kg (assumption: 2-3 kg for links 1-5, 1.5 kg link 6, 0.3 kg link 7).
MASSES = {
    "lwr_base": 2.0,
    "lwr_link_1": 2.7,
    "lwr_link_2": 2.7,
    "lwr_link_3": 2.5,
    "lwr_link_4": 2.5,
    "lwr_link_5": 2.0,
    "lwr_link_6": 1.5,
    "lwr_link_7": 0.3,
}


def zcyl(r, z0, z1):
    """Cylinder of radius r along z from z0 to z1."""
    return m3d.Manifold.cylinder(z1 - z0, r, r, SEGMENTS).translate((0, 0, z0))


def ycyl(r, y0, y1, z):
    """Cylinder of radius r along y from y0 to y1, axis at height z."""
    c = m3d.Manifold.cylinder(y1 - y0, r, r, SEGMENTS)  # along +z from 0
    c = c.rotate((-90, 0, 0))  # +z -> +y
    return c.translate((0, y0, z))


def sphere(r, centre):
    return m3d.Manifold.sphere(r, SEGMENTS).translate(centre)


def column_link(z_next, side):
    """Links 1, 3, 5 (convex pieces): a cylinder from z = -0.008 up to the next
    joint's axis at z_next, a dome there, and the housing around that axis
    bulging to `side` y."""
    # Created in the union's order: manifold3d's output depends on it.
    parts = [zcyl(R, -0.008, z_next), sphere(R, (0, 0, z_next))]
    parts.append(ycyl(R, 0.0, BULGE, z_next) if side > 0 else ycyl(R, -BULGE, 0.0, z_next))
    return parts


def elbow_link(z_top, side):
    """Links 2, 4 (convex pieces): the housing around the joint axis (y) at the
    origin, bulging to `side` y, and a cylinder up to z_top under the next joint."""
    parts = [sphere(R, (0, 0, 0)), zcyl(R, 0.0, z_top)]
    parts.append(ycyl(R, 0.0, BULGE, 0.0) if side > 0 else ycyl(R, -BULGE, 0.0, 0.0))
    return parts


def wrist_link():
    """Link 6 (convex pieces): a sphere r 0.071 about the wrist centre, cut flat
    at the link-7 flange (z = 0.057) and at +y 0.056, with the joint-6 housing
    to -y 0.080."""
    s = sphere(0.071, (0, 0, 0))
    box = m3d.Manifold.cube((0.2, 0.2, 0.2), True).translate((0, 0.056 - 0.1, 0.057 - 0.1))
    return [s ^ box, ycyl(0.057, -0.080, 0.0, 0.0)]


def pieces():
    """Every link as a list of convex solids whose union is the link."""
    return {
        "lwr_base": [zcyl(0.081, 0.0, 0.102)],
        "lwr_link_1": column_link(0.2005, +1),
        "lwr_link_2": elbow_link(0.192, -1),
        "lwr_link_3": column_link(0.20, -1),
        "lwr_link_4": elbow_link(0.192, +1),
        "lwr_link_5": column_link(0.19, +1),
        "lwr_link_6": wrist_link(),
        "lwr_link_7": [zcyl(0.04, -0.031, 0.0)],
    }


def primitive_specs():
    """The pieces as exact primitives, where a piece is one (the same order as
    pieces()): ("cylinder", r, from xyz, to xyz), ("sphere", r, centre xyz) or
    ("mesh",) for a piece that is no primitive (the clipped wrist sphere).
    The STL facets lie within r (1 - cos(pi / SEGMENTS)) of these surfaces."""

    def column(z_next, side):
        y = BULGE if side > 0 else -BULGE
        return [
            ("cylinder", R, (0, 0, -0.008), (0, 0, z_next)),
            ("sphere", R, (0, 0, z_next)),
            ("cylinder", R, (0, 0, z_next), (0, y, z_next)),
        ]

    def elbow(z_top, side):
        y = BULGE if side > 0 else -BULGE
        return [
            ("sphere", R, (0, 0, 0)),
            ("cylinder", R, (0, 0, 0), (0, 0, z_top)),
            ("cylinder", R, (0, 0, 0), (0, y, 0)),
        ]

    return {
        "lwr_base": [("cylinder", 0.081, (0, 0, 0), (0, 0, 0.102))],
        "lwr_link_1": column(0.2005, +1),
        "lwr_link_2": elbow(0.192, -1),
        "lwr_link_3": column(0.20, -1),
        "lwr_link_4": elbow(0.192, +1),
        "lwr_link_5": column(0.19, +1),
        "lwr_link_6": [("mesh",), ("cylinder", 0.057, (0, -0.080, 0), (0, 0, 0))],
        "lwr_link_7": [("cylinder", 0.04, (0, 0, -0.031), (0, 0, 0))],
    }


def union(parts):
    body = parts[0]
    for part in parts[1:]:
        body += part
    return body


def solids():
    return {link: union(parts) for link, parts in pieces().items()}


def to_trimesh(solid):
    mesh = solid.to_mesh()
    tm = trimesh.Trimesh(
        vertices=np.asarray(mesh.vert_properties)[:, :3],
        faces=np.asarray(mesh.tri_verts),
        process=True,
    )
    if not tm.is_watertight or not tm.is_winding_consistent or tm.volume <= 0:
        raise RuntimeError("generated mesh is not a closed, outward-oriented solid")
    return tm


def write_binary_stl(path, tm, name):
    """Binary STL: 80-byte header, uint32 count, then 50 bytes a triangle.
    Written by hand (no timestamp) so the output is byte-reproducible."""
    header = ("LWR4+ reference model: %s (make_lwr4plus.py)" % name).encode()[:80]
    with open(path, "wb") as f:
        f.write(header.ljust(80, b" "))
        f.write(struct.pack("<I", len(tm.faces)))
        tri = tm.vertices[tm.faces]
        normals = tm.face_normals
        for n, t in zip(normals, tri):
            f.write(struct.pack("<12fH", *n, *t[0], *t[1], *t[2], 0))


def inertial(tm, mass):
    """Centre of mass and inertia about it (link frame) of a uniform solid."""
    scale = mass / tm.volume  # density
    com = tm.center_mass
    inertia = tm.moment_inertia * scale  # about com, axes of the link frame
    return com, inertia


def clean(x):
    """Round away the ~1e-18 noise of the volume integrals so the URDF reads clean."""
    return 0.0 if abs(x) < 1e-12 else x


def fmt(v):
    return " ".join("%.9g" % clean(x) for x in v)


def urdf_text(props, tris):
    out = [
        '<?xml version="1.0"?>',
        "<!-- KUKA LWR4+ reference model, written by config/generate/make_lwr4plus.py.",
        "     Kinematics from the public facts sheet; meshes are simplified link shapes;",
        "     inertias are uniform-density solids of those meshes (a model assumption). -->",
        '<robot name="kuka_lwr4plus">',
    ]
    for link in MASSES:
        com, I = props[link]
        out += [
            '  <link name="%s">' % link,
            "    <!-- %d triangles -->" % tris[link],
            "    <inertial>",
            '      <origin xyz="%s" rpy="0 0 0"/>' % fmt(com),
            '      <mass value="%.9g"/>' % MASSES[link],
            '      <inertia ixx="%.9g" ixy="%.9g" ixz="%.9g" iyy="%.9g" iyz="%.9g" izz="%.9g"/>'
            % tuple(clean(x) for x in (I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2])),
            "    </inertial>",
        ]
        for tag in ("visual", "collision"):
            out += [
                "    <%s>" % tag,
                '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                '      <geometry><mesh filename="meshes/%s.stl"/></geometry>' % link,
                "    </%s>" % tag,
            ]
        out.append("  </link>")
    for name, parent, child, z, axis, lim, eff, vel in JOINTS:
        out += [
            '  <joint name="%s" type="revolute">' % name,
            '    <parent link="%s"/>' % parent,
            '    <child link="%s"/>' % child,
            '    <origin xyz="0 0 %.9g" rpy="0 0 0"/>' % z,
            '    <axis xyz="%s"/>' % fmt(axis),
            '    <limit lower="%.9g" upper="%.9g" effort="%g" velocity="%.9g"/>'
            % (-np.radians(lim), np.radians(lim), eff, np.radians(vel)),
            "  </joint>",
        ]
    # A tool frame at the flange, fixed: exercises the loader's folding of fixed joints.
    out += [
        '  <link name="lwr_flange"/>',
        '  <joint name="lwr_flange_joint" type="fixed">',
        '    <parent link="lwr_link_7"/>',
        '    <child link="lwr_flange"/>',
        '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(out)


def convex_names():
    """Relative paths of the convex pieces, per link (the --convex output)."""
    return {
        link: ["convex/%s_%d.stl" % (link, k) for k in range(len(parts))]
        for link, parts in pieces().items()
    }


def generate_convex(outdir):
    """convex/<link>_<k>.stl: the convex pieces of every link (for engines such
    as MuJoCo that collide convex hulls) and convex/pieces.txt listing them.
    Each piece is a primitive of the link's union, so its hull is the piece
    and its outer faces lie on the link's STL surface."""
    os.makedirs(os.path.join(outdir, "convex"), exist_ok=True)
    lines = [
        "# link piece-file [primitive: cylinder r x0 y0 z0 x1 y1 z1 | sphere r x y z]",
        "# (written by make_lwr4plus.py --convex; m, link frame)",
    ]
    specs = primitive_specs()
    for link, parts in pieces().items():
        if len(specs[link]) != len(parts):
            raise RuntimeError("%s: primitive_specs() does not match pieces()" % link)
        for k, part in enumerate(parts):
            tm = to_trimesh(part)
            if not tm.is_convex:
                raise RuntimeError("%s piece %d is not convex" % (link, k))
            name = "convex/%s_%d.stl" % (link, k)
            write_binary_stl(os.path.join(outdir, name), tm, "%s piece %d" % (link, k))
            spec = specs[link][k]
            prim = ""
            if spec[0] != "mesh":
                nums = [spec[1]] + [x for v in spec[2:] for x in v]
                prim = " " + spec[0] + " " + " ".join("%.9g" % x for x in nums)
            lines.append("%s %s%s" % (link, name, prim))
    with open(os.path.join(outdir, "convex", "pieces.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")


def generate(outdir):
    os.makedirs(os.path.join(outdir, "meshes"), exist_ok=True)
    props, tris = {}, {}
    for link, solid in solids().items():
        tm = to_trimesh(solid)
        write_binary_stl(os.path.join(outdir, "meshes", link + ".stl"), tm, link)
        com, I = inertial(tm, MASSES[link])
        ev = np.linalg.eigvalsh(I)
        assert ev.min() > 0 and ev[0] + ev[1] >= ev[2] * (1 - 1e-9), link
        props[link] = (com, I)
        tris[link] = len(tm.faces)
        lo, hi = tm.bounds
        print(
            "%-11s %5d triangles  x %+.3f..%+.3f  y %+.3f..%+.3f  z %+.3f..%+.3f  m %.2f kg"
            % (link, len(tm.faces), lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], MASSES[link])
        )
    with open(os.path.join(outdir, "lwr4plus.urdf"), "w") as f:
        f.write(urdf_text(props, tris))


def main():
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--out", default=os.path.join(here, "..", "lwr4plus"))
    ap.add_argument("--check", action="store_true", help="regenerate into a temp dir and compare")
    ap.add_argument(
        "--convex",
        action="store_true",
        help="also write convex/<link>_<k>.stl, the convex pieces of every link "
        "(MuJoCo's collision geometry); with --check, compare them too",
    )
    args = ap.parse_args()
    if not args.check:
        generate(args.out)
        if args.convex:
            generate_convex(args.out)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        generate(tmp)
        names = ["lwr4plus.urdf"] + ["meshes/%s.stl" % l for l in MASSES]
        if args.convex:
            generate_convex(tmp)
            names += ["convex/pieces.txt"] + [n for v in convex_names().values() for n in v]
        bad = [
            n
            for n in names
            if not filecmp.cmp(os.path.join(tmp, n), os.path.join(args.out, n), shallow=False)
        ]
    if bad:
        print("differs from the generator's output: " + ", ".join(bad))
        return 1
    print("config/lwr4plus matches the generator")
    return 0


if __name__ == "__main__":
    sys.exit(main())
