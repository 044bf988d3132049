"""Accuracy on the public arms of example-robot-data 6.0.0 (Panda, UR5).

For each robot: contact-config on the published URDF (unedited) writes the
config; the plant runs the robot's scenario (bench/scenarios/ROBOT_geared.yaml:
start pose and trajectory, geared plant, exact model) on a chain URDF in
which the joints contact-config folded are locked (fixed) where it folded
them; pushes at random touchable points of the last three links and of the
proximal ones, and a contact-free run, go through contactd --replay and
contact-eval. Prints per robot: triangles, folded joints, dropped links,
the last-three-links median / p90 point error and right-link share, the
proximal cases' share within max(2 cm, 2 x spread) of a mode, and false
detections.

    python bench/robots.py [--robots panda ur5] [--distal N] [--proximal N] [--out DIR]
    python bench/robots.py --quick     # CI: the Panda, 3 + 1 cases
"""

import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import sysconfig
import xml.etree.ElementTree as ET

import numpy as np
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR", ROOT / "build"))
CONTACTD = BUILD / "daemon" / "contactd"
PROBE = BUILD / "tests" / "surface_probe"
SCENARIOS = ROOT / "bench" / "scenarios"
ERD = (
    pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data"
)
ROBOTS = {
    "panda": ERD / "robots/panda_description/urdf/panda.urdf",
    "ur5": ERD / "robots/ur_description/urdf/ur5_robot.urdf",
    "lwr4plus": ROOT / "config/lwr4plus/lwr4plus.urdf",
}


def sh(cmd, env, **kw):
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env, **kw)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))}: {r.stderr.strip()[-2000:]}")
    return r.stdout


def chain_urdf(urdf, out, fixed_positions, geometry="collision"):
    """The URDF with every prismatic/revolute joint off the chain locked
    (type fixed) at 0, where contact-config folds it by default; with
    geometry "visual", each link's visual elements become its collision ones
    (so that the plant, the probe and the estimator all use them)."""
    tree = ET.parse(urdf)
    if geometry == "visual":
        for link in tree.getroot().findall("link"):
            if link.findall("visual"):
                for c in link.findall("collision"):
                    link.remove(c)
                for v in link.findall("visual"):
                    v.tag = "collision"
    from contact_tools import robot

    _, on_path, off, _ = robot.select_chain(urdf)
    for j in tree.getroot().findall("joint"):
        if j.get("name") in off:
            if fixed_positions.get(j.get("name"), 0.0) != 0.0:
                raise SystemExit(f"{j.get('name')}: only position 0 is locked here")
            j.set("type", "fixed")
            for tag in ("limit", "axis", "dynamics", "mimic", "safety_controller"):
                for e in j.findall(tag):
                    j.remove(e)
    tree.write(out)


def run_robot(name, args, env, out):
    d = out / name
    d.mkdir(parents=True, exist_ok=True)
    said = sh(
        [sys.executable, "-m", "contact_tools.config_tool", ROBOTS[name], "--package",
         f"example-robot-data={ERD}", "--geometry", args.geometry, "-o", d / f"{name}.yaml"],
        env,
    )  # fmt: skip
    tri = re.search(
        r"triangles: (\d+) on (\d+) links.*folded joints: (\d+); dropped links: (\d+)", said
    )
    cfg = yaml.safe_load((d / f"{name}.yaml").read_text())
    chain_urdf(
        d / f"{name}.urdf",
        d / f"{name}_chain.urdf",
        cfg["robot"]["fixed_positions"] or {},
        args.geometry,
    )
    cfg["robot"]["urdf"] = f"{name}_chain.urdf"
    cfg["robot"]["geometry"] = (
        "collision"  # the chain URDF's collision elements are the chosen ones
    )
    (d / "chain.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    base = yaml.safe_load((SCENARIOS / f"{name}_geared.yaml").read_text())
    base["model"]["urdf"] = str(d / f"{name}_chain.urdf")
    # Link names of the chain, from the daemon's summary.
    check = sh([CONTACTD, "--config", d / "chain.yaml", "--check-config"], env)
    links = re.findall(r"-> (\S+) ", check)
    n = len(links)
    distal, proximal = links[-3:], links[1:-3]
    rng = np.random.default_rng(5)
    dur = float(base["duration"])
    window = (dur - 1.2, dur - 0.7)
    cases = [("free", None, None)]
    for group, pool, count in (
        ("distal", distal, args.distal),
        ("proximal", proximal, args.proximal),
    ):
        for k in range(count):
            cases.append((group, pool[k % len(pool)], 100 * len(cases) + k))
    rows = []
    for i, (group, link, seed) in enumerate(cases):
        sc = json.loads(json.dumps(base))
        sc["seed"] = 11 + i
        if link is not None:
            pt = sh([PROBE, d / f"{name}_chain.urdf", link, 1, seed], env).split()[:3]
            sc["force"] = {
                "link": link,
                "point": [float(x) for x in pt],
                "project_to_surface": True,
                "magnitude": float(rng.uniform(15.0, 40.0)),
                "onset": 1.0,
                "ramp": 0.2,
                "end": dur - 0.2,
                "direction": {
                    "type": "normal_tilt",
                    "tilt_deg": float(rng.uniform(10.0, 35.0) * rng.choice([-1.0, 1.0])),
                },
            }
        case = d / f"case_{i:02d}"
        (case.parent / f"case_{i:02d}.yaml").write_text(yaml.safe_dump(sc, sort_keys=False))
        sh([sys.executable, "-m", "contact_tools.sim", case.with_suffix(".yaml"), "-o",
            case.with_suffix(".lcmlog"), "-q"], env)  # fmt: skip
        sh([CONTACTD, "--config", d / "chain.yaml", "--replay", case.with_suffix(".lcmlog"),
            "--output", d / f"out_{i:02d}.lcmlog", "--force", "--quiet"], env)  # fmt: skip
        ev = d / f"eval_{i:02d}"
        sh([sys.executable, "-m", "contact_tools.evaluate", "--out", ev, "--window", *window,
            "--no-targets", "-q", d / f"out_{i:02d}.lcmlog"], env)  # fmt: skip
        cpf = [
            r for r in json.loads((ev / "eval.json").read_text())["rows"] if r["method"] == "cpf"
        ][0]
        rows.append((group, link, links.index(link) + 1 if link else 0, cpf))
        print(f"  {name} case {i:2d} {group:8s} {link or '-':14s} link {cpf['link']} "
              f"point {cpf['point_cm']} cm est/alt {cpf['alt_point_cm']} cm "
              f"spread {cpf['spread_cm']} "
              f"false alarms {cpf['false_alarms']}", flush=True)  # fmt: skip
    return {"name": name, "joints": n, "tri": tri.groups() if tri else None, "rows": rows}


def summary(res):
    def pick(group):
        return [r for r in res["rows"] if r[0] == group]

    out = {"robot": res["name"], "joints": res["joints"]}
    if res["tri"]:
        out.update(
            triangles=int(res["tri"][0]), folded=int(res["tri"][2]), dropped=int(res["tri"][3])
        )
    dist = pick("distal")
    pts = [r[3]["point_cm"] for r in dist if r[3]["point_cm"] is not None]
    out["distal_n"] = len(dist)
    out["distal_median_cm"] = float(np.median(pts)) if pts else None
    out["distal_p90_cm"] = float(np.percentile(pts, 90)) if pts else None
    out["distal_right_link_pct"] = (
        100.0 * np.mean([r[3]["link"] == r[2] for r in dist]) if dist else None
    )
    prox = pick("proximal")
    ok = []
    for r in prox:
        c = r[3]
        best = min(x for x in (c["point_cm"], c["alt_point_cm"], 1e9) if x is not None)
        ok.append(best <= max(2.0, 2.0 * (c["spread_cm"] or 0.0)))
    out["proximal_n"] = len(prox)
    out["proximal_mode_within_pct"] = 100.0 * np.mean(ok) if ok else None
    out["proximal_right_link_pct"] = (
        100.0 * np.mean([r[3]["link"] == r[2] for r in prox]) if prox else None
    )
    free = pick("free")
    out["false_detections"] = int(sum(r[3]["detections"] + r[3]["false_alarms"] for r in free))
    out["false_alarms_in_pushes"] = int(
        sum(r[3]["false_alarms"] for r in res["rows"] if r[0] != "free")
    )
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", nargs="+", default=["panda", "ur5"], choices=list(ROBOTS))
    p.add_argument("--distal", type=int, default=9, help="pushes on the last three links")
    p.add_argument("--proximal", type=int, default=4, help="pushes on the proximal links")
    p.add_argument(
        "--quick", action="store_true", help="CI: the Panda, 3 distal and 1 proximal push"
    )
    p.add_argument("--geometry", choices=("collision", "visual"), default="collision")
    p.add_argument("--out", default=str(ROOT / "out" / "bench_robots"))
    a = p.parse_args(argv)
    if a.quick:
        a.robots, a.distal, a.proximal = ["panda"], 3, 1
    env = dict(os.environ, CONTACT_BUILD_DIR=str(BUILD), ROS_PACKAGE_PATH=str(ERD.parent))
    env["PYTHONPATH"] = str(ROOT / "tools") + os.pathsep + env.get("PYTHONPATH", "")
    out = pathlib.Path(a.out)
    table = [summary(run_robot(name, a, env, out)) for name in a.robots]
    (out / "robots.json").write_text(json.dumps(table, indent=2))
    print("\n| robot | joints | triangles | folded | dropped | last 3 median cm | p90 cm "
          "| right link % "
          "| proximal within % | proximal right link % | false detections |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for t in table:
        f = lambda x: "n/a" if x is None else (f"{x:.2f}" if isinstance(x, float) else str(x))  # noqa: E731
        print(f"| {t['robot']} | {t['joints']} | {f(t.get('triangles'))} | {f(t.get('folded'))} | "
              f"{f(t.get('dropped'))} | {f(t['distal_median_cm'])} | {f(t['distal_p90_cm'])} | "
              f"{f(t['distal_right_link_pct'])} | {f(t['proximal_mode_within_pct'])} | "
              f"{f(t['proximal_right_link_pct'])} | {t['false_detections']} |")  # fmt: skip
    return table


if __name__ == "__main__":
    main()
