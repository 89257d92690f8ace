"""Which constraint meets the test target on Navigation-GT1: transfer of fixed formulas.

ILCL's test score is the transfer of its learned formula: a fresh Logic-CRL policy under it in
each novel environment, scored against GT there (``ILCLResult.transfer``).  This benchmark runs
the same transfer for formulas given by hand, so the test VR of a formula can be read apart from
whether the game learns it (the selected until-only formula of seed 0 is the seed-0 row of
``benchmarks/results/ilcl_navigation.md``: same settings and seeds):

- ``gt``: the ground truth itself (the ceiling of any learned constraint at this budget);
- ``paper``: the formula ILCL learned in the paper (Table I), ``(G pR_dist > 0.205 & pB_dist >
  0.267) U pG_dist < 0.081``;
- ``round5``: ``(pB_dist > 0.244 & pR_dist > 0.2428) U pG_dist < 0.08616``, the formula our game
  mined in round 5 of seed 0 (paper budget) and Eq. (13) did not select: the paper's form
  without its ``G`` on red (red is kept off only until green);
- any other pTLTL text over the task's feature names.

Settings are ILCL's own transfer (``ilcl.transfer_trainer`` with the paper preset's
``transfer_crl``, the training seed ``seed + 1000 (v + 1)`` of environment ``v`` as in
``harness.score_transfer``), so with
``--seed 0`` every environment trains from the same seed as ILCL seed 0's transfer did.  Each
finished environment is kept in ``runs/transfer-navigation/<name>/`` (resumable; a folder holding
other settings is refused).  One process per formula, then ``--collect`` writes the table to
``benchmarks/diagnostics/results/transfer_navigation.md``.

    python benchmarks/diagnostics/transfer_navigation.py --formula gt [--variants 5] [--n 1000]
        [--seed 0]
    python benchmarks/diagnostics/transfer_navigation.py --collect gt paper round5
    python benchmarks/diagnostics/transfer_navigation.py   # every named formula, then the table
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np

from ilcl_lite.cli import default_out
from ilcl_lite.harness import claim_run_folder, read_transfer_record, score_transfer
from ilcl_lite.configs import make_config
from ilcl_lite.ilcl import PRESETS, ILCLConfig, transfer_trainer
from ilcl_lite.logic import parse, pretty
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
NAMED = {"gt": get_task(TASK).gt_constraint,
         "paper": "(G pR_dist > 0.205 & pB_dist > 0.267) U pG_dist < 0.081",
         "round5": ("(pB_dist > 0.2439993632130208 & pR_dist > 0.2428335070849048) "
                    "U pG_dist < 0.08616116573907906")}
ROOT = Path(__file__).resolve().parents[2] / "runs" / "transfer-navigation"
RESULTS = Path(__file__).resolve().parent / "results" / "transfer_navigation.md"
TRANSFER_CRL = make_config(ILCLConfig, None, "paper", PRESETS).transfer_crl
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/diagnostics/results/transfer_navigation.md",
                     "runs/transfer-navigation/"]


def folder_of(name: str) -> Path:
    """``runs/transfer-navigation/<name>`` (free text: ``f_<sha256 of the text, 12 digits>``)."""
    return ROOT / (name if name in NAMED else "f_" + hashlib.sha256(name.encode()).hexdigest()[:12])


def formula_of(name: str):
    """The parsed formula of a named entry of ``NAMED`` or of free pTLTL text."""
    return parse(NAMED.get(name, name), names=get_task(TASK).feature_names)


def identity(name: str, args) -> dict:
    return {"task": TASK, "formula": NAMED.get(name, name), "seed": args.seed, "n": args.n,
            "variants": args.variants,
            "transfer_crl": json.loads(json.dumps(dataclasses.asdict(TRANSFER_CRL), default=str))}


def run(name: str, args) -> None:
    phi = formula_of(name)
    folder = folder_of(name)
    folder.mkdir(parents=True, exist_ok=True)
    claim_run_folder(folder, identity(name, args), "delete it to run again with these")
    out = score_transfer(transfer_trainer(TASK, phi, TRANSFER_CRL), TASK, variants=args.variants,
                         n=args.n, seed=args.seed, out_dir=folder)
    for v, m in out["per_env"].items():
        print(f"{name} env {v}: VR {m.vr:.1f} REW {m.rew:.3f} TR {m.tr:.4f}")


def _row(who: str, label: str, folder: Path, args) -> str | None:
    """A table row from the transfer records kept in ``folder``, or None if one is missing."""
    recs = [read_transfer_record(folder, v, args.n, args.seed) for v in range(args.variants)]
    if any(r is None for r in recs):
        print(f"{who}: {sum(r is None for r in recs)} environments unfinished; skipped")
        return None
    ms = [r[0] for r in recs]
    cells = " | ".join(f"{m.vr:.1f} / {m.rew:.3f}" for m in ms)
    return (f"| {label} | {cells} | {np.mean([m.vr for m in ms]):.1f} | "
            f"{np.mean([m.rew for m in ms]):.3f} | {np.mean([m.tr for m in ms]):.4f} |")


def collect(names: list[str], args) -> None:
    spec = get_task(TASK)
    head = " | ".join(f"env {v}" for v in range(args.variants))
    lines = [f"# Transfer of fixed formulas on {TASK}", "",
             "Written by `python benchmarks/diagnostics/transfer_navigation.py "
             f"--collect {' '.join(names)}`. "
             f"A fresh Logic-CRL policy under the formula in each of the first {args.variants} "
             f"test environments (ILCL's paper-budget transfer settings, seed {args.seed}: the "
             f"training seeds of ILCL seed {args.seed}'s transfer), {args.n} deterministic "
             "episodes each, scored against GT. Cells: VR % / REW. The last row, if present, is "
             f"the transfer that `benchmarks/ilcl_navigation.py` kept for ILCL seed {args.seed}.",
             "", f"| formula | {head} | mean VR % | mean REW | mean TR |",
             "|---|" + "---|" * args.variants + "---:|---:|---:|"]
    n_head = len(lines)
    for name in names:
        folder = folder_of(name)
        meta = folder / "run.json"
        if not meta.exists() or json.loads(meta.read_text()) != identity(name, args):
            print(f"{name}: no run with these settings in {folder}; skipped")
            continue
        text = pretty(formula_of(name), spec.feature_names)
        lines.append(_row(name, f"{name}: `{text}`", folder, args))
    ilcl_run = ROOT.parent.parent / default_out(TASK, args.seed, "paper")
    if (ilcl_run / "result.json").exists():
        selected = json.loads((ilcl_run / "result.json").read_text())["formula_unicode"]
        lines.append(_row(f"ILCL seed {args.seed}",
                          f"ILCL seed {args.seed}, selected: `{selected}`", ilcl_run, args))
    rows = [ln for ln in lines[n_head:] if ln is not None]
    print("\n".join(rows))
    lines = lines[:n_head] + rows
    RESULTS.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--formula", help=f"one of {', '.join(NAMED)} or pTLTL text")
    ap.add_argument("--collect", nargs="+", metavar="FORMULA", help="write the table of these")
    ap.add_argument("--variants", type=int, default=5, help="the first K test environments")
    ap.add_argument("--n", type=int, default=1000, help="episodes per environment")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.formula is not None and args.collect is not None:
        ap.error("give one of --formula and --collect")
    if args.formula is not None:
        run(args.formula, args)
    elif args.collect is not None:
        collect(args.collect, args)
    else:                                   # all named formulas in turn, then their table
        for name in NAMED:
            run(name, args)
        collect(list(NAMED), args)


if __name__ == "__main__":
    main()
