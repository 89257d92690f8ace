"""Fixtures shared by the test files: the benchmark-script loader and the quick ILCL run."""

import importlib.util
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCHMARKS = REPO / "benchmarks"


def _load_benchmark(stem: str, name: str | None = None):
    """A fresh module of ``benchmarks/<stem>.py`` (``stem`` e.g. ``"baselines"`` or
    ``"diagnostics/size_penalty"``), registered in ``sys.modules`` as ``name`` (default: the
    file's stem; dataclasses look their module up there); the script's folder is importable
    while it runs, for the scripts that import each other."""
    path = BENCHMARKS / f"{stem}.py"
    spec = importlib.util.spec_from_file_location(name or path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    sys.path.insert(0, str(path.parent))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(path.parent))
    return module


@pytest.fixture(scope="session")
def load_benchmark():
    """``load_benchmark(stem, name=None)``: a fresh module of ``benchmarks/<stem>.py``."""
    return _load_benchmark


@pytest.fixture(scope="session")
def quick_ilcl():
    """The quick ILCL run on Navigation-GT1, seed 0, in ``runs/quick/navigation-gt1/0/`` (what
    ``python -m ilcl_lite learn --budget quick`` and notebooks 00/06/07 use): the first user
    computes it, the others resume from its finished rounds."""
    from ilcl_lite.cli import default_out
    from ilcl_lite.ilcl import learn

    return learn("navigation-gt1", budget="quick", seed=0,
                 out_dir=REPO / default_out("navigation-gt1", 0, "quick"), resume=True,
                 progress=False)


# `make test` runs two pytest-xdist workers (`-n 2 --dist loadgroup`).  The tests that compute or
# resume the shared quick run above (`runs/quick/navigation-gt1/0/`) must not race for it, so they
# form one group, which a single worker runs in order: the test files that use `quick_ilcl` and
# the notebooks that open the same folder.
QUICK_RUN_FILES = ("test_ilcl.py", "test_cli.py")
QUICK_RUN_NOTEBOOKS = ("00_quickstart", "06_ilcl_navigation", "07_transfer", "09_baselines")


def pytest_collection_modifyitems(config, items):
    group = pytest.mark.xdist_group("quick-ilcl-run")
    for item in items:
        notebook = item.nodeid.startswith("tests/test_notebooks.py") and any(
            f"[{stem}]" in item.nodeid for stem in QUICK_RUN_NOTEBOOKS)
        if item.path.name in QUICK_RUN_FILES or notebook:
            item.add_marker(group)
