"""``python -m ilcl_lite``: learn a constraint, transfer it, rescore a run.

    python -m ilcl_lite learn --task navigation-gt1 [--method ilcl] [--budget quick|paper]
                              [--seed 0] [--out DIR] [--resume] [--rounds N]
                              [--no-transfer]
    python -m ilcl_lite evaluate DIR [--n 1000] [--split train|test] [--variant K]

``learn`` writes ``DIR/result.json`` (the learned formula as parseable text with the env's
feature names, its unicode form, VR / REW / TR per round and after transfer), figures
(``rounds.png``, ``trajectories.png`` on navigation) and a rerun recording
(``trajectories.rrd``) of the selected policy with its DFA states.  ``DIR`` defaults to
``runs/<task>/<seed>/`` (``paper``) or ``runs/quick/<task>/<seed>/`` (``quick``); baselines get a
``<method>/`` level before the seed.  ILCL writes every round as it finishes: after Ctrl-C or a
crash ``--resume`` continues from the last finished round; ``--resume --rounds N`` continues a
finished run for more rounds.

``evaluate`` rebuilds an ILCL run from its rounds and rescores the selected policy under GT
(train split by default), writing ``DIR/evaluation.json``.
"""

from __future__ import annotations

import argparse
import inspect
import json
import logging
import sys
from pathlib import Path

from .harness import BUDGETS, score
from .task_specs import TASKS

__all__ = ["main", "default_out"]
log = logging.getLogger("ilcl_lite")


def default_out(task: str, seed: int, budget: str, method: str = "ilcl") -> Path:
    """``runs/[quick/]<task>/[<method>/]<seed>``."""
    root = Path("runs") / ("quick" if budget == "quick" else "") / task
    return (root if method == "ilcl" else root / method) / str(seed)


def _metrics_line(name: str, m) -> str:
    return f"{name:24s} VR {m.vr:5.1f}%  REW {m.rew:6.3f}  TR {m.tr:.4f}  (n={m.n})"


def _figures(result, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .viz import draw_navigation, log_trajectories, plot_rounds

    if getattr(result, "rounds", None):
        fig = plot_rounds(result.history, result.selected, title=result.extra.get("formula_unicode"))
        fig.savefig(out / "rounds.png", dpi=120)
        plt.close(fig)
    n_show = 4
    ro = result.policy.sample(n_show, seed=7000, num_envs=n_show)
    phi = getattr(result.policy, "phi", None)
    if result.task.startswith("navigation"):
        fig, axes = plt.subplots(1, n_show, figsize=(2.6 * n_show, 2.8))
        for i, ax in enumerate(axes):
            q = getattr(ro, "q", None)
            draw_navigation(ax, result.task, 7000 + i, ro.states[i],
                            q=None if q is None else q[i],
                            n_states=None if phi is None else result.policy.dfa.n_states)
        fig.tight_layout()
        fig.savefig(out / "trajectories.png", dpi=120)
        plt.close(fig)
    names = TASKS[result.task].feature_names
    log_trajectories(out / "trajectories.rrd", ro.states, phi, names=names,
                     application_id=f"ilcl_lite_{result.method}")


def _learn(args) -> int:
    from .methods import get_learn

    learn = get_learn(args.method)
    out = Path(args.out) if args.out else default_out(args.task, args.seed, args.budget,
                                                      args.method)
    kwargs = dict(budget=args.budget, seed=args.seed, progress=not args.quiet)
    accepts = inspect.signature(learn).parameters
    if "out_dir" in accepts:
        kwargs.update(out_dir=out, resume=args.resume)
    elif args.resume:
        print(f"error: --resume: method {args.method!r} does not write rounds to resume from",
              file=sys.stderr)
        return 2
    if args.rounds is not None:
        if "rounds" not in accepts:
            print(f"error: --rounds: method {args.method!r} plays no rounds of the game",
                  file=sys.stderr)
            return 2
        if args.rounds < 1:
            print(f"error: --rounds must be >= 1, got {args.rounds}", file=sys.stderr)
            return 2
        kwargs.update(rounds=args.rounds)
    try:
        result = learn(args.task, **kwargs)
    except KeyboardInterrupt:
        done = sorted(out.glob("round_*/round.json"))
        print(f"\ninterrupted: {len(done)} finished round(s) in {out}; continue with --resume",
              file=sys.stderr)
        return 130
    print(f"{args.method} on {args.task} ({args.budget}, seed {args.seed}): "
          f"{result.wall_time:.0f}s")
    if result.constraint is not None:
        print(f"learned constraint: {result.extra.get('formula_unicode', result.constraint)}")
    print(f"ground truth:       {TASKS[args.task].gt_constraint}")
    print(_metrics_line("train split", result.metrics["train"]))
    if not args.no_transfer:
        tr = result.transfer(progress=not args.quiet, out_dir=out)
        for v, m in tr["per_env"].items():
            print(_metrics_line(f"test env {v}", m))
        print(_metrics_line("test split (mean)", tr["mean"]))
    out.mkdir(parents=True, exist_ok=True)
    path = result.write(out)
    _figures(result, out)
    print(f"wrote {path}, figures and trajectories.rrd in {out}")
    return 0


def _evaluate(args) -> int:
    from .ilcl import load_result

    out = Path(args.run)
    if not (out / "run.json").exists():
        print(f"error: {out} is not an ILCL run folder (no run.json)", file=sys.stderr)
        return 2
    result = load_result(out)
    kw = {} if args.variant is None else {"variant": args.variant}
    if args.split == "test" and args.variant is None:
        kw["variant"] = 0
    m = score(result.policy, result.task, split=args.split, n=args.n, **kw)
    print(f"selected round {result.selected}: {result.extra['formula_unicode']}")
    print(_metrics_line(f"{args.split} split" + (f" env {kw['variant']}" if kw else ""), m))
    evaluation = {"split": args.split, **kw, "formula": result.constraint,
                  "VR": m.vr, "REW": m.rew, "TR": m.tr, "n": m.n}
    (out / "evaluation.json").write_text(json.dumps(evaluation, indent=2) + "\n")
    return 0


def main(argv=None) -> int:
    from .methods import METHODS

    ap = argparse.ArgumentParser(prog="python -m ilcl_lite", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    lp = sub.add_parser("learn", help="learn a constraint from the task's demonstrations")
    lp.add_argument("--task", required=True, choices=sorted(TASKS))
    lp.add_argument("--method", default="ilcl", choices=list(METHODS))
    lp.add_argument("--budget", default="quick", choices=BUDGETS)
    lp.add_argument("--seed", type=int, default=0)
    lp.add_argument("--out", help="run folder (default runs/[quick/]<task>/[<method>/]<seed>)")
    lp.add_argument("--resume", action="store_true", help="continue the rounds in the run folder")
    lp.add_argument("--rounds", type=int,
                    help="N rounds of the game (ILCL; default: the budget's); with --resume a "
                         "finished run continues for more")
    lp.add_argument("--no-transfer", action="store_true", help="skip the test-split transfer")
    lp.add_argument("--quiet", action="store_true", help="no progress bars")
    ep = sub.add_parser("evaluate", help="rescore the selected policy of an ILCL run")
    ep.add_argument("run", help="the run folder written by `learn`")
    ep.add_argument("--n", type=int, default=1000, help="episodes")
    ep.add_argument("--split", default="train", choices=("train", "test"))
    ep.add_argument("--variant", type=int, help="test environment (default 0 on the test split)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    return _learn(args) if args.command == "learn" else _evaluate(args)
