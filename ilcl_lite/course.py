"""The course in ``notebooks/``: exercise and solution cells, and the students' copies.

Every notebook (a jupytext py:percent file, ``notebooks/NAME.py``) opens with a *unit card* (a
markdown cell naming the goals, prerequisites, paper sections and run times), ends with a summary
and poses exercises: a markdown cell tagged ``exercise`` states the task and the code cell right
after it, tagged ``solution``, computes the answer and asserts on it (so running the notebook
tests the solution).

- ``exercise_pairs(nb)`` -- the (exercise, solution) cell indices; ValueError naming the cell when
  the structure is broken (a solution not right after an exercise, an exercise without one).
- ``student_copy(nb)`` -- a copy with every solution cell replaced by an empty code cell tagged
  ``answer`` (where the student works); exercise cells and everything else are kept.
- ``write_student(sources, out_dir)`` -- ``NAME.py`` (py:percent) and ``NAME.ipynb`` per source.

``python -m ilcl_lite.course student [--out DIR] [NOTEBOOK.py ...]`` is what ``make student`` runs.
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

__all__ = ["CARD_FIELDS", "exercise_pairs", "student_copy", "write_student", "main"]

CARD_FIELDS = ("Goals", "Prerequisites", "Paper", "Run time")
EXERCISE, SOLUTION, ANSWER = "exercise", "solution", "answer"


def _tags(cell) -> list[str]:
    return list(cell.get("metadata", {}).get("tags", []))


def exercise_pairs(nb) -> list[tuple[int, int]]:
    """Cell indices (exercise, solution) of ``nb`` (an nbformat notebook), in order.

    An ``exercise`` cell is markdown and is followed by exactly one ``solution`` code cell.
    """
    cells = nb.cells
    pairs = []
    for i, cell in enumerate(cells):
        tags = _tags(cell)
        if EXERCISE in tags and SOLUTION in tags:
            raise ValueError(f"cell {i} is tagged both exercise and solution")
        if EXERCISE in tags:
            if cell.cell_type != "markdown":
                raise ValueError(f"exercise cell {i} must be markdown, is {cell.cell_type}")
            nxt = cells[i + 1] if i + 1 < len(cells) else None
            if nxt is None or SOLUTION not in _tags(nxt):
                raise ValueError(f"exercise cell {i} is not followed by a solution cell")
            pairs.append((i, i + 1))
        elif SOLUTION in tags:
            if cell.cell_type != "code":
                raise ValueError(f"solution cell {i} must be code, is {cell.cell_type}")
            if i == 0 or EXERCISE not in _tags(cells[i - 1]):
                raise ValueError(f"solution cell {i} does not follow an exercise cell")
    return pairs


def student_copy(nb):
    """A deep copy of ``nb`` whose solution cells are empty ``answer`` code cells."""
    import nbformat

    exercise_pairs(nb)                                   # refuse a broken structure
    out = copy.deepcopy(nb)
    for i, cell in enumerate(out.cells):
        if SOLUTION in _tags(cell):
            out.cells[i] = nbformat.v4.new_code_cell(
                "# your answer: compute it, then assert what you expect",
                metadata={"tags": [ANSWER]})
    for cell in out.cells:                               # no outputs of the sources
        if cell.cell_type == "code":
            cell["outputs"], cell["execution_count"] = [], None
    return out


def write_student(sources, out_dir) -> list[Path]:
    """Write the student copy of each jupytext source as ``out_dir/NAME.py`` and ``NAME.ipynb``."""
    import jupytext
    import nbformat

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for source in map(Path, sources):
        if source.suffix != ".py" or not source.is_file():
            raise ValueError(f"not a jupytext .py notebook: {source}")
        try:
            nb = student_copy(jupytext.read(source))
        except ValueError as e:
            raise ValueError(f"{source.name}: {e}") from None
        py, ipynb = out_dir / source.name, out_dir / f"{source.stem}.ipynb"
        jupytext.write(nb, py, fmt="py:percent")
        nbformat.validate(nb)
        nbformat.write(nb, ipynb)
        written += [py, ipynb]
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ilcl_lite.course")
    sub = parser.add_subparsers(dest="command", required=True)
    st = sub.add_parser("student", help="copies of the notebooks without the solution cells")
    st.add_argument("--out", default="runs/student", help="output folder (default runs/student)")
    st.add_argument("notebooks", nargs="*", help="sources (default: notebooks/*.py)")
    args = parser.parse_args(argv)
    sources = args.notebooks or sorted(Path("notebooks").glob("*.py"))
    if not sources:
        parser.error("no notebooks given and none in notebooks/")
    try:
        written = write_student(sources, args.out)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {len(written)} files ({len(written) // 2} notebooks) to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
