"""GA-TL-Mining on Dwyer's specification patterns: does ``mine`` find the smallest separator?

Each pattern (absence, existence, universality, precedence, response, their chains and scopes)
is a pTLTL formula over 2-3 boolean features (values 0/1, atoms ``s_i > 0.5``). Per pattern and
seed, random traces (a seeded numpy Generator; each step's features are fair coin flips) are
labelled by our robustness (positive iff rho > 0) and drawn until there are ``N`` positive and
``N`` negative traces of length ``T``. ``mine`` runs at the default MiningConfig (the paper's
budget) and with the opt-in exact search of small trees (``exact_size``), and, when the
``scarlet-ltl`` package (the bench extra) is installed, Scarlet -- an exact LTLf learner over
F G X ! & | -- runs on the same samples through its plain-text sample files, with a time limit.

Per pattern: samples separated (fitness 1.0: every positive accepted, every negative rejected),
the mean size of the returned formula against the planted one (node counts; an atom is one
node, ``!p`` in Scarlet's output counts as one node too), how many separated with at most
planted + 1 nodes, and seconds per sample; for the exact search also the trees it fitted.
Totals at the end.

Run: ``.venv/bin/python benchmarks/mining_patterns.py`` (``make bench`` runs it,
benchmarks/ORDER); ``--seeds 1 --exact 3`` for a quick look.
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ilcl_lite.logic import parse, robustness
from ilcl_lite.mining import MiningConfig, MiningData, mine
from ilcl_lite.mining.enumeration import enumerate_shapes, fit_shapes
from ilcl_lite.mining.operators import temporally_consistent

REPO = Path(__file__).resolve().parents[1]
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/mining_patterns.md"]
OUT = WRITES[0]

P, Q, R = "s0 > 0.5", "s1 > 0.5", "s2 > 0.5"          # the propositions p, q, r
NP, NQ, NR = "s0 < 0.5", "s1 < 0.5", "s2 < 0.5"       # their negations
PATTERNS = {  # Dwyer's patterns (global scope unless named), in positive normal form
    "absence": f"G {NP}",
    "existence": f"F {P}",
    "universality": f"G {P}",
    "invariance (p -> q)": f"G ({NP} | {Q})",
    "precedence (q before p, strong)": f"{NQ} U {P}",
    "precedence (p only after q)": f"G {NP} | ({NP} U {Q})",
    "response": f"G ({NP} | F {Q})",
    "bounded response (next)": f"G ({NP} | X {Q})",
    "until next (p until just before q)": f"{P} U X {Q}",
    "existence sequence (p then q)": f"F ({P} & F {Q})",
    "absence with existence": f"F {P} & G {NQ}",
    "absence after q": f"G ({NQ} | G {NP})",
    "universality after q": f"G ({NQ} | G {P})",
    "absence before r": f"G {NR} | ({NP} U {R})",
    "existence sequence (p, q, r)": f"F ({P} & F ({Q} & F {R}))",
    "response chain (p -> q then r)": f"G ({NP} | F ({Q} & F {R}))",
}
N, T, SCARLET_SECONDS = 30, 7, 20


def sample(phi, k: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """N positive and N negative random 0/1 traces (N, T, k) of ``phi``, drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    positives, negatives = [], []
    for _ in range(1000):
        traces = rng.integers(0, 2, size=(256, T, k)).astype(float)
        rho = robustness(phi, traces)
        positives += list(traces[rho > 0])
        negatives += list(traces[rho <= 0])
        if len(positives) >= N and len(negatives) >= N:
            return np.array(positives[:N]), np.array(negatives[:N])
    raise RuntimeError(f"{phi}: too few positive or negative traces after 256000 draws")


@dataclass
class Run:
    separated: bool
    size: int | None          # None: nothing returned (Scarlet timed out)
    seconds: float
    trees: int = 0            # trees the exact search fitted
    text: str = ""


class _Counter(logging.Handler):
    """Adds up the trees the exact search reports it fitted (its INFO lines)."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.trees = 0

    def emit(self, record):
        if record.msg.startswith("exact search:"):
            self.trees += record.args[0]


def run_mine(positives, negatives, config: MiningConfig, seed: int) -> Run:
    counter, log = _Counter(), logging.getLogger("ilcl_lite.mining.enumeration")
    log.addHandler(counter)
    log.setLevel(logging.INFO)
    try:
        start = time.perf_counter()
        result = mine(positives, negatives, config=config, seed=seed)
        seconds = time.perf_counter() - start
    finally:
        log.removeHandler(counter)
    return Run(result.fitness >= 1.0, result.formula.size, seconds, counter.trees,
               str(result.formula))


# ------------------------------------------------------------------------------------------
# Scarlet: plain-text sample files, run in a subprocess with a time limit
# ------------------------------------------------------------------------------------------
SCARLET_CHILD = r"""
import sys
from Scarlet.ltllearner import LTLlearner
learner = LTLlearner(input_file=sys.argv[1], timeout=float(sys.argv[2]), verbosity=0,
                     csvname=sys.argv[3])
values = learner.learn()
formula = next((v for v in values if not isinstance(v, float)), None)
if formula is not None:
    def size(f):   # nodes, !atom as one node (our atoms carry their direction)
        if f.left is None and f.right is None:
            return 1
        if f.label == "!" and f.left.left is None and f.left.right is None:
            return 1
        return 1 + sum(size(c) for c in (f.left, f.right) if c is not None)
    print(size(formula), formula.prettyPrint(top=True))
"""


def scarlet_available() -> bool:
    try:
        import Scarlet.ltllearner  # noqa: F401
    except ImportError:
        return False
    return True


def run_scarlet(positives, negatives, folder: str, name: str) -> Run:
    def lines(traces):
        return [";".join(",".join(str(int(v)) for v in step) for step in trace) + "\n"
                for trace in traces]

    path = os.path.join(folder, name + ".trace")
    with open(path, "w") as file:
        file.writelines(lines(positives) + ["---\n"] + lines(negatives))
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", SCARLET_CHILD, path, str(SCARLET_SECONDS),
                          os.path.join(folder, name + ".csv")], capture_output=True, text=True,
                         cwd=folder, timeout=SCARLET_SECONDS + 60)
    seconds = time.perf_counter() - start
    words = out.stdout.strip().splitlines()[-1].split(" ", 1) if out.stdout.strip() else []
    if not words or not words[0].isdigit():
        return Run(False, None, seconds)
    return Run(True, int(words[0]), seconds, text=words[1])   # Scarlet verifies consistency


def enumeration_cost(bound: int) -> list[str]:
    """Table rows: per feature count and size, the shapes enumerated, the candidates fitted
    (temporally consistent, with a threshold) and the seconds to fit them all on seed 0 of a
    pattern over that many features (no early stop)."""
    rows = []
    for k, name in ((2, "response"), (3, "response chain (p -> q then r)")):
        data = MiningData(*sample(parse(PATTERNS[name]), k, 0))
        fit, shapes, fitted, seconds = fit_shapes(data), 0, 0, 0.0
        for size, level in enumerate(enumerate_shapes(range(k), bound), start=1):
            candidates = [phi for phi in level if phi.n_params and temporally_consistent(phi)]
            start = time.perf_counter()
            fit(candidates)
            seconds += time.perf_counter() - start
            shapes, fitted = shapes + len(level), fitted + len(candidates)
            rows.append(f"| {k} ({name}) | {size} | {len(level)} | {shapes} | {fitted} | "
                        f"{seconds:.1f} |")
            print(rows[-1], flush=True)
    return rows


# ------------------------------------------------------------------------------------------
def cell(text: str) -> str:
    """``text`` for a markdown table cell (``|`` escaped, also inside code)."""
    return text.replace("|", "\\|")


def summary(runs: list[Run], planted: list[int], extra: bool) -> str:
    sizes = [r.size for r in runs if r.size is not None]
    close = sum(r.separated and r.size <= p + 1 for r, p in zip(runs, planted))
    cells = [f"{sum(r.separated for r in runs)}/{len(runs)}",
             f"{np.mean(sizes):.1f}" if sizes else "-", f"{close}/{len(runs)}",
             f"{np.mean([r.seconds for r in runs]):.1f}"]
    if extra:
        cells.append(f"{np.mean([r.trees for r in runs]):.0f}")
    return " | ".join(cells)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="samples per pattern")
    parser.add_argument("--exact", type=int, nargs="*", default=[4],
                        help="exact_size values to run besides the default config")
    parser.add_argument("--no-scarlet", action="store_true", help="skip the Scarlet column")
    parser.add_argument("--cost-size", type=int, default=5,
                        help="largest tree size of the enumeration cost table (0: none)")
    parser.add_argument("--out", default=OUT, help="results file (repository-relative)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    if args.cost_size < 0 or any(size < 1 for size in args.exact):
        parser.error("--cost-size must be >= 0 and every --exact size >= 1")
    started = time.perf_counter()
    configs = {"default": MiningConfig(progress=False)}
    for size in args.exact:
        configs[f"exact_size={size}"] = MiningConfig(progress=False, exact_size=size)
    use_scarlet = not args.no_scarlet and scarlet_available()
    if not args.no_scarlet and not use_scarlet:
        print("Scarlet column skipped: scarlet-ltl is not installed (pip install '.[bench]')")
    methods = list(configs) + (["Scarlet"] if use_scarlet else [])
    runs: dict[str, dict[str, list[Run]]] = {m: {} for m in methods}
    planted: dict[str, list[int]] = {}
    folder = tempfile.mkdtemp(prefix="scarlet_")
    for name, text in PATTERNS.items():
        phi = parse(text)
        k = phi.max_index + 1
        planted[name] = [phi.size] * args.seeds
        for m in methods:
            runs[m][name] = []
        for seed in range(args.seeds):
            positives, negatives = sample(phi, k, seed)
            for label, config in configs.items():
                runs[label][name].append(run_mine(positives, negatives, config, seed))
            if use_scarlet:
                runs["Scarlet"][name].append(
                    run_scarlet(positives, negatives, folder, f"p{len(planted)}_{seed}"))
        line = "  ".join(f"{m}: {sum(r.separated for r in runs[m][name])}/{args.seeds} "
                         f"size {[r.size for r in runs[m][name]]}" for m in methods)
        print(f"{name:34s} planted {phi.size:2d} | {line}", flush=True)

    header = ["pattern", "planted", "size"]
    table = []
    for name, text in PATTERNS.items():
        cells = [f"{name}: `{cell(text)}`", str(planted[name][0])]
        for m in methods:
            sizes = [str(r.size) if r.size is not None else "-" for r in runs[m][name]]
            seps = sum(r.separated for r in runs[m][name])
            secs = np.mean([r.seconds for r in runs[m][name]])
            cells.append(f"{seps}/{args.seeds}, {' '.join(sizes)}, {secs:.1f}s")
        table.append("| " + " | ".join(cells) + " |")
    header = ["pattern (planted formula)", "planted size"] + [
        f"{m}: separated, sizes, s/sample" for m in methods]
    totals = ["| method | separated | mean size | separated, size <= planted + 1 | s/sample "
              "| trees fitted by the exact search |", "|---|---|---|---|---|---|"]
    flat_planted = [p for name in PATTERNS for p in planted[name]]
    for m in methods:
        flat = [r for name in PATTERNS for r in runs[m][name]]
        totals.append(f"| {m} | {summary(flat, flat_planted, True)} |")
    for line in totals:
        print(line)
    cost = enumeration_cost(args.cost_size) if args.cost_size else []
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                            capture_output=True, text=True).stdout.strip() or "unknown"
    wall = time.perf_counter() - started
    command = " ".join([".venv/bin/python", "benchmarks/mining_patterns.py",
                        *(sys.argv[1:] if argv is None else argv)])
    examples = [f"- {name}: " + ", ".join(f"{m} `{runs[m][name][0].text}`" for m in methods)
                for name in PATTERNS]
    report = "\n".join([
        "# GA-TL-Mining on Dwyer's specification patterns",
        "",
        f"Written by `{command}` at commit {commit}; wall time {wall / 60:.1f} min on "
        f"{platform.machine()} (one process, one core; the machine was shared, so seconds are "
        f"noisy).",
        "",
        f"{args.seeds} samples per pattern: {N} positive and {N} negative random 0/1 traces of "
        f"length {T} labelled by our robustness. Separated: fitness 1.0. Sizes: nodes of the "
        f"returned formula (an atom, `!p` included, is one node). Scarlet: time limit "
        f"{SCARLET_SECONDS} s per sample, operators F G X ! & | (no U), `-`: none found.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *table,
        "",
        "Totals (trees fitted: by the exact search, its sizes up to the first that separates):",
        "",
        *totals,
        "",
        "What the exact search costs: shapes per size (all, cumulative), the candidates among "
        "them (temporally consistent, with a threshold; cumulative) and the seconds to fit "
        "every candidate up to that size (cumulative) on one sample:",
        "",
        "| features | size | shapes | shapes up to size | candidates up to size | seconds |",
        "|---|---|---|---|---|---|",
        *cost,
        "",
        "Returned formula on seed 0:",
        "",
        *examples,
        "",
    ])
    path = REPO / args.out
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(report)
    print(f"wrote {args.out} ({wall / 60:.1f} min)")


if __name__ == "__main__":
    main()
