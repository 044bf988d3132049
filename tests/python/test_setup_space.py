"""scripts/need_space.sh: set-up stops on a full disk before an install, naming
the folder, the free and the needed megabytes and the setting that moves it."""

import os
import pathlib
import re
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "need_space.sh"


def _need(folder, megabytes, variable="VENV="):
    cmd = f'. "{SCRIPT}"; need_space "$1" "$2" "a new Python environment" "$3"; echo passed'
    return subprocess.run(
        ["bash", "-c", cmd, "need_space", str(folder), str(megabytes), variable],
        capture_output=True,
        text=True,
        timeout=30,
    )


def _free_mb(folder):
    st = os.statvfs(folder)
    return st.f_bavail * st.f_frsize // (1024 * 1024)


def test_enough_space_goes_on(tmp_path):
    r = _need(tmp_path, 1)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "passed"
    assert r.stderr == ""


def test_too_little_space_stops_naming_folder_figures_and_setting(tmp_path):
    # A folder that does not exist yet: its nearest existing parent is measured.
    folder = tmp_path / "not" / "yet" / ".venv"
    free = _free_mb(tmp_path)
    want = free + 10_000_000  # ten terabytes more than the disk has
    r = _need(folder, want, "VENV=")
    assert r.returncode == 1
    assert "passed" not in r.stdout
    m = re.search(r"only (\d+) MB free on the disk of (\S+) \(df (\S+)\);", r.stderr)
    assert m, r.stderr
    assert abs(int(m.group(1)) - free) <= 200  # df's figure, read a moment later
    assert m.group(2) == str(folder)
    assert m.group(3) == str(tmp_path)
    assert f"needs about {want} MB" in r.stderr
    assert "point VENV= at another disk" in r.stderr


def test_threshold_is_the_free_figure(tmp_path):
    # Just below what is free passes, far above it stops: the comparison is
    # against the disk's own figure, not a fixed one.
    free = _free_mb(tmp_path)
    assert _need(tmp_path, max(free - 200, 1)).returncode == 0
    assert _need(tmp_path, free + 200).returncode == 1
