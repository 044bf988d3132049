"""pytest set-up for the Python tools' tests.

Puts the working tree's tools/ package first on sys.path (so the tests check
this checkout, installed or not) and the generated LCM types on it: the
directory named by CONTACT_LCM_PY if set, else <repo>/build/lcm_py.
"""

import os
import pathlib
import sys

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
LCM_PY_DIR = pathlib.Path(os.environ.get("CONTACT_LCM_PY") or REPO_ROOT / "build" / "lcm_py")

sys.path.insert(0, str(REPO_ROOT / "tools"))
if LCM_PY_DIR.is_dir():
    sys.path.insert(0, str(LCM_PY_DIR))


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "net: needs a private network namespace (unshare -n, root) for udpm; "
        "deselect with -m 'not net'",
    )


@pytest.fixture(scope="session")
def repo_root():
    """The repository's root directory."""
    return REPO_ROOT


@pytest.fixture(scope="session")
def scenario_dir():
    """config/scenarios of this checkout."""
    return REPO_ROOT / "config" / "scenarios"


@pytest.fixture(scope="session")
def urdf_path():
    """The reference robot's URDF."""
    return REPO_ROOT / "config" / "lwr4plus" / "lwr4plus.urdf"


@pytest.fixture(scope="session")
def lcm_types():
    """The generated contact_estimation package; fails (not skips) when it
    has not been generated, since the log tests must run."""
    try:
        import contact_estimation
    except ImportError:
        pytest.fail(
            f"generated LCM types not found in {LCM_PY_DIR}: build "
            "the project or set CONTACT_LCM_PY"
        )
    return contact_estimation
