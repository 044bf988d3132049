"""A bench/ script as a module, for the tests (bench/ is no package)."""

import importlib.util
import pathlib

BENCH = pathlib.Path(__file__).resolve().parents[2] / "bench"


def load(name, module_name=None):
    """bench/<name>.py, imported under module_name (default: name)."""
    spec = importlib.util.spec_from_file_location(module_name or name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
