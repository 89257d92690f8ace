"""TLTL -> DFA speed and size: ours vs flloat's ``to_automaton()`` and ltlf2dfa (MONA).

For each ground-truth formula of Table I and a few random formulas with 3-8 atoms, prints

- our cold build time (shape cache cleared before every build) and our number of states,
- flloat's ``to_automaton()`` time and states (pure-Python LTLf -> DFA, a test extra; run in a
  subprocess with a time limit, reported as ``>limit`` when it does not finish),
- ltlf2dfa's ``to_dfa()`` time and states when the Debian ``mona`` binary is installed,
- the ratios (target: at least 100x faster than both, every Table I formula under 50 ms) and
  whether the state counts agree up to conventions: flloat and MONA keep the empty trace, so
  their initial state may be one our minimisation merges (ours == theirs or theirs - 1),

then ``run`` throughput: ``dfa.accepts`` on N = 1000 trajectories of T = 50 steps against
``satisfied`` by robustness on the same batch (both include their input checks).

The peers get the same propositional skeleton: every distinct literal becomes a proposition
``p0, p1, ...`` (the slotted formula of ``ilcl_lite.logic.progression``).

Run: ``.venv/bin/python benchmarks/dfa.py [--flloat-timeout S] [--quick]``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import re
import shutil
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _timing import best_time  # noqa: E402

from ilcl_lite.logic import satisfied, to_dfa, to_text  # noqa: E402
from ilcl_lite.logic import automaton  # noqa: E402
from ilcl_lite.logic.progression import slotted, to_formula, to_ltlf  # noqa: E402
from ilcl_lite.logic.syntax import (Always, And, Atom, Eventually, Next,  # noqa: E402
                                    Not, Or, Release, Until)
from ilcl_lite.task_specs import TASKS  # noqa: E402

N, T = 1000, 50
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = []


def random_formula(rng: np.random.Generator, n_atoms: int, k: int = 10):
    """A GA-like random tree over ``n_atoms`` distinct atoms: binary combinations, unary
    temporal wrappers with probability 0.35, a temporal root."""
    nodes = [Atom(int(rng.integers(k)), "<>"[int(rng.integers(2))],
                  round(float(rng.uniform(-1, 1)), 3)) for _ in range(n_atoms)]
    nodes = [Not(a) if rng.random() < 0.15 else a for a in nodes]
    unary, binary = (Next, Eventually, Always), (And, Or, Until, Release)
    while len(nodes) > 1:
        i, j = sorted(rng.choice(len(nodes), size=2, replace=False))
        right, left = nodes.pop(j), nodes.pop(i)
        node = binary[int(rng.integers(4))](left, right)
        if rng.random() < 0.35:
            node = unary[int(rng.integers(3))](node)
        nodes.append(node)
    root = nodes[0]
    if not isinstance(root, (Eventually, Always, Until, Release, Next)):
        root = unary[1 + int(rng.integers(2))](root)
    return root


def _count_mona_states(dot: str) -> int:
    states = set()
    for a, b in re.findall(r"^\s*(\w+)\s*->\s*(\w+)", dot, flags=re.M):
        states.update(s for s in (a, b) if s != "init")
    return len(states)


def _flloat_worker(text: str, conn) -> None:
    from flloat.parser.ltlf import LTLfParser
    formula = LTLfParser()(text)
    start = time.perf_counter()
    dfa = formula.to_automaton()
    conn.send((time.perf_counter() - start, len(dfa.states)))


def flloat_build(text: str, timeout: float):
    """(seconds, n_states) of flloat's to_automaton in a subprocess, or (None, None)."""
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_flloat_worker, args=(text, child))
    proc.start()
    result = parent.recv() if parent.poll(timeout) else (None, None)
    if proc.is_alive():
        proc.kill()
    proc.join()
    return result


def ltlf2dfa_build(text: str):
    """(seconds, n_states) of ltlf2dfa's to_dfa (best of 3), or (None, None) without mona."""
    if shutil.which("mona") is None:
        return None, None
    try:
        from ltlf2dfa.parser.ltlf import LTLfParser
    except ImportError:
        return None, None
    formula = LTLfParser()(text)
    dot = formula.to_dfa()
    return best_time(formula.to_dfa, repeats=3), _count_mona_states(dot)


def our_build(phi) -> tuple[float, int]:
    def build():
        automaton._structure.cache_clear()
        return to_dfa(phi)
    return best_time(build, repeats=7), build().n_states


def fmt_time(seconds) -> str:
    if seconds is None:
        return "-"
    return f"{seconds * 1e3:9.2f} ms" if seconds < 10 else f"{seconds:8.1f} s "


def agree(ours: int, theirs) -> str:
    if theirs is None:
        return "-"
    return "yes" if ours in (theirs, theirs - 1) else "NO"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flloat-timeout", type=float, default=60.0)
    parser.add_argument("--quick", action="store_true", help="Table I only, flloat limit 5 s")
    args = parser.parse_args()
    limit = 5.0 if args.quick else args.flloat_timeout

    rng = np.random.default_rng(2025)
    cases = [(name, spec.gt_formula()) for name, spec in TASKS.items()]
    if not args.quick:
        cases += [(f"random-{n}atoms", random_formula(rng, n)) for n in (3, 4, 5, 6, 7, 8)]

    print(f"mona: {'found' if shutil.which('mona') else 'not installed (ltlf2dfa skipped)'}")
    header = (f"{'formula':18s} {'atoms':>5s} | {'ours':>12s} {'Q':>3s} | {'flloat':>12s} {'Q':>3s}"
              f" {'x faster':>9s} {'same Q':>6s} | {'ltlf2dfa':>12s} {'Q':>3s} {'x faster':>9s}"
              f" {'same Q':>6s}")
    print(header)
    print("-" * len(header))
    worst_table1 = 0.0
    for name, phi in cases:
        shape, lits = slotted(phi)
        text = to_ltlf(to_formula(shape))
        ours_t, ours_q = our_build(phi)
        if not name.startswith("random"):
            worst_table1 = max(worst_table1, ours_t)
        fl_t, fl_q = flloat_build(text, limit)
        lt_t, lt_q = ltlf2dfa_build(text)
        fl_ratio = f"{fl_t / ours_t:8.0f}x" if fl_t else f">{limit / ours_t:7.0f}x"
        lt_ratio = f"{lt_t / ours_t:8.0f}x" if lt_t else "-"
        fl_time = fmt_time(fl_t) if fl_t else f">{limit:.0f} s".rjust(12)
        print(f"{name:18s} {len(lits):5d} | {fmt_time(ours_t):>12s} {ours_q:3d} | {fl_time:>12s} "
              f"{fl_q if fl_q else '-':>3} {fl_ratio:>9s} {agree(ours_q, fl_q):>6s} | "
              f"{fmt_time(lt_t):>12s} {lt_q if lt_q else '-':>3} {lt_ratio:>9s} "
              f"{agree(ours_q, lt_q):>6s}")
        if name.startswith("random"):
            print(f"    {to_text(phi)}")
    print(f"worst Table I build: {worst_table1 * 1e3:.2f} ms (target < 50 ms)")

    print(f"\nrun throughput, N = {N}, T = {T} (accepts vs satisfied by robustness):")
    print(f"{'formula':18s} {'accepts':>14s} {'satisfied':>14s} {'ratio':>7s} {'agree':>6s}")
    for name, spec in TASKS.items():
        phi = spec.gt_formula()
        dfa = to_dfa(phi)
        states = rng.uniform(-0.5, 2.0, size=(N, T, spec.state_dim))
        states[..., [a.index for a in phi.atoms]] = rng.choice(
            [a.threshold for a in phi.atoms], size=(N, T, phi.n_params)) + rng.normal(
            0, 0.05, size=(N, T, phi.n_params))
        t_dfa = best_time(lambda: dfa.accepts(states), repeats=7)
        t_rob = best_time(lambda: satisfied(phi, states), repeats=7)
        same = bool((dfa.accepts(states) == satisfied(phi, states)).all())
        print(f"{name:18s} {t_dfa / N * 1e6:10.2f} us/tr {t_rob / N * 1e6:10.2f} us/tr "
              f"{t_rob / t_dfa:6.2f}x {'yes' if same else 'NO':>6s}")


if __name__ == "__main__":
    main()
