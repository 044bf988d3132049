"""contact_tools.robot: the tools' link surfaces, and the same as the C++.

The C++ side is asked through programs of the build (CONTACT_BUILD_DIR,
default build/): `contactd --check-config` prints the triangles per link,
`tests/surface_probe` area-uniform points (and outward normals) on a link's
touchable surface. Both must agree with contact_tools.robot on the
reference robot and on a variant URDF that uses every loader rule:
package:// (package map and ROS_PACKAGE_PATH), a mesh scale, a rotated and
shifted origin, two collision meshes on one link, a visual-only link, a
link whose only collision is a primitive, a mesh on a fixed child link.
"""

import os
import pathlib
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

from contact_tools import robot
from contact_tools.plant_mesh import closest_points_on_triangles

sys.path.insert(0, str(pathlib.Path(__file__).parent))

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR", ROOT / "build"))
CONTACTD = BUILD / "daemon" / "contactd"
PROBE = BUILD / "tests" / "surface_probe"
URDF = ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"
CONFIG = ROOT / "config" / "lwr4plus.yaml"


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _stl(path):
    """Triangles (t, 3, 3) of a binary STL (the test's own reader)."""
    raw = pathlib.Path(path).read_bytes()
    count = int(np.frombuffer(raw, "<u4", 1, 80)[0])
    rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    return np.frombuffer(raw, rec, count, 84)["v"].astype(float)


def _mesh_el(tag, filename, xyz="0 0 0", rpy="0 0 0", scale=None):
    s = f' scale="{scale}"' if scale else ""
    return (
        f'<{tag}><origin xyz="{xyz}" rpy="{rpy}"/>'
        f'<geometry><mesh filename="{filename}"{s}/></geometry></{tag}>'
    )


@pytest.fixture(scope="module")
def variant(tmp_path_factory):
    """(urdf, config, package map, ROS_PACKAGE_PATH, expected triangles per
    link name) of the variant robot."""
    d = tmp_path_factory.mktemp("variant")
    shutil.copytree(URDF.parent / "meshes", d / "mapped" / "meshes")
    shutil.copytree(URDF.parent / "meshes", d / "ros" / "lwr_ros" / "meshes")
    text = URDF.read_text()
    mesh_dir = URDF.parent / "meshes"
    expected = {}

    def replace_link(name, body):
        nonlocal text
        pattern = re.compile(rf'(<link name="{name}">.*?</inertial>).*?(</link>)', re.S)
        assert pattern.search(text), name
        text = pattern.sub(lambda m: m.group(1) + body + m.group(2), text, count=1)

    # link 2: package map; link 3: ROS_PACKAGE_PATH, scaled, moved.
    replace_link(
        "lwr_link_2",
        _mesh_el("collision", "package://lwr_mapped/meshes/lwr_link_2.stl"),
    )
    expected["lwr_link_2"] = _stl(mesh_dir / "lwr_link_2.stl")
    replace_link(
        "lwr_link_3",
        _mesh_el("visual", "meshes/lwr_link_1.stl")
        + _mesh_el(
            "collision",
            "package://lwr_ros/meshes/lwr_link_3.stl",
            xyz="0.01 -0.02 0.03",
            rpy="0.3 -0.2 0.5",
            scale="0.9 1.1 1.0",
        ),
    )
    expected["lwr_link_3"] = (_stl(mesh_dir / "lwr_link_3.stl") * [0.9, 1.1, 1.0]) @ _rpy(
        0.3, -0.2, 0.5
    ).T + [0.01, -0.02, 0.03]
    # link 4: a primitive collision (the surface) and a visual mesh (file://, not used).
    replace_link(
        "lwr_link_4",
        '<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>'
        + _mesh_el("visual", f"file://{mesh_dir / 'lwr_link_4.stl'}"),
    )
    expected["lwr_link_4"] = None  # the 0.1 m box: checked by its numbers
    # link 5: visual only, two meshes.
    replace_link(
        "lwr_link_5",
        _mesh_el("visual", "meshes/lwr_link_5.stl")
        + _mesh_el("visual", "meshes/lwr_link_7.stl", xyz="0 0 0.25"),
    )
    expected["lwr_link_5"] = np.concatenate(
        [_stl(mesh_dir / "lwr_link_5.stl"), _stl(mesh_dir / "lwr_link_7.stl") + [0, 0, 0.25]]
    )
    # link 7: a mesh on the fixed flange (moved and turned by its joint).
    text = text.replace(
        '<link name="lwr_flange"/>',
        '<link name="lwr_flange">'
        + _mesh_el("collision", "meshes/lwr_link_7.stl", xyz="0 0 -0.01", scale="0.5 0.5 0.5")
        + "</link>",
    )
    text = text.replace(
        '<child link="lwr_flange"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '<child link="lwr_flange"/>\n    <origin xyz="0 0.01 -0.04" rpy="3.14159265 0 0"/>',
    )
    flange = _stl(mesh_dir / "lwr_link_7.stl") * 0.5 + [0, 0, -0.01]
    flange = flange @ _rpy(3.14159265, 0, 0).T + [0, 0.01, -0.04]
    expected["lwr_link_7"] = np.concatenate([_stl(mesh_dir / "lwr_link_7.stl"), flange])
    for name in ("lwr_link_1", "lwr_link_6"):
        expected[name] = _stl(mesh_dir / f"{name}.stl")

    urdf = d / "model" / "variant.urdf"
    urdf.parent.mkdir()
    shutil.copytree(mesh_dir, urdf.parent / "meshes")
    urdf.write_text(text)
    cfg = yaml.safe_load(CONFIG.read_text())
    cfg["robot"]["urdf"] = "model/variant.urdf"
    cfg["robot"]["packages"] = {"lwr_mapped": "mapped"}
    config = d / "variant.yaml"
    config.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return urdf, config, {"lwr_mapped": str(d / "mapped")}, str(d / "ros"), expected


def _sorted(tri):
    """Triangles in a canonical order (rounded), to compare as sets."""
    t = np.round(np.asarray(tri), 6).reshape(len(tri), 9)
    return t[np.lexsort(t.T[::-1])]


def test_variant_rules_in_python(variant, monkeypatch):
    urdf, config, packages, ros, expected = variant
    monkeypatch.setenv("ROS_PACKAGE_PATH", ros)
    r = robot.Robot(urdf, packages)
    assert r.link_names[1:] == [f"lwr_link_{i}" for i in range(1, 8)]
    for name, tri in expected.items():
        got = r.triangles(name)
        if tri is None:  # the box
            stats = r.surface_stats(name)
            assert stats["triangles"] == 12
            assert stats["area"] == pytest.approx(0.06, abs=1e-15)
            np.testing.assert_allclose(stats["lo"], [-0.05] * 3, atol=1e-15)
            np.testing.assert_allclose(stats["hi"], [0.05] * 3, atol=1e-15)
            continue
        assert got.shape == tri.shape, name
        np.testing.assert_allclose(_sorted(got), _sorted(tri), atol=2e-6, err_msg=name)
    # The same map from the config file.
    cfg_urdf, cfg_packages = robot.packages_from_config(config)
    assert cfg_urdf.resolve() == urdf.resolve() and cfg_packages == packages
    with pytest.raises(robot.ModelError, match="fixed to 'lwr_link_7'"):
        r.triangles("lwr_flange")


def test_package_errors(variant, monkeypatch):
    urdf, _, packages, _, _ = variant
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    with pytest.raises(robot.ModelError, match="'lwr_ros' is not in the package map"):
        robot.Robot(urdf, packages)
    with pytest.raises(robot.ModelError, match="file not found"):
        robot.resolve_mesh(urdf, "x", "meshes/none.stl")


def _cpp_triangles(config, env=None):
    """{link name: triangles} from contactd --check-config."""
    out = subprocess.run(
        [str(CONTACTD), "--config", str(config), "--check-config"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    ).stdout
    found = dict(re.findall(r"-> (\S+) .*?, (\d+) triangles \(", out))
    assert found, out
    return {k: int(v) for k, v in found.items()}


def _cpp_samples(urdf, link, count, env=None):
    """(points (k, 3), outward normals (k, 3)) from surface_probe."""
    out = subprocess.run(
        [str(PROBE), str(urdf), link, str(count), "7"],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    ).stdout
    values = np.array([line.split() for line in out.strip().splitlines()], dtype=float)
    return values[:, :3], values[:, 3:]


def _compare_with_cpp(r, config, env):
    counts = _cpp_triangles(config, env)
    assert sorted(counts) == sorted(r.link_names[1:])
    for i, name in enumerate(r.link_names[1:], 1):
        stats = r.surface_stats(i)
        assert stats["triangles"] == counts[name], name
        # Every C++ surface point lies on a Python triangle whose normal is
        # the C++ outward normal (up to the %.9g printing).
        points, normals = _cpp_samples(r.urdf, name, 200, env)
        tri = r.triangles(i)
        n_tri = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n_tri /= np.linalg.norm(n_tri, axis=1)[:, None]
        for p, n in zip(points, normals):
            d = np.linalg.norm(closest_points_on_triangles(p, tri) - p, axis=1)
            on = d < 1e-6
            assert on.any(), (name, p, d.min())
            assert np.max(np.abs(n_tri[on] @ n)) > 1 - 1e-6, (name, p)
        # The C++ points' bounding box lies in the Python one.
        assert np.all(points.min(axis=0) >= stats["lo"] - 1e-6), name
        assert np.all(points.max(axis=0) <= stats["hi"] + 1e-6), name


needs_build = pytest.mark.skipif(
    not (CONTACTD.is_file() and PROBE.is_file()),
    reason=f"needs {CONTACTD} and {PROBE} (build, or set CONTACT_BUILD_DIR)",
)


@needs_build
def test_cpp_and_python_see_the_same_surfaces():
    r = robot.Robot(URDF)
    _compare_with_cpp(r, CONFIG, None)
    # The reference robot's numbers, from C++ and Python alike.
    assert [r.surface_stats(i)["triangles"] for i in range(1, 8)] == [1724] * 5 + [3680, 380]


@needs_build
def test_cpp_and_python_see_the_same_surfaces_on_the_variant(variant):
    urdf, config, packages, ros, _ = variant
    env = dict(os.environ, ROS_PACKAGE_PATH=ros)
    old = os.environ.get("ROS_PACKAGE_PATH")
    os.environ["ROS_PACKAGE_PATH"] = ros
    try:
        r = robot.Robot(urdf, packages)
    finally:
        if old is None:
            del os.environ["ROS_PACKAGE_PATH"]
        else:
            os.environ["ROS_PACKAGE_PATH"] = old
    # surface_probe has no package map: give it lwr_mapped on the path too.
    shutil.copytree(packages["lwr_mapped"], pathlib.Path(ros) / "lwr_mapped", dirs_exist_ok=True)
    _compare_with_cpp(r, config, env)


@pytest.fixture(scope="module")
def formats_robot(tmp_path_factory):
    """(urdf, config) of a 7-joint robot whose links are meshes in every
    format (generated here: the same box in each, with the format's unit and
    axis conventions) and, on a fixed child of link 7, the three primitives."""
    import mesh_fixtures as mf

    d = tmp_path_factory.mktemp("formats")
    (d / "meshes").mkdir()
    v, f = mf.box([0.04, 0.07, 0.11], [0.013, -0.021, 0.052])
    mf.write_stl(d / "meshes" / "a.stl", v, f)
    mf.write_obj(d / "meshes" / "b.obj", v, f)
    mf.write_ply(d / "meshes" / "c.ply", v, f)
    mf.write_dae(d / "meshes" / "d.dae", v * 1000, f, unit=0.001, up="Z_UP")
    mf.write_dae(d / "meshes" / "e.dae", mf.to_y_up(v), f, unit=1.0, up="Y_UP")
    mf.write_gltf(d / "meshes" / "f.gltf", mf.to_y_up(v), f)
    mf.write_gltf(d / "meshes" / "g.glb", mf.to_y_up(v), f, glb=True)
    names = ["a.stl", "b.obj", "c.ply", "d.dae", "e.dae", "f.gltf", "g.glb"]
    inertial = (
        '<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
        'izz="0.01"/></inertial>'
    )
    text = ['<?xml version="1.0"?>\n<robot name="formats">', '<link name="base"/>']
    for i, name in enumerate(names, 1):
        scale = ' scale="1.5 1 0.5"' if i == 2 else ""
        text.append(
            f'<link name="l{i}">{inertial}<collision><origin xyz="0.1 0 0" rpy="0.2 0 0.3"/>'
            f'<geometry><mesh filename="meshes/{name}"{scale}/></geometry></collision></link>'
        )
        parent = "base" if i == 1 else f"l{i - 1}"
        text.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 0.3"/><axis xyz="0 {i % 2} {1 - i % 2}"/>'
            '<limit lower="-2" upper="2" effort="50" velocity="2"/></joint>'
        )
    text.append(
        '<link name="tool"><collision><origin xyz="0 0 0.2"/><geometry><box size="0.1 0.2 0.3"/>'
        '</geometry></collision><collision><origin xyz="0.3 0 0" rpy="1.5707963 0 0"/><geometry>'
        '<cylinder radius="0.05" length="0.2"/></geometry></collision><collision>'
        '<origin xyz="-0.3 0 0"/><geometry><sphere radius="0.04"/></geometry></collision></link>'
        '<joint name="tool_joint" type="fixed"><parent link="l7"/><child link="tool"/>'
        '<origin xyz="0 0 0.1"/></joint></robot>'
    )
    urdf = d / "formats.urdf"
    urdf.write_text("\n".join(text))
    cfg = yaml.safe_load(CONFIG.read_text())
    cfg["robot"]["urdf"] = "formats.urdf"
    config = d / "formats.yaml"
    config.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return urdf, config, v, f


@needs_build
def test_every_format_and_primitive_the_same_in_cpp_and_python(formats_robot):
    urdf, config, v, f = formats_robot
    r = robot.Robot(urdf)
    _compare_with_cpp(r, config, None)
    # Every format is the same box (scaled on link 2), float32 storage.
    box = v[f]
    area = (
        0.5 * np.linalg.norm(np.cross(box[:, 1] - box[:, 0], box[:, 2] - box[:, 0]), axis=1).sum()
    )
    ref = r.surface_stats(1)
    assert ref["triangles"] == 12 and ref["area"] == pytest.approx(area, rel=1e-6)
    for i in range(3, 7):
        s = r.surface_stats(i)
        assert s["triangles"] == 12, i
        assert s["area"] == pytest.approx(ref["area"], rel=1e-6), i
        np.testing.assert_allclose(s["lo"], ref["lo"], atol=1e-7, err_msg=str(i))
        np.testing.assert_allclose(s["hi"], ref["hi"], atol=1e-7, err_msg=str(i))
    # Link 7: the box and the tool's three primitives.
    assert r.surface_stats(7)["triangles"] == 12 + 12 + 4 * 32 + 2 * 32 * 15
