#!/usr/bin/env python3
"""Generate a 12-joint serial arm (URDF with primitive geometry) and its
contactd configuration, for the cost of the estimator against joint count
(bench/bench_daemon, section 4; issue 13).

    python3 config/generate/make_serial12.py            # writes config/serial12/
    python3 config/generate/make_serial12.py --check    # fails if the files differ

The arm: a base cylinder and 12 revolute links, the joint axes alternating
z, y, z, y, ... (a "snake" with a roll joint before each pitch joint, so
every link moves in space and the chain is not planar), each link a solid
cylinder along its own z axis. Lengths shrink from 0.16 m to 0.08 m, radii
from 0.06 m to 0.035 m, masses from 3.0 kg to 0.4 kg (about a steel-tube
arm of 1.4 m and 17 kg, the LWR4+'s reach and mass doubled in joints).
Inertias are those of uniform solid cylinders of the link's size and mass
about their centres (I_xx = I_yy = m (3 r^2 + l^2) / 12, I_zz = m r^2 / 2):
positive definite and within the triangle inequalities by construction.
Joint limits +-170 deg, effort 100 N m, velocity 2 rad/s.

No input: the numbers are in this file. Needs only the standard library.
"""

import argparse
import pathlib
import sys

N = 12
OUT = pathlib.Path(__file__).resolve().parents[1] / "serial12"


def lerp(a, b, i):
    return a + (b - a) * i / (N - 1)


def links():
    """(name, length m, radius m, mass kg, axis) per moving link."""
    out = []
    for i in range(N):
        out.append(
            (
                f"link_{i + 1}",
                round(lerp(0.16, 0.08, i), 6),
                round(lerp(0.06, 0.035, i), 6),
                round(lerp(3.0, 0.4, i), 6),
                "0 0 1" if i % 2 == 0 else "0 1 0",
            )
        )
    return out


def g(x):
    return f"{x:.9g}"


def link_xml(name, length, radius, mass):
    ixx = mass * (3.0 * radius**2 + length**2) / 12.0
    izz = mass * radius**2 / 2.0
    geom = (
        f'      <origin xyz="0 0 {g(length / 2)}" rpy="0 0 0"/>\n'
        f'      <geometry><cylinder radius="{g(radius)}" length="{g(length)}"/></geometry>\n'
    )
    return (
        f'  <link name="{name}">\n'
        f"    <inertial>\n"
        f'      <origin xyz="0 0 {g(length / 2)}" rpy="0 0 0"/>\n'
        f'      <mass value="{g(mass)}"/>\n'
        f'      <inertia ixx="{g(ixx)}" ixy="0" ixz="0" iyy="{g(ixx)}" iyz="0" izz="{g(izz)}"/>\n'
        f"    </inertial>\n"
        f"    <visual>\n{geom}    </visual>\n"
        f"    <collision>\n{geom}    </collision>\n"
        f"  </link>\n"
    )


def urdf():
    parts = [
        '<?xml version="1.0"?>\n',
        "<!-- A 12-joint serial arm with primitive geometry, written by\n"
        "     config/generate/make_serial12.py (see there for the numbers).\n"
        "     For the estimator's cost against joint count only. -->\n",
        '<robot name="serial12">\n',
        link_xml("base", 0.1, 0.07, 4.0),
    ]
    parent, parent_len = "base", 0.1
    for i, (name, length, radius, mass, axis) in enumerate(links()):
        parts.append(link_xml(name, length, radius, mass))
        parts.append(
            f'  <joint name="joint_{i + 1}" type="revolute">\n'
            f'    <parent link="{parent}"/>\n'
            f'    <child link="{name}"/>\n'
            f'    <origin xyz="0 0 {g(parent_len)}" rpy="0 0 0"/>\n'
            f'    <axis xyz="{axis}"/>\n'
            f'    <limit lower="-2.96706" upper="2.96706" effort="100" velocity="2"/>\n'
            f"  </joint>\n"
        )
        parent, parent_len = name, length
    parts.append("</robot>\n")
    return "".join(parts)


CONFIG = """\
# contactd configuration of the generated 12-joint arm (config/generate/make_serial12.py):
# the model only; every other key keeps the parameter table's default (as in lwr4plus.yaml).
robot:
  urdf: serial12.urdf
"""


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="fail if the files differ")
    args = parser.parse_args(argv)
    files = {OUT / "serial12.urdf": urdf(), OUT / "contactd.yaml": CONFIG}
    if args.check:
        bad = [str(p) for p, text in files.items() if not p.is_file() or p.read_text() != text]
        if bad:
            print("make_serial12.py: out of date: " + ", ".join(bad), file=sys.stderr)
            return 1
        return 0
    OUT.mkdir(parents=True, exist_ok=True)
    for p, text in files.items():
        p.write_text(text)
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
