# ruff: noqa: E501  (the xacro fixtures keep their lines)
"""contact-config: a xacro with $(find) and package://, a URDF that xacro
left half expanded (refused), and the published Panda and UR5 of
example-robot-data, each to a config that contactd --check-config accepts."""

import os
import pathlib
import subprocess
import sys
import sysconfig

import pytest
import yaml

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import mesh_fixtures as mf  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR", ROOT / "build"))


def _run(*args):
    env = dict(os.environ, CONTACT_BUILD_DIR=str(BUILD))
    env["PYTHONPATH"] = str(ROOT / "tools") + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "contact_tools.config_tool", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
    )


def _erd():
    """The example-robot-data share folder (the wheel installs data only, under cmeel.prefix)."""
    erd = (
        pathlib.Path(sysconfig.get_paths()["purelib"])
        / "cmeel.prefix"
        / "share"
        / "example-robot-data"
    )
    assert (erd / "robots").is_dir(), (
        f"{erd}: example-robot-data 6.0.0 not installed (scripts/setup.sh)"
    )
    return erd


INERTIAL = (
    '<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
    'izz="0.01"/></inertial>'
)


@pytest.fixture
def xacro_robot(tmp_path):
    pkg = tmp_path / "share" / "myarm_description"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    v, f = mf.box([0.05, 0.05, 0.2], [0, 0, 0.1])
    mf.write_stl(pkg / "meshes" / "link.stl", v, f)
    (pkg / "urdf" / "macros.xacro").write_text(
        f"""<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="arm_link" params="name parent axis">
    <link name="${{name}}">{INERTIAL}
      <collision><geometry><mesh filename="package://myarm_description/meshes/link.stl"/></geometry></collision>
    </link>
    <joint name="${{name}}_joint" type="revolute"><parent link="${{parent}}"/><child link="${{name}}"/>
      <origin xyz="0 0 0.2"/><axis xyz="${{axis}}"/><limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
  </xacro:macro>
</robot>
"""
    )
    (pkg / "urdf" / "myarm.urdf.xacro").write_text(
        f"""<?xml version="1.0"?>
<robot name="myarm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find myarm_description)/urdf/macros.xacro"/>
  <link name="base"/>
  <xacro:arm_link name="l1" parent="base" axis="0 0 1"/>
  <xacro:arm_link name="l2" parent="l1" axis="0 1 0"/>
  <xacro:arm_link name="l3" parent="l2" axis="0 0 1"/>
  <link name="finger">{INERTIAL}<collision><geometry><box size="0.01 0.02 0.05"/></geometry></collision></link>
  <joint name="finger_joint" type="prismatic"><parent link="l3"/><child link="finger"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
</robot>
"""
    )
    return pkg


def test_xacro_with_find_and_package_uris(xacro_robot, tmp_path):
    out = tmp_path / "cfg" / "myarm.yaml"
    r = _run(
        xacro_robot / "urdf" / "myarm.urdf.xacro",
        "--package",
        f"myarm_description={xacro_robot}",
        "--fixed",
        "finger_joint=0.02",
        "-o",
        out,
    )
    assert r.returncode == 0, r.stderr
    assert "(3 joints, tip l3)" in r.stdout
    assert "triangles: 48 on 3 links" in r.stdout  # three 12-triangle boxes and the finger's on l3
    assert (
        "folded joint 'finger_joint' (prismatic, 'l3' -> 'finger') at 0.02 m into link 'l3'"
        in r.stdout
    )
    cfg = yaml.safe_load(out.read_text())
    assert (out.parent / cfg["robot"]["urdf"]).is_file()
    assert cfg["robot"]["urdf"] == "myarm.urdf"
    assert (out.parent / cfg["robot"]["packages"]["myarm_description"]).resolve() == xacro_robot
    assert cfg["robot"]["joint_sign"] == [1, 1, 1]
    assert cfg["robot"]["joint_offset"] == [0, 0, 0]
    assert cfg["robot"]["fixed_positions"] == {"finger_joint": 0.02}
    assert "$(find" not in (out.parent / "myarm.urdf").read_text()
    # The written config is the daemon's.
    check = subprocess.run(
        [str(BUILD / "daemon" / "contactd"), "--config", str(out), "--check-config"],
        capture_output=True,
        text=True,
    )
    assert check.returncode == 0 and "configuration OK" in check.stdout, check.stderr
    # l3 carries its box and the finger's: 24 triangles, 2 pieces.
    assert (
        "-> l3" in check.stdout and "24 triangles (" in check.stdout and "2 pieces" in check.stdout
    )


def test_a_package_not_in_the_map_is_named(xacro_robot, tmp_path):
    r = _run(xacro_robot / "urdf" / "myarm.urdf.xacro", "-o", tmp_path / "x.yaml")
    assert r.returncode == 1
    assert "$(find myarm_description)" in r.stderr and "--package myarm_description=DIR" in r.stderr


def test_an_unexpanded_macro_urdf_is_refused(tmp_path):
    urdf = tmp_path / "half.urdf"
    urdf.write_text(
        """<?xml version="1.0"?>
<robot name="half" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <link name="base"/>
  <xacro:lwr_link name="lwr_1_link"/>
  <link name="l1"><inertial><mass value="${m}"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""
    )
    r = _run(urdf, "-o", tmp_path / "cfg" / "half.yaml")
    assert r.returncode == 1
    assert "xacro left 2 thing(s) unexpanded" in r.stderr, r.stderr
    assert 'line 4: <xacro:lwr_link name="lwr_1_link">: an unexpanded macro' in r.stderr, r.stderr
    assert 'value="${m}"' in r.stderr and "line 5" in r.stderr, r.stderr
    assert not (tmp_path / "cfg" / "half.yaml").exists()


@pytest.mark.parametrize(
    "urdf,joints,tip,folded",
    [
        ("panda_description/urdf/panda.urdf", 7, "panda_link7", 2),
        ("ur_description/urdf/ur5_robot.urdf", 6, "wrist_3_link", 0),
    ],
)
def test_published_arms_as_they_are(urdf, joints, tip, folded, tmp_path):
    erd = _erd()
    out = tmp_path / "arm.yaml"
    r = _run(erd / "robots" / urdf, "--package", f"example-robot-data={erd}", "-o", out)
    assert r.returncode == 0, r.stderr
    assert f"({joints} joints, tip {tip})" in r.stdout
    assert f"folded joints: {folded};" in r.stdout
    cfg = yaml.safe_load(out.read_text())
    assert len(cfg["robot"]["joint_sign"]) == joints
