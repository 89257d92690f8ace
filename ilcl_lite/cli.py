"""``python -m ilcl_lite``: learn a constraint, transfer it, rescore a run.

    python -m ilcl_lite learn --task navigation-gt1 [--method ilcl] [--budget quick|class|paper]
                              [--seed 0 | --seeds 0 1 2] [--out DIR] [--resume] [--rounds N]
                              [--set KEY=VALUE ...] [--no-transfer]
    python -m ilcl_lite learn --env-id ID --demos FILE.npz --features NAME ... [--task NAME]
                              [--gt FORMULA] [...]
    python -m ilcl_lite evaluate DIR [--n 1000] [--split train|test] [--variant K]
    python -m ilcl_lite study --tasks all --methods all --seeds 0 1 2 --budget paper
                              [--backend local|ray] [--workers 2] [--address auto]
                              [--out runs/study] [--dry-run] [--set [METHOD:]KEY=VALUE ...]
    python -m ilcl_lite study collect [--out runs/study] [--results-dir benchmarks/results]

``learn`` writes ``DIR/result.json`` (the learned formula as parseable text with the env's
feature names, its unicode form, VR / REW / TR per round and after transfer), figures
(``rounds.png``, ``trajectories.png`` on navigation) and a rerun recording
(``trajectories.rrd``) of the selected policy with its DFA states.  ``DIR`` defaults to
``runs/<task>/<seed>/`` (``paper``) or ``runs/quick/<task>/<seed>/`` (``quick``); baselines get a
``<method>/`` level before the seed.  ILCL writes every round as it finishes: after Ctrl-C or a
crash ``--resume`` continues from the last finished round; ``--resume --rounds N`` continues a
finished run for more rounds; deleting ``DIR/round_<k>/`` and resuming computes round k and the
rounds after it again.

``--set KEY=VALUE`` (repeatable) overrides a field of the method's config over the budget's
preset, dotted into nested configs (``--set crl.total_steps=2000 --set mining.patience=5``), the
value a JSON-ish literal checked against the field's type; the overrides are recorded in the
run folder's ``run.json``: a ``--resume`` without ``--set`` continues with them, one with other
values is refused.  ``--seeds 0 1 2`` (ILCL and ILCL-Delay) plays the games of the seeds in
lockstep, one Logic-CRL ensemble per round and one for the transfer of every (seed, test
environment) pair, into the run folders ``<out>/<seed>`` (default
``runs/[<budget>/]<task>/[<method>/]<seed>``, those of ``--seed``).

``--env-id ID --demos FILE.npz --features NAME ...`` runs ILCL (or ILCL-Delay) on a task of
your own: a gymnasium id (``module:Id`` imports ``module``, which registers ``Id``) whose
observation is the named features, demonstrations in a ``.npz`` of ``states`` (N, T+1, k),
``actions`` (N, T, m), ``rewards`` (N, T) (optionally ``seeds`` (N,)), their T the horizon;
``--gt`` an optional ground truth, ``--task`` the name (default from the id).  The task is
registered for this process (``ilcl_lite.register_task``); without GT VR / TR print "n/a", it
has no test environments (no transfer).

``study`` runs every (task, method, seed) of Fig. 5 / Fig. 6 as the run folder ``learn``
writes, under ``--out`` (resumable: finished cells are loaded), and ``study collect`` writes
``fig5.md`` / ``.json`` / ``.png`` and ``fig6.png`` from them (``ilcl_lite.study``).

``evaluate`` rebuilds an ILCL run from its rounds and rescores the selected policy under GT
(train split by default), writing ``DIR/evaluation.json``.

Errors a user can cause (a run folder that holds other settings or rounds, a damaged file of a
run or of the demonstrations, a bad flag) print one line ``error: ...`` naming the flag or the
file to change and exit with code 2.
"""

from __future__ import annotations

import argparse
import inspect
import json
import logging
import os
import shlex
import sys
import time
from pathlib import Path

from .harness import BUDGETS, RunFolderError, n_test_envs, score
from .task_specs import TASKS, TaskSpec, get_task

__all__ = ["main", "default_out"]
log = logging.getLogger("ilcl_lite")


def default_out(task: str, seed: int, budget: str, method: str = "ilcl") -> Path:
    """``runs/[quick/|class/]<task>/[<method>/]<seed>``."""
    root = Path("runs") / ("" if budget == "paper" else budget) / task
    return (root if method == "ilcl" else root / method) / str(seed)


def _error(message: str) -> int:
    """Print ``error: message`` as one line on stderr; the exit code 2 of a user's error."""
    lines = (line.strip() for line in str(message).splitlines())
    print("error: " + " ".join(line for line in lines if line), file=sys.stderr)
    return 2


def _flags(args) -> dict[str, str]:
    """What the fields of a :class:`RunFolderError`'s fix say on this command line."""
    if args.command == "learn":
        return {"resume": "--resume", "out_dir": "--out DIR", "rounds": "--rounds"}
    return {"resume": _resume_command(Path(args.run)), "out_dir": "a new run folder",
            "rounds": "--rounds"}


def _resume_command(out: Path) -> str:
    """The ``learn ... --resume`` command that continues the ILCL run in ``out``."""
    from .configs import flat_sets

    try:
        meta = json.loads((out / "run.json").read_text())
        flags = (f" --task {meta['task']}" + ("" if meta["method"] == "ilcl" else
                                              f" --method {meta['method']}")
                 + f" --budget {meta['budget']} --seed {meta['seed']}"
                 + f" --rounds {meta['config']['rounds']}"
                 + "".join(f" --set {shlex.quote(x)}"
                           for x in flat_sets(meta.get("overrides") or {})))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):   # run.json unreadable
        flags = ""
    return f"`python -m ilcl_lite learn{flags} --out {out} --resume`"


def _metrics_line(name: str, m) -> str:
    vr = "  n/a " if m.vr is None else f"{m.vr:5.1f}%"
    rew = "   n/a" if m.rew is None else f"{m.rew:6.3f}"
    tr = "n/a" if m.tr is None else f"{m.tr:.4f}"
    own = "" if m.vr_own is None else f"  VR own {m.vr_own:5.1f}%"
    return f"{name:24s} VR {vr}  REW {rew}  TR {tr}  (n={m.n}){own}"


_FIELD_FLAGS = (("gt_constraint", "--gt"), ("feature_names", "--features"),
                ("horizon", "--demos"), ("TaskSpec.name", "--task"))


def _own_task(args):
    """``(spec, demos)`` of ``--env-id/--demos/--features`` (registered for this process), or
    the ``error:`` text naming the flag."""
    from .data import Demos
    from .registration import register_task, unregister_task

    if args.demos is None:
        return "--demos: give the demonstrations (.npz of states, actions, rewards) of --env-id"
    if not args.features:
        return "--features: name the features of the --env-id observation, in order"
    if args.method not in ("ilcl", "ilcl-delay"):
        return (f"--method: {args.method!r} runs on the paper's tasks only; a task of your own "
                f"(--env-id) runs with ilcl or ilcl-delay")
    path = Path(args.demos)
    if not path.is_file():
        return f"--demos {path}: no such file"
    try:
        raw = Demos.from_npz(path)
    except ValueError as e:
        return f"--demos {e}"
    name = args.task or args.env_id.split(":")[-1].split("/")[-1].lower()
    if not args.task and name.rsplit("-v", 1)[-1].isdigit():
        name = name.rsplit("-v", 1)[0]
    try:
        spec = register_task(TaskSpec(name=name, env_id=args.env_id,
                                      feature_names=tuple(args.features),
                                      horizon_train=raw.horizon, gt_constraint=args.gt),
                             replace=True)
    except ValueError as e:
        flag = next((f for key, f in _FIELD_FLAGS if key in str(e)), "--env-id")
        return f"{flag}: {e}"
    try:
        from .data import check_demos
        return spec, check_demos(spec, raw)
    except ValueError as e:
        unregister_task(spec.name)
        return f"--demos {path}: {e}"


def _figures(result, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .viz import draw_navigation, log_trajectories, plot_rounds

    if getattr(result, "rounds", None):
        fig = plot_rounds(result.history, result.selected,
                          title=result.extra.get("formula_unicode"))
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
    names = get_task(result.task).feature_names
    log_trajectories(out / "trajectories.rrd", ro.states, phi, names=names,
                     application_id=f"ilcl_lite_{result.method}",
                     positions=(0, 1) if len(names) > 1 else (0, 0))


def _learn(args) -> int:
    from .configs import SetError, parse_sets
    from .methods import LOCKSTEP, get_config, get_learn

    learn = get_learn(args.method)
    own = None
    if args.env_id is not None:
        own = _own_task(args)
        if isinstance(own, str):
            return _error(own)
        spec = own[0]
    elif args.demos is not None or args.features or args.gt is not None:
        return _error("--env-id: --demos, --features and --gt describe a task of your own; "
                      "give its gymnasium id with --env-id")
    elif args.task is None:
        return _error("--task: give a task (" + ", ".join(sorted(TASKS)) + ") or --env-id")
    elif args.task not in TASKS:
        return _error(f"argument --task: invalid choice: {args.task!r} (choose from "
                      f"{', '.join(sorted(TASKS))}; or --env-id for a task of your own)")
    else:
        spec = get_task(args.task)
    lockstep = args.seeds is not None
    if lockstep and args.method not in LOCKSTEP:
        return _error(f"--seeds: method {args.method!r} learns one seed per run; use --seed")
    seeds = list(args.seeds) if lockstep else [args.seed]
    if len(set(seeds)) != len(seeds):
        return _error(f"--seeds must be distinct, got {' '.join(map(str, seeds))}")
    root = Path(args.out) if args.out else None
    if lockstep:
        root = root or default_out(spec.name, 0, args.budget, args.method).parent
        outs = [root / str(s) for s in seeds]
    else:
        outs = [root or default_out(spec.name, args.seed, args.budget, args.method)]
    kwargs = dict(budget=args.budget, progress=not args.quiet)
    if own is not None:
        kwargs.update(demos=own[1])
    if lockstep:
        kwargs.update(seeds=seeds, out_dir=root)
    else:
        kwargs.update(seed=args.seed)
    accepts = inspect.signature(learn).parameters
    if "out_dir" in accepts:
        kwargs.setdefault("out_dir", outs[0])
        kwargs.update(resume=args.resume)
    elif args.resume:
        return _error(f"--resume: method {args.method!r} does not write rounds to resume from")
    if args.rounds is not None:
        if "rounds" not in accepts:
            return _error(f"--rounds: method {args.method!r} plays no rounds of the game")
        if args.rounds < 1:
            return _error(f"--rounds must be >= 1, got {args.rounds}")
        kwargs.update(rounds=args.rounds)
    cls, presets = get_config(args.method)
    if args.budget not in presets:
        return _error(f"--budget {args.budget}: method {args.method!r} has the budgets "
                      + ", ".join(b for b in BUDGETS if b in presets))
    try:
        overrides = parse_sets(cls, args.set)
    except SetError as e:
        return _error(f"--set {e}")
    if args.resume and not args.set:
        try:
            overrides = parse_sets(cls, _recorded_overrides(outs))
        except SetError as e:
            return _error(f"--set {e} (recorded in the run folder's run.json)")
    problem = _bad_sets(args.method, cls, presets, args.budget, overrides)
    if problem:
        return _error(problem)
    if overrides:
        kwargs.update(config=overrides)
    for out in outs:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            return _error(f"--out {out}: cannot create the run folder ({e.strerror or e})")
        if not os.access(out, os.W_OK | os.X_OK):
            return _error(f"--out {out}: the run folder is not writable")
    if "out_dir" not in accepts:               # the run folder records the settings
        held = _held_method(outs[0])
        if held not in (None, args.method):
            return _error(f"--out {outs[0]}: the folder holds a {held} run; use another --out")
        (outs[0] / "run.json").write_text(json.dumps(
            {"method": args.method, "task": spec.name, "budget": args.budget,
             "seed": args.seed, **({"overrides": overrides} if overrides else {})},
            indent=2) + "\n")
    t0 = time.perf_counter()
    try:
        results = learn(spec, **kwargs)
    except KeyboardInterrupt:
        done = sum(len(list(out.glob("round_*/round.json"))) for out in outs)
        print(f"\ninterrupted: {done} finished round(s) in {', '.join(map(str, outs))}; "
              f"continue with --resume", file=sys.stderr)
        return 130
    t_learn = time.perf_counter() - t0
    results = results if lockstep else [results]
    transfer_to = not args.no_transfer and n_test_envs(spec) > 0
    if transfer_to:
        if lockstep:
            from .ilcl import transfer

            transfers = transfer(results, progress=not args.quiet, out_dir=outs)
        else:
            transfers = [results[0].transfer(progress=not args.quiet, out_dir=outs[0])]
    t_transfer = time.perf_counter() - t0 - t_learn
    for i, (result, out) in enumerate(zip(results, outs)):
        print(f"{args.method} on {spec.name} ({args.budget}, seed {result.seed}): "
              f"{result.wall_time:.0f}s" + (f" (seeds {' '.join(map(str, seeds))} in lockstep)"
                                            if lockstep else ""))
        if result.constraint is not None:
            print(f"learned constraint: {result.extra.get('formula_unicode', result.constraint)}")
        print(f"ground truth:       {spec.gt_constraint or 'n/a'}")
        print(_metrics_line("train split", result.metrics["train"]))
        if not args.no_transfer and not transfer_to:
            print("test split: n/a (the task has no test environments)")
        if transfer_to:
            for v, m in transfers[i]["per_env"].items():
                print(_metrics_line(f"test env {v}", m))
            print(_metrics_line("test split (mean)", transfers[i]["mean"]))
        path = result.write(out)
        _figures(result, out)
        print(f"wrote {path}, figures and trajectories.rrd in {out}")
    print(f"wall time: {t_learn:.0f}s learn + {t_transfer:.0f}s transfer = "
          f"{t_learn + t_transfer:.0f}s (this command, seed{'s' if lockstep else ''} "
          f"{' '.join(map(str, seeds))}; resumed rounds and transfers are loaded, not timed)")
    return 0


def _held_method(out: Path) -> str | None:
    """The method of the run in ``out`` (its run.json), None if it holds none; a run.json that
    is not a method's counts as some other run ("unknown")."""
    path = out / "run.json"
    if not path.exists():
        return None
    try:
        return str(json.loads(path.read_text())["method"])
    except (OSError, ValueError, KeyError, TypeError):
        return "unknown"


def _recorded_overrides(outs: list[Path]) -> list[str]:
    """The ``--set`` items the run folders were started with (their run.json ``overrides``),
    for a ``--resume`` without ``--set`` (none if no folder holds a readable run.json with
    them, or the folders differ: learn then names the difference)."""
    from .configs import flat_sets

    held = []
    for out in outs:
        try:
            held.append(json.loads((out / "run.json").read_text()).get("overrides") or {})
        except (OSError, ValueError, AttributeError):
            continue                         # no or a damaged run.json: learn names it
    if not held or any(h != held[0] for h in held):
        return []                            # learn refuses the folders that differ
    return flat_sets(held[0]) if isinstance(held[0], dict) else []


def _bad_sets(method: str, cls, presets, budget: str, overrides: dict) -> str | None:
    """The ``error:`` text of ``--set`` overrides the method's config refuses (naming the key
    whose value alone is refused), or None."""
    from .configs import flat_sets, make_config, parse_sets

    def build(o):
        if method in ("ilcl", "ilcl-delay"):
            from .ilcl import _config

            return _config(o, budget, method)
        return make_config(cls, o, budget, presets)

    try:
        build(overrides)
        return None
    except (ValueError, TypeError) as e:
        whole = str(e)
    items = flat_sets(overrides)
    for item in items:
        try:
            build(parse_sets(cls, [item]))
        except (ValueError, TypeError) as e:
            return f"--set {item}: {e}"
    return f"--set {' '.join(items)}: {whole}"


def _evaluate(args) -> int:
    from .ilcl import load_result

    out = Path(args.run)
    if not (out / "run.json").exists():
        return _error(f"{out} is not an ILCL run folder (no run.json); give the folder "
                      f"an ILCL `learn` wrote (its --out)")
    try:
        method = json.loads((out / "run.json").read_text()).get("method", "ilcl")
    except (OSError, ValueError, AttributeError):
        method = "ilcl"                          # load_result names the damaged file
    if method not in ("ilcl", "ilcl-delay"):
        return _error(f"{out} is a {method} run folder; evaluate rescores the runs of ILCL "
                      f"(give the folder an ILCL `learn` wrote)")
    if args.n < 1:
        return _error(f"--n must be >= 1, got {args.n}")
    if args.variant is not None and args.split != "test":
        return _error("--variant picks a test environment: add --split test")
    result = load_result(out)
    kw = {} if args.variant is None else {"variant": args.variant}
    if args.split == "test" and args.variant is None:
        kw["variant"] = 0
    if kw and not 0 <= kw["variant"] < n_test_envs(result.task):
        return _error(f"--variant must be in 0..{n_test_envs(result.task) - 1} for "
                      f"{result.task}, got {kw['variant']}")
    m = score(result.policy, result.task, split=args.split, n=args.n, **kw)
    print(f"selected round {result.selected}: {result.extra['formula_unicode']}")
    print(_metrics_line(f"{args.split} split" + (f" env {kw['variant']}" if kw else ""), m))
    evaluation = {"split": args.split, **kw, "formula": result.constraint,
                  "VR": m.vr, "REW": m.rew, "TR": m.tr, "n": m.n}
    (out / "evaluation.json").write_text(json.dumps(evaluation, indent=2) + "\n")
    return 0


def _study(args, argv) -> int:
    """``study`` / ``study collect``: ``ilcl_lite.study`` with the flags parsed here."""
    from .study import StudyError, collect, parse_names, study

    command = "python -m ilcl_lite " + shlex.join(sys.argv[1:] if argv is None else argv)
    try:
        if args.action == "collect":
            from .study import default_study_out

            out = args.out or default_study_out(args.budget or "paper")
            collect(out, args.results_dir, command=command)
            return 0
        if args.budget is None:
            return _error(f"--budget: give the budget of the study's cells "
                          f"({', '.join(BUDGETS)})")
        from .methods import METHODS

        tasks = parse_names(args.tasks, list(TASKS), "--tasks")
        methods = parse_names(args.methods, list(METHODS), "--methods")
        failed = study(tasks, methods, args.seeds, args.budget, out=args.out,
                       backend=args.backend, workers=args.workers, address=args.address,
                       sets=args.set, dry_run=args.dry_run, command=command,
                       progress=not args.quiet)
    except StudyError as e:
        return _error(str(e))
    except KeyboardInterrupt:
        print("\ninterrupted: the finished cells and rounds are on disk; the same command "
              "continues the study", file=sys.stderr)
        return 130
    return 1 if failed else 0


def main(argv=None) -> int:
    from .methods import METHODS

    ap = argparse.ArgumentParser(prog="python -m ilcl_lite", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    lp = sub.add_parser("learn", help="learn a constraint from the task's demonstrations")
    lp.add_argument("--task", help=f"the task: {', '.join(sorted(TASKS))} (with --env-id: the "
                                   f"name of your own task, default from the id)")
    lp.add_argument("--env-id", help="gymnasium id of a task of your own (module:Id imports "
                                     "module); needs --demos and --features")
    lp.add_argument("--demos", help="with --env-id: .npz of states (N, T+1, k), actions "
                                    "(N, T, m), rewards (N, T), optionally seeds (N,)")
    lp.add_argument("--features", nargs="+", metavar="NAME",
                    help="with --env-id: the names of the observation's entries, in order")
    lp.add_argument("--gt", metavar="FORMULA",
                    help="with --env-id: the ground-truth constraint (optional)")
    lp.add_argument("--method", default="ilcl", choices=list(METHODS))
    lp.add_argument("--budget", default="quick", choices=BUDGETS)
    seed = lp.add_mutually_exclusive_group()
    seed.add_argument("--seed", type=int, default=0)
    seed.add_argument("--seeds", type=int, nargs="+",
                      help="ILCL: the games of these seeds in lockstep (one Logic-CRL ensemble "
                           "per round), run folders <out>/<seed> (default "
                           "runs/[<budget>/]<task>/[<method>/])")
    lp.add_argument("--out", help="run folder (default runs/[<budget>/]<task>/[<method>/]<seed>)")
    lp.add_argument("--resume", action="store_true", help="continue the rounds in the run folder")
    lp.add_argument("--rounds", type=int,
                    help="N rounds of the game (ILCL; default: the budget's); with --resume a "
                         "finished run continues for more")
    lp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a field of the method's config (repeatable; dotted into "
                         "nested configs: --set crl.total_steps=2000 --set mining.patience=5); "
                         "recorded in run.json, a --resume without --set continues with them")
    lp.add_argument("--no-transfer", action="store_true", help="skip the test-split transfer")
    lp.add_argument("--quiet", action="store_true", help="no progress bars")
    ep = sub.add_parser("evaluate", help="rescore the selected policy of an ILCL run")
    ep.add_argument("run", help="the run folder written by `learn`")
    ep.add_argument("--n", type=int, default=1000, help="episodes")
    ep.add_argument("--split", default="train", choices=("train", "test"))
    ep.add_argument("--variant", type=int, help="test environment (default 0 on the test split)")
    sp = sub.add_parser("study", help="Fig. 5 / Fig. 6: every method on every task (run or "
                                      "collect)")
    sp.add_argument("action", nargs="?", default="run", choices=("run", "collect"),
                    help="run the cells (default) or collect the figures from them")
    sp.add_argument("--tasks", default="all", help="comma-separated task names or all")
    sp.add_argument("--methods", default="all", help="comma-separated method names or all")
    sp.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    sp.add_argument("--budget", choices=BUDGETS,
                    help="budget preset of every cell (required to run; collect: picks the "
                         "default --out runs/[<budget>/]study)")
    sp.add_argument("--backend", default="local", choices=("local", "ray"))
    sp.add_argument("--workers", type=int, default=1,
                    help="local: processes at a time; ray without --address: its CPUs")
    sp.add_argument("--address", help="ray: a running cluster's address, or auto")
    sp.add_argument("--out", help="root of the cells' run folders (default runs/study, "
                                  "runs/<budget>/study below the paper budget)")
    sp.add_argument("--dry-run", action="store_true",
                    help="print the plan and the estimated core-hours, run nothing")
    sp.add_argument("--set", action="append", default=[], metavar="[METHOD:]KEY=VALUE",
                    help="override a config field of every planned method that has it (or of "
                         "METHOD only); passed to its learn --set")
    sp.add_argument("--results-dir", default="benchmarks/results",
                    help="collect: where fig5.md/.json/.png and fig6.png go")
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    if args.command == "study":
        return _study(args, argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        return _learn(args) if args.command == "learn" else _evaluate(args)
    except RunFolderError as e:                  # a run folder the command cannot use
        return _error(e.render(_flags(args)))
    except ValueError as e:                      # bad input the library names (e.g. demos)
        return _error(str(e))
