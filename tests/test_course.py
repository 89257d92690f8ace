"""The course structure of notebooks/ (no execution): unit cards, summaries, exercise/solution
pairs, the students' copies of ``make student`` (``ilcl_lite.course``), COURSE.md."""

from __future__ import annotations

import re
from pathlib import Path

import jupytext
import nbformat
import pytest

from ilcl_lite.course import CARD_FIELDS, exercise_pairs, main, student_copy, write_student

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.py"))


def _tags(cell):
    return cell.get("metadata", {}).get("tags", [])


@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_unit_card_summary_and_exercises(source):
    nb = jupytext.read(source)
    card = nb.cells[0]
    assert card.cell_type == "markdown" and card.source.startswith("# ")
    for field in CARD_FIELDS:
        assert f"**{field}" in card.source, f"{source.name}: unit card lacks {field}"
    times = re.search(r"\*\*Run time.*?(?=\n- |\Z)", card.source, re.DOTALL).group(0)
    assert re.search(r"quick[^;]*\d", times) and re.search(r"full[^.]*\d", times), times
    pairs = exercise_pairs(nb)
    assert 2 <= len(pairs) <= 4, f"{source.name}: {len(pairs)} exercises"
    summary = [i for i, c in enumerate(nb.cells)
               if c.cell_type == "markdown" and "## Summary" in c.source]
    assert summary and summary[-1] < pairs[0][0], f"{source.name}: no summary before exercises"
    for ex, sol in pairs:
        assert nb.cells[ex].source.strip() and "assert" in nb.cells[sol].source, (source.name, sol)
    # the exercises end the notebook: nothing but exercise/solution cells after the first one
    assert all(_tags(c) for c in nb.cells[pairs[0][0]:]), source.name


def test_student_copies_hold_no_solution_and_every_exercise(tmp_path):
    written = write_student(NOTEBOOKS, tmp_path)
    assert sorted(p.name for p in written) == sorted(
        [p.name for p in NOTEBOOKS] + [f"{p.stem}.ipynb" for p in NOTEBOOKS])
    for source in NOTEBOOKS:
        nb = jupytext.read(source)
        solutions = [c.source for c in nb.cells if "solution" in _tags(c)]
        exercises = [c.source for c in nb.cells if "exercise" in _tags(c)]
        rest = "\n".join(c.source for c in nb.cells if "solution" not in _tags(c))
        for copy in (jupytext.read(tmp_path / source.name),
                     nbformat.read(tmp_path / f"{source.stem}.ipynb", as_version=4)):
            assert not [c for c in copy.cells if "solution" in _tags(c)]
            assert [c.source for c in copy.cells if "exercise" in _tags(c)] == exercises
            assert len([c for c in copy.cells if "answer" in _tags(c)]) == len(solutions)
            text = "\n".join(c.source for c in copy.cells)
            for sol in solutions:                     # no line of a solution survives
                body = [ln for ln in sol.splitlines() if len(ln.strip()) > 25 and ln not in rest]
                assert body, (source.name, "a solution with no line of its own")
                assert not any(ln in text for ln in body), (source.name, body[:1])
            assert len(copy.cells) == len(nb.cells)


def _nb(*cells):
    nb = nbformat.v4.new_notebook()
    nb.cells = list(cells)
    return nb


def test_broken_structures_are_refused():
    md = nbformat.v4.new_markdown_cell
    code = nbformat.v4.new_code_cell
    ex, sol = {"tags": ["exercise"]}, {"tags": ["solution"]}
    assert exercise_pairs(_nb(md("x"), md("e", metadata=ex), code("assert 1", metadata=sol))) \
        == [(1, 2)]
    with pytest.raises(ValueError, match="cell 0 is not followed by a solution"):
        exercise_pairs(_nb(md("e", metadata=ex), code("x = 1")))
    with pytest.raises(ValueError, match="solution cell 1 does not follow an exercise"):
        exercise_pairs(_nb(md("x"), code("assert 1", metadata=sol)))
    with pytest.raises(ValueError, match="exercise cell 0 must be markdown"):
        exercise_pairs(_nb(code("e", metadata=ex), code("assert 1", metadata=sol)))
    with pytest.raises(ValueError, match="not followed"):
        student_copy(_nb(md("e", metadata=ex)))


def test_cli_writes_copies_and_reports_a_bad_source(tmp_path, capsys):
    assert main(["student", "--out", str(tmp_path / "s"), str(NOTEBOOKS[1])]) == 0
    assert (tmp_path / "s" / NOTEBOOKS[1].name).exists()
    bad = tmp_path / "bad.py"
    bad.write_text("# %% [markdown] tags=[\"exercise\"]\n# task\n\n# %%\nx = 1\n")
    assert main(["student", "--out", str(tmp_path / "s"), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: bad.py: exercise cell 0 is not followed by a solution cell"]


def test_course_md_lists_the_units_in_order_and_the_readme_links_it():
    course = (ROOT / "COURSE.md").read_text(encoding="utf-8")
    positions = [course.find(f"notebooks/{p.name}") for p in NOTEBOOKS]
    assert all(i >= 0 for i in positions), "COURSE.md misses a notebook"
    assert positions == sorted(positions), "COURSE.md lists the units out of order"
    assert "(COURSE.md)" in (ROOT / "README.md").read_text(encoding="utf-8")
