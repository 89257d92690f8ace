"""PPO core speed: ilcl_lite.rl.ppo against Stable-Baselines3's PPO, and the option methods.

Part 1, equal settings on Navigation-GT1 (T = 25): 16 envs, one episode per env per update
(SB3 ``n_steps = 25``), 10 epochs of 4 minibatches (SB3 ``batch_size = 100``), actor and critic
64x64 tanh, Adam 3e-4, GAE 0.95, clip 0.2, grad-norm clip 0.5, one torch thread.  Our PPO keeps
its other defaults (running observation normaliser, clipped value loss, time feature, learning-
rate annealing); SB3 its own (no observation normalisation).  Env steps per second of training
(``--steps`` steps after the networks are built; env construction not timed), the best of
``--repeats`` interleaved runs, and the ratio ours/SB3 measured in this process (target >= 1.5x).

Part 2, the option methods (``baselines.option_gail`` / ``baselines.hier_airl``) at their paper
settings for ``--option-steps`` env steps: env steps per second of training (option-PPO's
clock: rollouts, the discriminator and option inference in ``reward_fn``, the PPO update) now,
and -- with ``--before REV`` -- the same code path as of commit ``REV`` (its ``rl/ppo.py``,
``rl/option_ppo.py``, ``rl/options.py``, ``baselines/option_gail.py``, ``hier_airl.py``,
``common.py`` over a copy of this checkout's package, so envs and data are the same), run in a
child process interleaved with ours; the ratio after/before (target: >= 1000 env steps/s).
For Option-GAIL also a floor: the env-step rate at which its discriminator's matrix products
alone (paper settings; ``discriminator_floor``) would take all of one core.
Each rate also per CPU-second of the training process (``time.process_time``), which a loaded
machine disturbs less.  The machine is shared: compare ratios, not absolute numbers.  Writes
``benchmarks/results/ppo_core.md`` (the printed lines, the command, commit, wall time and the
load average).

    python benchmarks/ppo_core.py [--steps 8000] [--repeats 3] [--option-steps 4000]
        [--before 97ffc23] [--skip-sb3] [--skip-options]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
TASK = "navigation-gt1"
N_ENVS, EPOCHS, MINIBATCHES, HIDDEN = 16, 10, 4, (64, 64)
BEFORE = "97ffc23"
"""The commit before the option-PPO / PPO speed-up (issue 24): the default ``--before``."""
OPTION_FILES = ("ilcl_lite/rl/ppo.py", "ilcl_lite/rl/option_ppo.py", "ilcl_lite/rl/options.py",
                "ilcl_lite/baselines/option_gail.py", "ilcl_lite/baselines/hier_airl.py",
                "ilcl_lite/baselines/common.py")
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/ppo_core.md"]
RESULTS = REPO / "benchmarks" / "results" / "ppo_core.md"


def ours(steps: int) -> float:
    from ilcl_lite.rl.ppo import PPOConfig, train
    from ilcl_lite.task_specs import get_task

    cfg = PPOConfig(total_steps=steps, num_envs=N_ENVS, hidden=HIDDEN, update_epochs=EPOCHS,
                    num_minibatches=MINIBATCHES, torch_threads=1, progress=False)
    policy = train(get_task(TASK).env_id, cfg, seed=0)
    return float(policy.history["step"][-1] / policy.history["time"][-1])


def sb3(steps: int) -> float:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from ilcl_lite.envs import register_envs
    from ilcl_lite.task_specs import get_task

    register_envs()
    spec = get_task(TASK)
    venv = make_vec_env(spec.env_id, n_envs=N_ENVS, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=spec.horizon_train,
                batch_size=N_ENVS * spec.horizon_train // MINIBATCHES, n_epochs=EPOCHS,
                policy_kwargs=dict(net_arch=dict(pi=list(HIDDEN), vf=list(HIDDEN))),
                seed=0, device="cpu", verbose=0)
    start = time.perf_counter()
    model.learn(steps)
    rate = model.num_timesteps / (time.perf_counter() - start)
    venv.close()
    return rate


def option_rate(method: str, steps: int) -> tuple[float, float]:
    """``(env steps per second, env steps per CPU-second)`` of option-PPO training of
    ``method`` at its paper settings (the CPU clock of this process: what a quiet core
    gives, near enough, on a shared machine)."""
    from ilcl_lite.baselines import hier_airl, option_gail

    train, cpu = option_gail.option_ppo_train, []

    def timed(*a, **k):
        start = time.process_time()
        out = train(*a, **k)
        cpu.append(time.process_time() - start)
        return out

    option_gail.option_ppo_train = timed                 # the first call is the training run
    try:
        mod = option_gail if method == "option-gail" else hier_airl
        config = {"total_steps": steps}
        if "n_eval" in option_gail.OptionGAILConfig.__dataclass_fields__:
            config["n_eval"] = 10                      # the final scoring is not timed
        res = mod.learn(TASK, budget="paper", seed=0, config=config, progress=False)
    finally:
        option_gail.option_ppo_train = train
    last = res.history[-1]
    return float(last["step"] / last["time"]), float(last["step"] / cpu[0])


def discriminator_floor(repeats: int) -> tuple[float, float]:
    """``(env steps/s, GFLOP/s)``: the rate at which Option-GAIL's discriminator update at the
    paper settings, its matrix products alone, takes all of one core (a floor on the time per
    env step: rollouts, PPO and every other op of the update cost extra).

    Every policy transition is in ``disc_epochs`` passes of minibatches of ``disc_minibatch``
    transitions plus as many expert ones, each ``disc_inner_steps`` Adam steps of a forward and
    a backward pass (the products of ``OptionDiscriminator._backprop``: every layer's forward
    and weight gradient, the input gradient of the hidden layers; the last layer's input
    gradient is a row gather).  Those ``torch.mm`` calls are timed here on random matrices of
    the same shapes, best of ``repeats``."""
    from ilcl_lite.baselines.common import expert_data
    from ilcl_lite.baselines.option_gail import OptionGAILConfig, discriminator_features
    from ilcl_lite.task_specs import get_task

    cfg, spec = OptionGAILConfig(), get_task(TASK)
    widths = [len(discriminator_features(spec)) + expert_data(spec)[1].shape[2], *cfg.disc_hidden,
              cfg.n_options * (cfg.n_options + 1)]
    rows = 2 * cfg.disc_minibatch
    pairs = []                                      # (left, right) of every product of a step
    for i, (w_in, w_out) in enumerate(zip(widths, widths[1:])):
        pairs += [((rows, w_in), (w_in, w_out)), ((w_out, rows), (rows, w_in))]
        if 0 < i < len(widths) - 2:                 # the input gradient of a hidden layer
            pairs.append(((rows, w_out), (w_out, w_in)))
    mats = [(torch.randn(*a), torch.randn(*b)) for a, b in pairs]
    flops = sum(2 * a.shape[0] * a.shape[1] * b.shape[1] for a, b in mats)
    best = float("inf")
    for _ in range(repeats):
        for a, b in mats:                           # warm-up
            torch.mm(a, b)
        t0, n = time.perf_counter(), 200
        for _ in range(n):
            for a, b in mats:
                torch.mm(a, b)
        best = min(best, (time.perf_counter() - t0) / n)
    steps_per_env_step = cfg.disc_epochs * cfg.disc_inner_steps / cfg.disc_minibatch
    return 1.0 / (best * steps_per_env_step), flops / best / 1e9


def before_tree(rev: str) -> Path:
    """A copy of this checkout's package with the option code path as of ``rev``."""
    root = Path(tempfile.mkdtemp(prefix="ppo_core_before_"))
    shutil.copytree(REPO / "ilcl_lite", root / "ilcl_lite",
                    ignore=shutil.ignore_patterns("__pycache__", "shipped"))
    for path in OPTION_FILES:
        text = subprocess.run(["git", "show", f"{rev}:{path}"], cwd=REPO, check=True,
                              capture_output=True, text=True).stdout
        (root / path).write_text(text)
    # the rest of rl/ (SAC-Lag, imported by rl/__init__) keeps this checkout's PPO module,
    # whose names the old one may lack (FlatAdam), as _ppo_now
    shutil.copy(REPO / "ilcl_lite" / "rl" / "ppo.py", root / "ilcl_lite" / "rl" / "_ppo_now.py")
    for path in (root / "ilcl_lite" / "rl").glob("*.py"):
        if path.relative_to(root).as_posix() not in OPTION_FILES:
            text = path.read_text()
            if "from .ppo import" in text:
                path.write_text(text.replace("from .ppo import", "from ._ppo_now import"))
    return root


def option_rate_child(root: Path, method: str, steps: int) -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(root), "ILCL_LITE_DATA": str(REPO / "data")}
    out = subprocess.run([sys.executable, __file__, "--child", method, str(steps)], env=env,
                         check=True, capture_output=True, text=True, cwd=root).stdout
    rec = json.loads(out.strip().splitlines()[-1])
    return float(rec["rate"]), float(rec["cpu_rate"])


def part1(args, out) -> None:
    out(f"PPO on {TASK}: {N_ENVS} envs, one episode each per update, {EPOCHS} epochs of "
          f"{MINIBATCHES} minibatches, {HIDDEN[0]}x{HIDDEN[1]}, 1 torch thread, {args.steps} "
          f"steps, best of {args.repeats}")
    rates: dict[str, list[float]] = {"ours": [], "SB3": []}
    for _ in range(args.repeats):                  # interleaved: load changes hit both
        rates["ours"].append(ours(args.steps))
        if not args.skip_sb3:
            rates["SB3"].append(sb3(args.steps))
    for name, vals in rates.items():
        if vals:
            out(f"  {name:5s} {max(vals):8.1f} env steps/s   (runs: "
                  f"{', '.join(f'{v:.0f}' for v in vals)})")
    if rates["SB3"]:
        out(f"ours/SB3 = {max(rates['ours']) / max(rates['SB3']):.2f}x   (target >= 1.5x)")


def part2(args, out) -> None:
    root = None if args.before == "none" else before_tree(args.before)
    out(f"option methods on {TASK} at the paper settings, {args.option_steps} env steps, "
          f"best of {args.repeats}" + ("" if root is None else f"; before = {args.before}"))
    try:
        for method in ("option-gail", "hier-airl"):
            now, then = [], []
            for _ in range(args.repeats):
                now.append(option_rate(method, args.option_steps))
                if root is not None:
                    then.append(option_rate_child(root, method, args.option_steps))
            best = tuple(max(r[i] for r in now) for i in (0, 1))      # best of each clock
            line = (f"  {method:12s} now {best[0]:7.1f} env steps/s ({best[1]:6.1f} per "
                    f"CPU-s)")
            if then:
                old = tuple(max(r[i] for r in then) for i in (0, 1))
                line += (f"   before {old[0]:7.1f} ({old[1]:6.1f} per CPU-s)   now/before = "
                         f"{best[0] / old[0]:.2f}x ({best[1] / old[1]:.2f}x per CPU-s)")
            out(line + "   (target >= 1000)")
            if method == "option-gail":
                floor, gflops = discriminator_floor(args.repeats)
                out(f"  option-gail floor: the discriminator's matrix products alone cap "
                    f"training at {floor:7.1f} env steps/s on one core now ({gflops:.1f} "
                    f"GFLOP/s); ours reaches {best[0] / floor:.2f} of it")
    finally:
        if root is not None:
            shutil.rmtree(root, ignore_errors=True)


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == "--child":
        torch.set_num_threads(1)
        rate, cpu_rate = option_rate(sys.argv[2], int(sys.argv[3]))
        print(json.dumps({"rate": rate, "cpu_rate": cpu_rate}))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=8000, help="PPO env steps per run")
    ap.add_argument("--repeats", type=int, default=3, help="runs per agent (best is kept)")
    ap.add_argument("--option-steps", type=int, default=4000,
                    help="env steps per option-method run")
    ap.add_argument("--before", default=BEFORE,
                    help="commit whose option code path to time too ('none': skip)")
    ap.add_argument("--skip-sb3", action="store_true", help="time our PPO only")
    ap.add_argument("--skip-options", action="store_true", help="skip part 2")
    args = ap.parse_args()
    for name in ("steps", "repeats", "option_steps"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1")
    torch.set_num_threads(1)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                            capture_output=True, text=True).stdout.strip()
    cmd = "python benchmarks/ppo_core.py " + " ".join(sys.argv[1:])
    lines: list[str] = []

    def out(line: str) -> None:
        print(line, flush=True)
        lines.append(line)

    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    out(f"{cmd.strip()}  (commit {commit}; load average {load} on {os.cpu_count()} cores)")
    start = time.perf_counter()
    part1(args, out)
    if not args.skip_options:
        part2(args, out)
    wall = time.perf_counter() - start
    out(f"wall time {wall:.0f}s; load average after "
        f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    RESULTS.write_text("\n".join([
        "# PPO core speed: ours against SB3's PPO, and the option methods", "",
        f"Written by `{cmd.strip()}` at commit {commit}, wall time {wall:.0f} s, on a shared "
        f"{os.cpu_count()}-core machine (load average {load} at the start): compare ratios "
        "measured in the same run, not absolute rates.", "",
        "```", *lines, "```", ""]))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
