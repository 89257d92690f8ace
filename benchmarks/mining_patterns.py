"""GA-TL-Mining on Dwyer's specification patterns: does ``mine`` find the smallest separator?

Each pattern (absence, existence, universality, precedence, response, their chains and scopes)
is a pTLTL formula over 2-3 boolean features (values 0/1, atoms ``s_i > 0.5``). Per pattern and
seed, random traces (a seeded numpy Generator; each step's features are fair coin flips) are
labelled by our robustness (positive iff rho > 0) and drawn until there are ``N`` positive and
``N`` negative traces of length ``T``. ``mine`` runs at the default MiningConfig (exact search of
small trees, anytime GA, smallest best tree, readable thresholds) and at the paper's
(``MiningConfig.paper()``: 5 generations, Eq. (9) winner), and, when the ``scarlet-ltl``
package (the bench extra) is installed, Scarlet -- an exact LTLf learner over F G X ! & | --
runs on the same samples through its plain-text sample files, with a time limit.

Per pattern: samples separated (fitness 1.0: every positive accepted, every negative rejected),
the sizes of the returned formulas against the planted one (node counts; an atom is one node,
``!p`` in Scarlet's output counts as one node too), and seconds per sample. Then the issue's
acceptance lines, two further cases and the cost of the exact search:

- the nested planted formula of tests/test_mining.py (random walks on an 11-value grid, 100
  positive and 100 negative traces) on seeds 0-5, with held-out traces;
- the Table I ground truths on task-shaped data: each task's demonstrations, unconstrained
  goal-seeking rollouts and rollouts switching from the expert to the goal-seeking policy at a
  random step, labelled by GT, mined over GT's features, and the share of fresh expert rollouts
  the mined formula accepts;
- seconds of the exact search beside the paper's GA on the same data (round-1 data of the game).

Run: ``.venv/bin/python benchmarks/mining_patterns.py`` (``make bench`` runs it,
benchmarks/ORDER); ``--seeds 1 --no-scarlet`` for a quick look.
"""

from __future__ import annotations

import argparse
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
    trees: int = 0            # trees the exact search evaluated
    text: str = ""


def run_mine(positives, negatives, config: MiningConfig, seed: int, dims=None):
    start = time.perf_counter()
    result = mine(positives, negatives, config=config, seed=seed, dims=dims)
    seconds = time.perf_counter() - start
    return Run(result.fitness >= 1.0, result.formula.size, seconds, result.report.exact_trees,
               str(result.formula)), result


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
# the nested planted formula and the Table I ground truths on task-shaped data
# ------------------------------------------------------------------------------------------
NESTED = "s0 < 0.55 U (s1 > 0.35 R s2 < 0.75)"


def walks(rng, n, T=15, k=3):
    """Random walks on the grid {0, 0.1, ..., 1} (tests/test_mining.py's traces)."""
    steps = rng.integers(-1, 2, size=(n, T, k))
    start = rng.integers(0, 11, size=(n, 1, k))
    return np.clip(start + np.cumsum(steps, axis=1), 0, 10) / 10.0


def nested_rows(seeds: int) -> list[str]:
    traces = walks(np.random.default_rng(0), 8000)
    ok = robustness(parse(NESTED), traces) > 0
    rows = []
    for seed in range(seeds):
        run, result = run_mine(traces[ok][:100], traces[~ok][:100], MiningConfig(progress=False),
                               seed)
        held = ((robustness(result.formula, traces[ok][100:]) > 0).mean(),
                (robustness(result.formula, traces[~ok][100:]) <= 0).mean())
        rows.append(f"| {seed} | `{cell(run.text)}` | {run.size} | {result.fitness:.3f} | "
                    f"{held[0]:.3f} / {held[1]:.3f} | {run.seconds:.1f} | "
                    f"{cell(result.report.stopped)} |")
        print(rows[-1], flush=True)
    return rows


class Switching:
    """The task's expert until step ``switch``, then its unconstrained goal-seeking policy: the
    traces break GT in whatever way the shortcut from that point does (or keep it)."""

    def __init__(self, expert, shortcut, switch: int):
        self.expert, self.shortcut, self.switch, self.t = expert, shortcut, switch, 0

    def reset(self, env) -> None:
        self.expert.reset(env)
        self.shortcut.reset(env)
        self.t = 0

    def __call__(self, obs):
        self.t += 1
        return (self.expert if self.t <= self.switch else self.shortcut)(obs)


def task_data(task: str, n: int = 60, seed: int = 0):
    """Positives (GT-satisfying) and negatives (GT-violating) of ``task``: the committed
    demonstrations and unconstrained rollouts, and ``n`` switching rollouts (switch step
    uniform over the horizon), labelled by GT; plus 20 fresh expert rollouts (held out)."""
    from ilcl_lite.data import load_demos, load_unconstrained
    from ilcl_lite.data.make_demos import generate, make_task_env
    from ilcl_lite.envs.experts import make_expert, make_unconstrained, rollout
    from ilcl_lite.task_specs import get_task

    gt = get_task(task).gt_formula()
    env = make_task_env(task, split="train")
    rng = np.random.default_rng([seed, 5])
    horizon = load_demos(task).states.shape[1] - 1
    switching = []
    for j in range(n):
        policy = Switching(make_expert(task, rng=np.random.default_rng([seed, 6, j])),
                           make_unconstrained(task), int(rng.integers(0, horizon)))
        switching.append(rollout(env, policy, int(rng.integers(2**31 - 1))).states)
    env.close()
    traces = np.concatenate([load_unconstrained(task).states, np.stack(switching)])
    ok = robustness(gt, traces) > 0
    fresh = generate(task, "expert", n=20, base_seed=777).states
    return np.concatenate([load_demos(task).states, traces[ok]]), traces[~ok], fresh


def task_rows() -> list[str]:
    from ilcl_lite.logic import to_text
    from ilcl_lite.task_specs import TASKS, get_task

    rows = []
    for task in TASKS:
        spec = get_task(task)
        gt = spec.gt_formula()
        dims = sorted({a.index for a in gt.atoms})
        experts, learners, fresh = task_data(task)
        cells = [task, f"`{cell(to_text(gt, spec.feature_names))}` ({gt.size})",
                 f"{len(experts)} / {len(learners)}"]
        for config in (MiningConfig(progress=False), MiningConfig.paper(progress=False)):
            run, result = run_mine(experts, learners, config, 0, dims=dims)
            report = result.report
            accepted = (robustness(result.formula, fresh) > 0).mean()
            cells += [f"`{cell(to_text(result.formula, spec.feature_names))}` ({run.size}), "
                      f"fitness {result.fitness:.3f}, fresh experts {accepted:.0%}",
                      f"{report.exact_seconds:.1f} + {run.seconds - report.exact_seconds:.1f}"]
        rows.append("| " + " | ".join(cells) + " |")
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
    parser.add_argument("--nested-seeds", type=int, default=6,
                        help="seeds of the nested planted formula (0: skip)")
    parser.add_argument("--no-tasks", action="store_true", help="skip the Table I GT cases")
    parser.add_argument("--no-scarlet", action="store_true", help="skip the Scarlet column")
    parser.add_argument("--cost-size", type=int, default=4,
                        help="largest tree size of the enumeration cost table (0: none)")
    parser.add_argument("--out", default=OUT, help="results file (repository-relative)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    if args.cost_size < 0 or args.nested_seeds < 0:
        parser.error("--cost-size and --nested-seeds must be >= 0")
    started = time.perf_counter()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,       # the code run
                            capture_output=True, text=True).stdout.strip() or "unknown"
    configs = {"default": MiningConfig(progress=False),
               "paper": MiningConfig.paper(progress=False)}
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
                runs[label][name].append(run_mine(positives, negatives, config, seed)[0])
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
              "| trees evaluated by the exact search |", "|---|---|---|---|---|---|"]
    flat_planted = [p for name in PATTERNS for p in planted[name]]
    for m in methods:
        flat = [r for name in PATTERNS for r in runs[m][name]]
        totals.append(f"| {m} | {summary(flat, flat_planted, True)} |")
    for line in totals:
        print(line)
    default = [r for name in PATTERNS for r in runs["default"][name]]
    close = sum(r.separated and r.size <= p + 1 for r, p in zip(default, flat_planted))
    slowest = max(r.seconds for r in default)
    acceptance = [
        f"- every sample separated at the default: {sum(r.separated for r in default)}/"
        f"{len(default)} ({'met' if all(r.separated for r in default) else 'NOT met'})",
        f"- size <= planted + 1 on at least 90%: {close}/{len(default)} "
        f"({'met' if close >= 0.9 * len(default) else 'NOT met'})",
        f"- at most 10 s per sample: slowest {slowest:.1f} s "
        f"({'met' if slowest <= 10 else 'NOT met'})",
    ]
    for line in acceptance:
        print(line, flush=True)
    nested = nested_rows(args.nested_seeds) if args.nested_seeds else []
    tasks = [] if args.no_tasks else task_rows()
    cost = enumeration_cost(args.cost_size) if args.cost_size else []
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
        "Totals (trees evaluated by the exact search: truth tables on these boolean features, "
        "up to the first perfect separator or its budget):",
        "",
        *totals,
        "",
        "Acceptance (issue: GA-TL-Mining finds the smallest separating formula):",
        "",
        *acceptance,
        "",
        f"The nested planted formula `{cell(NESTED)}` (5 nodes) of tests/test_mining.py at the "
        "default config: 100 positive and 100 negative random walks on the 11-value grid; "
        "held out: the other 7800 traces (share of positives accepted / negatives rejected). "
        "The paper's GA found it on 2 of these 6 seeds.",
        "",
        "| seed | returned | size | fitness | held out | s | stopped |",
        "|---|---|---|---|---|---|---|",
        *nested,
        "",
        "Table I ground truths on task-shaped data: the committed demonstrations, the committed "
        "unconstrained goal-seeking rollouts and 60 rollouts that follow the expert and switch "
        "to the goal-seeking policy at a random step, labelled by GT (positives: accepted); "
        "mining over GT's features, seed 0. A perfect "
        "separator (fitness 1) classifies every trace as GT does, i.e. is equivalent to GT on "
        "the data; 'fresh experts': the share of 20 new expert rollouts (base seed 777) it "
        "accepts. Seconds: the exact search + the rest (the paper's config has no exact "
        "search), the cost the exact search would add to a game round's mining.",
        "",
        "| task | GT (nodes) | positives / negatives | default: returned (nodes) | default s "
        "| paper: returned (nodes) | paper s |",
        "|---|---|---|---|---|---|---|",
        *tasks,
        "",
        "What the exact search by fitted shapes (continuous features) costs: shapes per size "
        "(all, cumulative), the candidates among them (temporally consistent, with a threshold; "
        "cumulative) and the seconds to fit every candidate up to that size (cumulative) on one "
        "sample:",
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
