"""benchmarks/ORDER: `make bench` runs the lasting benchmarks in dependency order; the one-off
diagnostics (benchmarks/diagnostics/) stay out of it, and their tests out of `make test`."""

import ast
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "benchmarks"
SCRIPT = re.compile(r"benchmarks/[\w/]+\.py")


def scripts(folder: Path) -> list[str]:
    """The runnable ``folder/*.py`` (not the ``_*.py`` helper modules), repository-relative."""
    return sorted(p.relative_to(REPO).as_posix() for p in folder.glob("*.py")
                  if not p.name.startswith("_"))


LASTING, DIAGNOSTICS = scripts(BENCH), scripts(BENCH / "diagnostics")


def order() -> list[str]:
    """The scripts benchmarks/ORDER names (comments dropped), repository-relative, in order."""
    lines = (BENCH / "ORDER").read_text().splitlines()
    return ["benchmarks/" + name for line in lines if (name := line.split("#")[0].strip())]


def declared(script: str) -> tuple[list[str], list[str]]:
    """The literal module constants ``NEEDS`` and ``WRITES`` of ``script`` (parsed, not run)."""
    values = {}
    for node in ast.parse((REPO / script).read_text()).body:
        if isinstance(node, ast.AnnAssign | ast.Assign):
            for target in getattr(node, "targets", [getattr(node, "target", None)]):
                if isinstance(target, ast.Name) and target.id in ("NEEDS", "WRITES"):
                    values[target.id] = ast.literal_eval(node.value)
    assert set(values) == {"NEEDS", "WRITES"}, f"{script} declares {sorted(values)}"
    return values["NEEDS"], values["WRITES"]


def order_problems(run: list[str]) -> list[str]:
    """Every need of the scripts ``run`` in turn that no script before it has written."""
    written, problems = set(), []
    for script in run:
        needs, writes = declared(script)
        problems += [f"{script} reads {need} before a script writes it"
                     for need in needs if need not in written]
        written.update(writes)
    return problems


def test_order_names_every_lasting_benchmark_once():
    assert sorted(order()) == LASTING
    assert len(set(order())) == len(order())


def test_every_need_is_a_path_some_benchmark_writes():
    writes = {w for s in LASTING + DIAGNOSTICS for w in declared(s)[1]}
    for script in LASTING + DIAGNOSTICS:
        assert set(declared(script)[0]) <= writes, script


def test_the_order_runs_every_script_after_the_writers_of_its_needs():
    assert order_problems(order()) == []
    assert order_problems(order() + DIAGNOSTICS) == []      # a diagnostic after `make bench`
    assert any(declared(s)[0] for s in DIAGNOSTICS)         # the check has needs to check


def test_the_old_alphabetical_bench_is_caught():
    """What `make bench` ran before: every script by file name, diagnostics included."""
    by_name = sorted(LASTING + DIAGNOSTICS, key=lambda s: Path(s).name)
    early = ["benchmarks/diagnostics/action_error.py",        # all read runs table1.py writes
             "benchmarks/diagnostics/ilcl_diagnosis.py",
             "benchmarks/diagnostics/remine.py",
             "benchmarks/diagnostics/size_tradeoff.py"]
    assert order_problems(by_name) == [f"{script} reads {need} before a script writes it"
                                       for script in early for need in declared(script)[0]]


def test_make_bench_runs_the_order_and_no_diagnostic():
    out = subprocess.run(["make", "-n", "bench"], cwd=REPO, capture_output=True, text=True,
                         check=True).stdout
    assert SCRIPT.findall(out) == order()


def test_make_test_diagnostics_runs_the_diagnostics_marker():
    out = subprocess.run(["make", "-n", "test-diagnostics"], cwd=REPO, capture_output=True,
                         text=True, check=True).stdout
    assert re.search(r"-m pytest .*-m diagnostics tests", out), out


def writer_of(rel: str, writers: dict[str, str]) -> str | None:
    """The script declaring ``rel``: exactly, or by a declared name with ``<placeholder>`` parts
    (each standing for one path component's worth of characters, no ``/``)."""
    if rel in writers:
        return writers[rel]
    for declared_path, script in writers.items():
        parts = re.split(r"<[^>]+>", declared_path)
        if len(parts) > 1 and re.fullmatch("[^/]+".join(map(re.escape, parts)), rel):
            return script
    return None


def test_a_placeholder_stands_for_one_name_part():
    writers = {"benchmarks/results/crl_<settings>.md": "benchmarks/crl.py"}
    assert writer_of("benchmarks/results/crl_hidden-256.md", writers) == "benchmarks/crl.py"
    assert writer_of("benchmarks/results/crl_a/b.md", writers) is None
    assert writer_of("benchmarks/results/crl.md", writers) is None


def test_results_are_declared_by_the_script_they_name():
    writers = {w: s for s in LASTING + DIAGNOSTICS for w in declared(s)[1]}
    for folder, kind in ((BENCH / "results", LASTING),
                         (BENCH / "diagnostics" / "results", DIAGNOSTICS)):
        for path in sorted(folder.glob("*")):
            rel = path.relative_to(REPO).as_posix()
            writer = writer_of(rel, writers)
            assert writer in kind, f"{rel}: no script of {folder} declares it"
            if path.is_dir():        # study_cells/: the run folders' own JSON, copied as is
                continue
            named = SCRIPT.findall(path.read_bytes().decode("utf-8", "replace"))  # PNG: its text
            assert writer in named, f"{rel} does not name {writer}"
            assert all((REPO / s).is_file() for s in named), f"{rel} names {named}"


def _collected(*args: str) -> list[str]:
    """The test ids ``pytest --collect-only`` lists for ``args`` (the project's own options)."""
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q",
                          "-p", "no:cacheprovider", *args], cwd=REPO, capture_output=True,
                         text=True).stdout
    return [line for line in out.splitlines() if "::" in line]


def test_the_tests_of_the_diagnostics_leave_the_default_run():
    files = sorted(p.relative_to(REPO).as_posix() for p in (REPO / "tests").glob("test_*.py")
                   if p.name != Path(__file__).name
                   and 'load_benchmark("diagnostics/' in p.read_text())
    assert len(files) == 7                                   # one per tested diagnostic
    assert _collected(*files) == []
    marked = _collected("-m", "diagnostics", *files)
    assert {t.split("::")[0] for t in marked} == set(files)
