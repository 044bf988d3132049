"""contact-config: from a published robot description to a contactd config.

    contact-config ROBOT.urdf|ROBOT.xacro [--package NAME=DIR ...] [--tip LINK]
                   [--geometry collision|visual] [--fixed JOINT=POS ...]
                   [--arg NAME:=VALUE ...] -o robot.yaml

* A .xacro file is expanded with PyPI xacro; ``$(find NAME)`` is the folder
  the package map gives NAME (no ROS needed), ``$(arg ...)`` takes --arg.
* The URDF it used is written next to the config (robot.yaml ->
  robot.urdf), mesh file names relative to the original file made relative
  to the new one, ``package://`` kept and robot.packages written.
* A URDF with anything xacro left behind (a ``xacro:`` element, ``${...}``
  or ``$(...)`` in a value) is refused, naming the element and its line.
* The config is the parameter table's reference file (``contactd
  --print-parameters``) with every per-joint list sized to the chain, the
  chain's tip, the geometry switch and the fixed positions.
* ``contactd --check-config`` checks the result; what it folded and dropped
  and the triangle count are printed.
"""

import argparse
import os
import pathlib
import re
import shutil
import subprocess
import sys
import xml.dom.minidom

from contact_tools import robot


class ConfigToolError(RuntimeError):
    """What contact-config cannot do, said so that the user can act."""


def _package_map(items):
    packages = {}
    for item in items or []:
        name, sep, folder = item.partition("=")
        if not sep or not name or not folder:
            raise ConfigToolError(f"--package {item!r}: expected NAME=DIR")
        folder = pathlib.Path(folder).resolve()
        if not folder.is_dir():
            raise ConfigToolError(f"--package {name}={folder}: not a folder")
        packages[name] = folder
    return packages


def expand_xacro(path, packages, args=None):
    """The URDF text of a xacro file; $(find NAME) from `packages`."""
    import xacro
    from xacro import substitution_args

    def find(pkg):
        if pkg not in packages:
            known = ", ".join(sorted(packages)) or "none"
            raise ConfigToolError(
                f"{path}: $(find {pkg}): package '{pkg}' is not in the package map "
                f"(--package {pkg}=DIR; given: {known})"
            )
        return str(packages[pkg])

    saved = substitution_args._eval_find
    substitution_args._eval_find = find
    try:
        doc = xacro.process_file(str(path), mappings=dict(args or {}))
    except ConfigToolError:
        raise
    except Exception as exc:  # xacro raises its own and plain exceptions
        raise ConfigToolError(f"{path}: xacro: {exc}") from exc
    finally:
        substitution_args._eval_find = saved
    return doc.toprettyxml(indent="  ")


def leftovers(text, name):
    """What xacro left in a URDF: a list of 'line N: <tag ...>: why'."""
    try:
        doc = xml.dom.minidom.parseString(text)
    except Exception as exc:
        raise ConfigToolError(f"{name}: not well-formed XML: {exc}") from exc
    found = []
    lines = text.splitlines()

    def line_of(tag, start):
        for i in range(start, len(lines)):
            if f"<{tag}" in lines[i]:
                return i + 1
        return 0

    cursor = 0

    def walk(node):
        nonlocal cursor
        for child in node.childNodes:
            if child.nodeType != child.ELEMENT_NODE:
                if child.nodeType == child.TEXT_NODE and re.search(r"\$[{(]", child.data):
                    found.append(
                        f"line {cursor}: text {child.data.strip()[:60]!r}: a xacro expression"
                    )
                continue
            tag = child.tagName
            cursor = line_of(tag, max(cursor - 1, 0)) or cursor
            where = f"line {cursor}: <{tag}"
            if child.getAttribute("name"):
                where += f' name="{child.getAttribute("name")}"'
            where += ">"
            if tag.startswith("xacro:") or ":" in tag:
                found.append(f"{where}: an unexpanded macro or xacro element")
            for attr, value in child.attributes.items():
                if re.search(r"\$[{(]", value):
                    found.append(f'{where}: {attr}="{value}": an unexpanded xacro expression')
            walk(child)

    walk(doc)
    return found


def _relocate_meshes(text, source_dir, target_dir):
    """Mesh file names relative to the source URDF made relative to the
    target folder (package:// and file:// and absolute names kept)."""
    doc = xml.dom.minidom.parseString(text)
    for mesh in doc.getElementsByTagName("mesh"):
        name = mesh.getAttribute("filename")
        if not name or "://" in name or os.path.isabs(name):
            continue
        mesh.setAttribute(
            "filename", os.path.relpath((pathlib.Path(source_dir) / name).resolve(), target_dir)
        )
    return doc.toxml()


def find_contactd(explicit=None):
    if explicit:
        return pathlib.Path(explicit)
    candidates = []
    if os.environ.get("CONTACT_BUILD_DIR"):
        candidates.append(pathlib.Path(os.environ["CONTACT_BUILD_DIR"]) / "daemon" / "contactd")
    candidates.append(pathlib.Path(__file__).resolve().parents[2] / "build" / "daemon" / "contactd")
    for c in candidates:
        if c.is_file():
            return c
    found = shutil.which("contactd")
    if found:
        return pathlib.Path(found)
    raise ConfigToolError(
        "contactd not found: build it, set CONTACT_BUILD_DIR or give --contactd PATH"
    )


def _yaml_key(s):
    return s if re.fullmatch(r"[A-Za-z0-9_./-]+", s) else '"' + s.replace('"', '\\"') + '"'


def write_config(template, n, urdf_rel, packages_rel, tip, geometry, fixed):
    """The table's reference YAML with the robot keys set and every
    per-joint list (a flow list of the reference robot's joint count) sized
    to n joints; the comments stay."""
    out = []
    section = []
    for line in template.splitlines():
        m = re.match(r"^(\s*)([A-Za-z_]+):(.*)$", line)
        if m and not line.lstrip().startswith("#"):
            depth = len(m.group(1)) // 2
            section = section[:depth] + [m.group(2)]
            key = ".".join(section)
            value, comment = m.group(3), ""
            if "#" in value:
                value, comment = value.split("#", 1)
                comment = " # " + comment.strip()
            value = value.strip()
            new = None
            if key == "robot.urdf":
                new = _yaml_key(urdf_rel)
            elif key == "robot.packages":
                new = (
                    "{"
                    + ", ".join(f"{_yaml_key(k)}: {_yaml_key(v)}" for k, v in packages_rel.items())
                    + "}"
                )
            elif key == "robot.tip_link":
                new = _yaml_key(tip)
            elif key == "robot.geometry":
                new = geometry
            elif key == "robot.fixed_positions":
                new = "{" + ", ".join(f"{_yaml_key(k)}: {v!r}" for k, v in fixed.items()) + "}"
            elif re.fullmatch(r"\[[^\[\]]*\]", value) and "per joint" in comment:
                # The table writes a per-joint list with one value for every joint.
                items = [x.strip() for x in value[1:-1].split(",") if x.strip()]
                if len(set(items)) != 1:
                    raise ConfigToolError(
                        f"template {key}: {value} is not one value for every joint"
                    )
                new = "[" + ", ".join(items[:1] * n) + "]"
            if new is not None:
                line = f"{m.group(1)}{m.group(2)}: {new}"
                line = line.ljust(30) + comment if comment else line
        out.append(line)
    return "\n".join(out) + "\n"


def run(argv=None):
    p = argparse.ArgumentParser(prog="contact-config", description=__doc__.split("\n\n")[0])
    p.add_argument("description", help="ROBOT.urdf or ROBOT.xacro (ROBOT.urdf.xacro)")
    p.add_argument("-o", "--output", required=True, help="the config to write (robot.yaml)")
    p.add_argument("--package", action="append", metavar="NAME=DIR", help="a package's folder")
    p.add_argument("--tip", help="the chain's last link (default: the single leaf of the chain)")
    p.add_argument("--geometry", choices=("collision", "visual"), default="collision")
    p.add_argument(
        "--fixed", action="append", metavar="JOINT=POS", help="a folded joint's position"
    )
    p.add_argument("--arg", action="append", metavar="NAME:=VALUE", help="a xacro argument")
    p.add_argument("--contactd", help="the contactd to check with (default: the build's)")
    a = p.parse_args(argv)

    source = pathlib.Path(a.description).resolve()
    if not source.is_file():
        raise ConfigToolError(f"{a.description}: file not found")
    packages = _package_map(a.package)
    xargs = {}
    for item in a.arg or []:
        name, sep, value = item.partition(":=")
        if not sep:
            raise ConfigToolError(f"--arg {item!r}: expected NAME:=VALUE")
        xargs[name] = value
    fixed = {}
    for item in a.fixed or []:
        name, sep, value = item.partition("=")
        try:
            fixed[name] = float(value)
        except ValueError:
            raise ConfigToolError(f"--fixed {item!r}: expected JOINT=POSITION") from None
        if not sep:
            raise ConfigToolError(f"--fixed {item!r}: expected JOINT=POSITION")
    out = pathlib.Path(a.output).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    urdf_out = out.with_suffix(".urdf")
    if urdf_out == source:
        raise ConfigToolError(f"{urdf_out}: would overwrite the description; choose another -o")

    if source.suffix == ".xacro":
        text = expand_xacro(source, packages, xargs)
    else:
        text = source.read_text()
    left = leftovers(text, str(source))
    if left:
        raise ConfigToolError(
            f"{source}: not a plain URDF, xacro left {len(left)} thing(s) unexpanded:\n  "
            + "\n  ".join(left[:20])
            + ("\n  ..." if len(left) > 20 else "")
        )
    urdf_out.write_text(_relocate_meshes(text, source.parent, urdf_out.parent))

    tip, on_path, off, dropped = robot.select_chain(urdf_out, a.tip)
    doc = xml.dom.minidom.parseString(text)
    chain = [
        j
        for j in doc.getElementsByTagName("joint")
        if j.getAttribute("type") in ("revolute", "continuous")
        and j.getElementsByTagName("child")[0].getAttribute("link") in on_path
    ]
    n = len(chain)
    contactd = find_contactd(a.contactd)
    template = subprocess.run(
        [str(contactd), "--print-parameters", "--format", "yaml"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    header = (
        f"# contactd configuration for {source.name}, written by contact-config from\n# {source}\n"
    )
    template = re.sub(r"^# contactd configuration for[^\n]*\n", header, template, count=1)
    packages_rel = {k: os.path.relpath(v, out.parent) for k, v in packages.items()}
    out.write_text(
        write_config(
            template, n, urdf_out.name, packages_rel, tip if a.tip else "", a.geometry, fixed
        )
    )
    check = subprocess.run(
        [str(contactd), "--config", str(out), "--check-config"], capture_output=True, text=True
    )
    if check.returncode != 0:
        raise ConfigToolError(
            f"contactd --check-config refused {out}:\n{check.stderr.strip() or check.stdout}"
        )
    lines = check.stdout.splitlines()
    summary = [ln for ln in lines if ln.startswith(("robot:", "joints:", "triangles:"))]
    notes = [ln.strip() for ln in lines if ln.strip().startswith("note:")]
    print(f"wrote {out} and {urdf_out} ({n} joints, tip {tip})")
    for ln in summary + notes:
        print("  " + ln)
    print("  contactd --check-config: configuration OK")
    return 0


def main(argv=None):
    try:
        return run(argv)
    except (ConfigToolError, robot.ModelError) as exc:
        print(f"contact-config: {exc}", file=sys.stderr)
        return 1
    except subprocess.CalledProcessError as exc:
        print(f"contact-config: {exc}: {exc.stderr}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
