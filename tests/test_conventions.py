"""Conventions of the project's text: it stands alone, and it cites the paper's equations by the
numbers the compiled paper prints."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tracked_text_files():
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True)
    for name in out.stdout.splitlines():
        path = ROOT / name
        if path.suffix in {".py", ".md", ".toml", ".txt", ".cfg"} or name in {"Makefile"}:
            if path.exists():
                yield name, path.read_text(encoding="utf-8", errors="replace")


def test_no_file_points_outside_the_project():
    this = Path(__file__).relative_to(ROOT).as_posix()
    bad = [name for name, text in _tracked_text_files()
           if name != this and re.search(r"DESIGN\.md|\.\./shared", text)]
    assert not bad, f"files cite a design document the project does not ship: {bad}"
    assert (ROOT / "docs" / "semantics.md").exists()


# The numbered display rows of the paper's tex: (3) problem, (4) constraint player, (5) policy
# player, (6) fitness, (9) regularised fitness, (10) dense cost, (11) redistribution,
# (12) Lagrangian, (13) selection; the threshold d of IV-C is inline text, not numbered.
def test_equations_are_cited_by_the_compiled_papers_numbers():
    import importlib

    ilcl, fitness, costs, lagrange = (importlib.import_module(f"ilcl_lite.{m}") for m in (
        "ilcl", "mining.fitness", "rl.costs", "rl.lagrange"))

    assert "Eq. (6)" in fitness.fitness.__doc__
    assert "Eq. (9)" in fitness.regularized_fitness.__doc__
    assert "Eq. (10)" in costs.dense_cost.__doc__
    assert "Eq. (11)" in costs.step_costs.__doc__
    assert "Eq." not in costs.cost_threshold.__doc__
    assert "Eq. 12" in lagrange.__doc__
    assert "Eq. (13)" in ilcl.expert_action_error.__doc__
    assert "Eq. 4" in ilcl.mine_round.__doc__


def test_no_citation_past_the_papers_last_equation():
    cited = re.compile(r"(?<![A-Za-z])Eqs?\.\s?\(?(\d+)\)?(?:\s*[-–]\s*\(?(\d+)\)?)?")
    bad = []
    for name, text in _tracked_text_files():
        for line in text.splitlines():
            if "Schulman" in line:        # GAE's own equation, not the paper's
                continue
            for m in cited.finditer(line):
                if any(g and int(g) > 13 for g in m.groups()):
                    bad.append(f"{name}: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_ci_lints_before_it_tests():
    import tomllib

    ruff = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["ruff"]
    assert ruff["line-length"] == 100
    steps = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()
             if line.strip().startswith("make ")]
    assert steps == ["make lint", "make test"]
    lock = (ROOT / "environment.lock").read_text().splitlines()
    assert any(line.startswith("ruff==") for line in lock)
