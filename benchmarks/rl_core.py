"""RL core speed: Logic-CRL ensembles (E members in one process) against a plain batched
SAC-Lag update and against the single-seed implementation before ensembles.

Three rates, measured interleaved in this process (the machine is shared: compare the ratios,
each rate is the best of ``--repeats``):

- **reference**: member-updates/s of a plain minimal SAC-Lag update over E members written here
  (stacked weights ``(E, in, out)``, ``bmm`` layers, twin reward critics + a cost critic, polyak
  targets, entropy temperature, Adam; random batches, no env, no replay) at our default sizes
  (hidden 64, batch 256, the GT1 product input).
- **ours**: member-env-steps/s of ``rl.train`` on Navigation-GT1 under GT with ``CRLConfig()``
  defaults (8 envs, UTD 0.6, demonstrations in the replay), ``seed=0`` for E = 1 and
  ``seed=[0..E-1]`` otherwise, timed over the rollout batches after ``learning_starts``.
- **before**: the same for the implementation at commit ``--before`` (the last single-seed one),
  loaded from git into this process; the issue's target is ours >= 3x before at some E >= 3.

**floor**: ours with every op of the update but its matrix products free -- the update's time
(on a random batch, ``--updates`` of them) times the non-matmul share of its CPU time
(``torch.profiler``) taken off ours -- how far removing overhead alone could go.

``ours x utd / reference`` compares training with the bare update: ours pays env stepping,
replay sampling and bookkeeping on top of its updates, yet its update (backward passes written
by hand, ``ilcl_lite/rl/sac_update.py``; flat Adam buffers) is faster than the plain autograd one,
so the ratio can exceed 1.  Writes ``benchmarks/results/rl_core.md``.

    python benchmarks/rl_core.py [--members 1 3 10] [--steps 2000] [--repeats 2]
        [--before 0de888c]
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from ilcl_lite.data import load_demos
from ilcl_lite.rl import CRLConfig, train
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results" / "rl_core.md"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/results/rl_core.md"]


def seconds_per_call(fn, n: int) -> float:
    """Wall seconds per call of ``fn()`` over ``n`` calls, after 10 untimed ones."""
    for _ in range(10):
        fn()
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def reference(E: int, obs_dim: int, act_dim: int, cfg: CRLConfig, updates: int) -> float:
    """Member-updates/s of the plain batched SAC-Lag update (module docstring)."""
    torch.manual_seed(0)
    H, B, heads = cfg.hidden, cfg.batch_size, 3

    def layers(n, sizes):
        out = []
        for i, o in zip(sizes, sizes[1:]):
            w = torch.empty(n, i, o).uniform_(-1 / math.sqrt(i), 1 / math.sqrt(i))
            out += [w.requires_grad_(), torch.zeros(n, 1, o, requires_grad=True)]
        return out

    def mlp(params, x):
        for j in range(0, len(params), 2):
            x = torch.baddbmm(params[j + 1], x, params[j])
            if j + 2 < len(params):
                x = torch.relu(x)
        return x

    actor = layers(E, [obs_dim, H, H, 2 * act_dim])
    critic = layers(E * heads, [obs_dim + act_dim, H, H, 1])
    target = [p.detach().clone() for p in critic]
    log_ent = torch.zeros(E, requires_grad=True)
    lam = torch.rand(E, 1)
    a_opt, q_opt = torch.optim.Adam(actor, cfg.actor_lr), torch.optim.Adam(critic, cfg.critic_lr)
    e_opt = torch.optim.Adam([log_ent], cfg.ent_lr)
    obs, nobs = torch.randn(E, B, obs_dim), torch.randn(E, B, obs_dim)
    act, rew, cost = torch.rand(E, B, act_dim) * 2 - 1, torch.randn(E, B), torch.rand(E, B)
    done = (torch.rand(E, B) < 0.04).float()

    def pi(o):
        mean, log_std = mlp(actor, o).chunk(2, -1)
        log_std = torch.tanh(log_std)
        x = mean + log_std.exp() * torch.randn_like(mean)
        y = torch.tanh(x)
        return y, (-0.5 * ((x - mean) / log_std.exp()) ** 2 - log_std
                   - torch.log(1 - y * y + 1e-6)).sum(-1)

    def q(params, o, a):
        x = torch.cat([o, a], -1).repeat_interleave(heads, 0)
        return mlp(params, x).view(E, heads, B)

    def update():
        ent = log_ent.exp().detach()[:, None]
        with torch.no_grad():
            na, nlp = pi(nobs)
            qt = q(target, nobs, na)
            y = rew + 0.99 * (1 - done) * (torch.minimum(qt[:, 0], qt[:, 1]) - ent * nlp)
            yc = cost + 0.99 * (1 - done) * qt[:, 2]
        qv = q(critic, obs, act)
        loss = ((qv[:, 0] - y) ** 2 + (qv[:, 1] - y) ** 2 + (qv[:, 2] - yc) ** 2).mean(-1).sum()
        q_opt.zero_grad()
        loss.backward()
        q_opt.step()
        a, lp = pi(obs)
        qa = q([p.detach() for p in critic], obs, a)
        aloss = (ent * lp - torch.minimum(qa[:, 0], qa[:, 1]) + lam * qa[:, 2]).mean(-1).sum()
        a_opt.zero_grad()
        aloss.backward()
        a_opt.step()
        eloss = -(log_ent * (lp.detach().mean(-1) - act_dim)).sum()
        e_opt.zero_grad()
        eloss.backward()
        e_opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(target, critic, cfg.tau)

    return E / seconds_per_call(update, updates)


def env_rate(train_fn, E: int, steps: int, spec, phi, demos) -> float:
    """Member-env-steps/s of ``train_fn`` over the rollout batches after learning_starts."""
    cfg = CRLConfig(progress=False)
    cfg.total_steps = cfg.learning_starts + steps
    out = train_fn(spec.env_id, phi, cfg, demos=demos, seed=0 if E == 1 else list(range(E)))
    h = (out if E == 1 else out[0]).history
    batch = cfg.num_envs * (len(demos.states[0]) - 1)
    i0 = int(np.argmax(h["step"] - batch >= cfg.learning_starts))
    return E * (h["step"][-1] - h["step"][i0]) / (h["time"][-1] - h["time"][i0])


def update_profile(E: int, obs_dim: int, act_dim: int, cfg: CRLConfig,
                   updates: int) -> tuple[float, float]:
    """``(seconds per update, matrix products' share of it)`` of ``SACLag.update`` over E
    members on a random batch (the share: ``bmm`` / ``baddbmm`` / ``mm`` / ``addmm`` self CPU
    time over all ops' under ``torch.profiler``)."""
    from torch.profiler import ProfilerActivity, profile

    from ilcl_lite.rl.sac_lagrangian import SACLag

    agent = SACLag(cfg, obs_dim, act_dim, list(range(E)))
    gen = torch.Generator().manual_seed(0)
    obs, act, rew, cost, nobs, done = agent.batch
    for t in (obs, nobs, rew, cost):
        t.copy_(torch.rand(t.shape, generator=gen))
    act.copy_(torch.rand(act.shape, generator=gen) * 2 - 1)
    done.copy_((torch.rand(done.shape, generator=gen) < 0.04).float())
    seconds = seconds_per_call(lambda: agent.update(agent.batch), updates)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(20):
            agent.update(agent.batch)
    ops = prof.key_averages()
    matmul = sum(o.self_cpu_time_total for o in ops
                 if o.key in ("aten::bmm", "aten::baddbmm", "aten::mm", "aten::addmm"))
    return seconds, matmul / sum(o.self_cpu_time_total for o in ops)


def load_before(rev: str, tmp: Path):
    """``train`` of ``ilcl_lite/rl/sac_lagrangian.py`` at git revision ``rev`` (or None)."""
    try:
        src = subprocess.run(["git", "show", f"{rev}:ilcl_lite/rl/sac_lagrangian.py"], cwd=REPO,
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as err:
        print(f"(no 'before' rates: git show {rev} failed: {err})")
        return None
    path = tmp / "_sac_before.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("ilcl_lite.rl._sac_before", path)
    mod = importlib.util.module_from_spec(spec)
    mod.__package__ = "ilcl_lite.rl"
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod.train


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--members", type=int, nargs="+", default=[1, 3, 10], help="ensemble sizes")
    ap.add_argument("--steps", type=int, default=2000, help="timed env steps per member")
    ap.add_argument("--updates", type=int, default=100, help="timed reference updates")
    ap.add_argument("--repeats", type=int, default=2, help="runs per rate (best is kept)")
    ap.add_argument("--before", default="0de888c", help="git revision of the single-seed code")
    args = ap.parse_args()
    if min(args.members) < 1 or args.steps < 1 or args.repeats < 1:
        ap.error("--members, --steps and --repeats must be >= 1")
    t_start = time.perf_counter()
    spec = get_task(TASK)
    phi, demos = spec.gt_formula(), load_demos(TASK)
    cfg = CRLConfig()
    torch.set_num_threads(cfg.torch_threads)
    k, m = demos.states.shape[2], demos.actions.shape[2]
    from ilcl_lite.logic import to_dfa
    obs_dim = k + to_dfa(phi).n_states + 1
    ref = {E: [] for E in args.members}
    ours = {E: [] for E in args.members}
    before = []
    prof = {E: [] for E in args.members}
    with tempfile.TemporaryDirectory() as tmp:
        before_train = load_before(args.before, Path(tmp))
        for _ in range(args.repeats):          # interleaved, so load changes hit every rate
            if before_train is not None:
                before.append(env_rate(before_train, 1, args.steps, spec, phi, demos))
            for E in args.members:
                ref[E].append(reference(E, obs_dim, m, cfg, args.updates))
                ours[E].append(env_rate(train, E, args.steps, spec, phi, demos))
                prof[E].append(update_profile(E, obs_dim, m, cfg, args.updates))
    lines = [f"Logic-CRL on {TASK} under GT, CRLConfig() defaults (hidden {cfg.hidden}, batch "
             f"{cfg.batch_size}, {cfg.num_envs} envs, UTD {cfg.utd}), torch threads "
             f"{cfg.torch_threads}; {args.steps} timed env steps per member, best of "
             f"{args.repeats}"]
    b = max(before) if before else float("nan")
    if before:
        lines.append(f"before ({args.before}, single seed): {b:7.0f} env steps/s = "
                     f"{b * cfg.utd / max(ref[min(args.members)]):.2f} of the reference's "
                     f"E={min(args.members)} update rate")
    lines.append(f"{'E':>3} {'reference member-updates/s':>27} {'ours member-env-steps/s':>24} "
                 f"{'ours/before':>12} {'ours x utd/reference':>21}")
    for E in args.members:
        r, o = max(ref[E]), max(ours[E])
        lines.append(f"{E:3d} {r:27.0f} {o:24.0f} {o / b:11.2f}x {o * cfg.utd / r:21.2f}")
    lines += ["floor: ours if every op of the update but its matrix products were free (env "
              "stepping, replay and the rest kept)",
              f"{'E':>3} {'update ms':>10} {'matmul share':>13} {'floor member-env-steps/s':>25} "
              f"{'floor/before':>13}"]
    for E in args.members:
        sec, share = min(prof[E])                          # the fastest update's profile
        rest = 1.0 / max(ours[E]) - cfg.utd * sec * (1.0 - share) / E
        lines.append(f"{E:3d} {sec * 1e3:10.2f} {share:13.2f} {1.0 / rest:25.0f} "
                     f"{1.0 / rest / b:12.2f}x")
    wall = time.perf_counter() - t_start
    lines.append(f"wall time {wall:.0f} s")
    print("\n".join(lines))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                            capture_output=True, text=True).stdout.strip() or "unknown"
    cmd = ("python benchmarks/rl_core.py --members " + " ".join(map(str, args.members))
           + f" --steps {args.steps} --updates {args.updates} --repeats {args.repeats} "
           f"--before {args.before}")
    RESULTS.write_text("\n".join([
        "# RL core speed: Logic-CRL ensembles", "",
        f"Written by `{cmd}` at commit {commit}, wall time {wall:.0f} s, on a shared 2-core "
        "machine (compare ratios measured in the same run, not absolute rates).", "",
        "```", *lines, "```", ""]))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
