"""benchmarks/diagnostics/transfer_navigation.py: its table comes from kept records of the
same settings."""

import json
import types
from pathlib import Path

import pytest

pytestmark = pytest.mark.diagnostics  # benchmarks/diagnostics/: make test-diagnostics


@pytest.fixture()
def bench(load_benchmark, tmp_path, monkeypatch):
    module = load_benchmark("diagnostics/transfer_navigation", "transfer_benchmark")
    monkeypatch.setattr(module, "ROOT", tmp_path / "runs")
    monkeypatch.setattr(module, "RESULTS", tmp_path / "table.md")
    return module


def _args(**kw):
    return types.SimpleNamespace(**({"variants": 2, "n": 10, "seed": 0} | kw))


def _write(bench, name, args, vrs, seed=0):
    folder = bench.folder_of(name)
    (folder / "transfer").mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps(bench.identity(name, args)))
    for v, vr in enumerate(vrs):
        rec = {"VR": vr, "REW": 0.5, "TR": 0.01, "n": args.n, "seed": seed, "seconds": 1.0}
        (folder / "transfer" / f"test_{v}.json").write_text(json.dumps(rec))


def test_collect_averages_the_kept_environments(bench):
    args = _args()
    _write(bench, "gt", args, [10.0, 30.0])
    bench.collect(["gt"], args)
    row = [ln for ln in bench.RESULTS.read_text().splitlines() if ln.startswith("| gt")]
    assert len(row) == 1
    assert "10.0 / 0.500 | 30.0 / 0.500 | 20.0 | 0.500 | 0.0100 |" in row[0]


def test_collect_skips_other_settings_and_unfinished_runs(bench, capsys):
    _write(bench, "gt", _args(n=99), [10.0, 30.0])          # kept with another episode count
    _write(bench, "paper", _args(), [10.0])                 # one environment of two
    bench.collect(["gt", "paper", "round5"], _args())
    out = capsys.readouterr().out
    assert "gt: no run with these settings" in out
    assert "paper: 1 environments unfinished" in out
    assert "round5: no run with these settings" in out
    assert not [ln for ln in bench.RESULTS.read_text().splitlines() if ln.startswith("| ")
                and not ln.startswith("| formula")]


def test_a_folder_of_other_settings_is_refused_naming_the_keys(bench):
    _write(bench, "gt", _args(seed=1), [])
    with pytest.raises(ValueError, match=r"different settings \(seed\)"):
        bench.run("gt", _args())


def test_free_text_formulas_get_their_own_folder(bench):
    a, b = bench.folder_of("pR_dist > 0.3"), bench.folder_of("pR_dist < 0.3")
    assert a != b and a.parent == b.parent == bench.ROOT
    assert bench.folder_of("gt").name == "gt"


def test_its_runs_are_kept_in_the_repositorys_runs_folder(load_benchmark):
    module = load_benchmark("diagnostics/transfer_navigation", "transfer_benchmark")
    repo = Path(__file__).resolve().parents[1]
    assert module.ROOT == repo / "runs" / "transfer-navigation"
