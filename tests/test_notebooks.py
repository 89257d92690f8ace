"""Every notebook runs end to end at its quick parameters.

Each ``notebooks/*.py`` (a jupytext py:percent file) is converted to ``.ipynb`` in the test's tmp
dir and executed with papermill, ``parameters={"quick": True}``, with the repository root as the
working directory (as ``make notebook`` does, so a notebook may write under ``runs/``). Any cell
error fails the test (papermill raises ``PapermillExecutionError``); each cell has a time limit.

Kernel: ``ilcl_lite``, which ``make venv`` registers inside the venv. If that kernel is missing, or
is registered outside the environment running pytest, the ``python3`` kernel is used instead:
jupyter_client starts it with the interpreter running pytest. Either way the notebook sees the
environment under test.

The kernel is started with matplotlib's inline backend (``MPLBACKEND`` removed, so ipykernel
picks its default), i.e. figures are rendered exactly as in ``make demo``.

The course's exercises (``ilcl_lite.course``): each ``solution`` cell computes its answer and
asserts on it, so this run tests every solution; the test also checks that every solution cell
ran and that a notebook's solutions together stay within ``SOLUTION_BUDGET_S`` (papermill's
per-cell durations), which keeps ``make test`` inside its time limit.

Outputs stay short: an executed notebook holds at most ``MAX_OUTPUT_LINES`` lines of text
(``ilcl_lite.course.output_lines``; each text refresh of a progress bar counts), so a run leaves
no thousand-line trail of bars; ``ILCL_LITE_VIEWER=0`` keeps the inline rerun viewer out.
"""

from __future__ import annotations

import sys
from pathlib import Path

import jupytext
import nbformat
import papermill as pm
import pytest
from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

from ilcl_lite.course import output_lines

REPO_ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((REPO_ROOT / "notebooks").glob("*.py"))
CELL_TIMEOUT_S = 600
SOLUTION_BUDGET_S = 30.0
MAX_OUTPUT_LINES = 200
KERNEL = "ilcl_lite"


def _kernel_name() -> str:
    """``ilcl_lite`` if registered in this environment, else ``python3``."""
    try:
        spec = KernelSpecManager().get_kernel_spec(KERNEL)
    except NoSuchKernel:
        return "python3"
    # Registered with --sys-prefix in this very environment (not a user-wide spec of another venv)?
    if Path(spec.resource_dir).resolve().is_relative_to(Path(sys.prefix).resolve()):
        return KERNEL
    return "python3"


@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_quick(source: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MPLBACKEND", raising=False)
    monkeypatch.setenv("ILCL_LITE_VIEWER", "0")
    kernel = _kernel_name()
    nb = jupytext.read(source)
    # As `jupytext --set-kernel` does for `make notebook`; papermill needs the language to inject.
    nb.metadata["kernelspec"] = {"name": kernel, "display_name": kernel, "language": "python"}
    unexecuted = tmp_path / f"{source.stem}.ipynb"
    nbformat.write(nb, unexecuted)
    executed = tmp_path / f"{source.stem}.out.ipynb"
    pm.execute_notebook(
        str(unexecuted),
        str(executed),
        parameters={"quick": True},
        kernel_name=kernel,
        language="python",
        cwd=str(REPO_ROOT),
        execution_timeout=CELL_TIMEOUT_S,
        progress_bar=False,
    )
    out = nbformat.read(executed, as_version=4)
    lines = output_lines(out)
    assert lines <= MAX_OUTPUT_LINES, f"{source.stem}: its outputs hold {lines} lines of text"
    solutions = [c for c in out.cells if "solution" in c.metadata.get("tags", [])]
    assert solutions and all(c.execution_count is not None for c in solutions)
    seconds = sum(c.metadata.get("papermill", {}).get("duration") or 0.0 for c in solutions)
    assert seconds < SOLUTION_BUDGET_S, f"{source.stem}: solution cells took {seconds:.1f} s"
