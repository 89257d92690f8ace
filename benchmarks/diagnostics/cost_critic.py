"""Does Logic-CRL's cost critic stay in its range?  Q_C and the action gradients at the demos.

The step costs of Eq. (11) lie in [0, 1], so the cost critic's value ``Q_C`` lies in
``[0, 1 / (1 - gamma_c)]``, and at the states of the demonstrations (which satisfy GT) the true
value is about 0.  The actor minimises ``lambda Q_C`` through a single cost critic, so where the
critic errs low the actor is drawn to it.  This diagnostic trains Logic-CRL under GT on
Navigation-GT1 (``--steps``, one seed, the game's 128-wide networks) with ``cost_bounds`` off
and on, keeps the trained agent, and evaluates at every demonstration state (the expert's
states relabelled with GT's DFA state, ``t/T``) at the actor's mean action ``mu``, per DFA
state:

- ``Q_r`` (the twin minimum) and ``Q_C``;
- the actor's action gradients of the two terms of Eq. (12): ``|g_r|`` of ``min(Q1, Q2)`` and
  ``|lambda g_C|`` of ``lambda Q_C`` (mean norms), and the cosine of each with the direction to
  the goal;
- the cosine of ``mu`` and of the expert's action with the direction to the goal.

States within 0.1 of the goal are left out (their goal direction is noise).  Writes
``benchmarks/diagnostics/results/cost_critic.md``.

    python benchmarks/diagnostics/cost_critic.py [--steps 20000] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

from ilcl_lite.data import load_demos
from ilcl_lite.harness import git_commit
from ilcl_lite.logic import parse, to_dfa
from ilcl_lite.rl import CRLConfig, train
from ilcl_lite.rl import sac_lagrangian
from ilcl_lite.rl.sac_update import mlp
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
HIDDEN = 128
"""The game's Logic-CRL width (``ilcl.CRL_HIDDEN``)."""
NEAR_GOAL = 0.1
RESULTS = Path(__file__).resolve().parent / "results" / "cost_critic.md"
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = ["benchmarks/diagnostics/results/cost_critic.md"]


def trained_agent(steps: int, seed: int, cost_bounds: bool):
    """(the ``SACLag`` agent, its Policy) after Logic-CRL under GT with the demos in replay."""
    agents = []
    init = sac_lagrangian.SACLag.__init__

    def keep(self, *a, **kw):
        init(self, *a, **kw)
        agents.append(self)

    spec = get_task(TASK)
    phi = parse(spec.gt_constraint, names=spec.feature_names)
    cfg = CRLConfig(total_steps=steps, hidden=HIDDEN, cost_bounds=cost_bounds, progress=False)
    sac_lagrangian.SACLag.__init__ = keep
    try:
        policy = train(spec.make_id, phi, cfg, demos=load_demos(spec.name), seed=seed)
    finally:
        sac_lagrangian.SACLag.__init__ = init
    return agents[0], policy


def _cos(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, 1) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1),
                                         1e-12)


def at_demos(agent) -> list[dict]:
    """Per DFA state visited by the demos: Q values, gradient norms and cosines (see above)."""
    spec = get_task(TASK)
    demos = load_demos(spec.name)
    phi = parse(spec.gt_constraint, names=spec.feature_names)
    S = np.asarray(demos.states)                                      # (N, T+1, k)
    N, T, k = S.shape[0], S.shape[1] - 1, S.shape[2]
    q = to_dfa(phi).run(S)[:, 1:T + 1]                                # q_t, (N, T)
    obs = np.zeros((N, T, agent.D), np.float32)
    obs[:, :, :k] = S[:, :T]
    rows, steps = np.meshgrid(np.arange(N), np.arange(T), indexing="ij")
    obs[rows, steps, k + q] = 1.0
    obs[:, :, -1] = np.arange(T) / T
    x = torch.tensor(obs.reshape(1, N * T, agent.D))
    with torch.no_grad():
        mean, _ = agent.actor(x)
    mu = torch.tanh(mean).requires_grad_(True)                        # (1, NT, m)
    n = agent.critics.n
    qv = mlp(torch.cat([x, mu], -1).expand(n, -1, -1), *agent.critics.params())[2][:, 0]
    q_r, q_c = torch.minimum(qv[0], qv[1]), qv[2]
    g_r = torch.autograd.grad(q_r.sum(), mu, retain_graph=True)[0][0].numpy()
    lam = float(agent.lam[0, 0])
    g_c = -lam * torch.autograd.grad(q_c.sum(), mu)[0][0].numpy()     # the actor's descent
    flat = obs.reshape(N * T, agent.D)
    to_goal = flat[:, 2:4] - flat[:, 0:2]
    far = np.linalg.norm(to_goal, axis=1) > NEAR_GOAL
    expert = np.asarray(demos.actions).reshape(N * T, -1)
    mu_np = mu.detach()[0].numpy()
    out = []
    for state in np.unique(q):
        m = (q.reshape(-1) == state) & far
        out.append({"q": int(state), "n": int(m.sum()),
                    "q_r": float(q_r.detach().numpy()[m].mean()),
                    "q_c": float(q_c.detach().numpy()[m].mean()),
                    "g_r": float(np.linalg.norm(g_r[m], axis=1).mean()),
                    "g_c": float(np.linalg.norm(g_c[m], axis=1).mean()),
                    "cos_r": float(_cos(g_r[m], to_goal[m]).mean()),
                    "cos_c": float(_cos(g_c[m], to_goal[m]).mean()),
                    "cos_mu": float(_cos(mu_np[m], to_goal[m]).mean()),
                    "cos_expert": float(_cos(expert[m], to_goal[m]).mean())})
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=20_000, help="env steps of each training")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.steps < 2000:
        ap.error(f"--steps must be >= 2000 (training starts after 1000), got {args.steps}")
    t0 = time.perf_counter()
    dfa = to_dfa(parse(get_task(TASK).gt_constraint, names=get_task(TASK).feature_names))
    rows = []
    for bounds in (False, True):
        agent, policy = trained_agent(args.steps, args.seed, bounds)
        lam = float(agent.lam[0, 0])
        for r in at_demos(agent):
            rows.append({"bounds": bounds, "lambda": lam, **r})
            print(f"cost_bounds={bounds} lambda {lam:.2f} q={r['q']}: Q_r {r['q_r']:.2f} "
                  f"Q_C {r['q_c']:.3f} |g_r| {r['g_r']:.2f} |lambda g_C| {r['g_c']:.2f} "
                  f"cos(mu, goal) {r['cos_mu']:+.2f}", flush=True)
    command = "python benchmarks/diagnostics/cost_critic.py " + " ".join(
        sys.argv[1:] if argv is None else argv)
    lines = [
        "# Logic-CRL's cost critic at the demonstrations' states", "",
        f"Written by `{command.strip()}` at commit {git_commit()} in "
        f"{time.perf_counter() - t0:.0f} s. Logic-CRL under GT on {TASK}, {args.steps} env "
        f"steps, seed {args.seed}, {HIDDEN}-wide networks, `cost_bounds` off and on; evaluated "
        "at the actor's mean action at every demonstration state more than "
        f"{NEAR_GOAL} from the goal, per GT DFA state (accepting: "
        f"{[int(s) for s in np.flatnonzero(dfa.accepting_mask)]}). The true Q_C there is about 0 "
        "(the demonstrations satisfy GT) and never below 0. *g_r*: the action gradient of "
        "min(Q1, Q2); *lambda g_C*: of -lambda Q_C (the actor's descent direction); cosines "
        "with the direction to the goal, mean over the states.", "",
        "| cost_bounds | lambda | DFA state | states | Q_r | Q_C | mean abs g_r | "
        "mean abs lambda g_C | cos(g_r, goal) | cos(lambda g_C, goal) | cos(mu, goal) | "
        "cos(expert, goal) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {'on' if r['bounds'] else 'off'} | {r['lambda']:.2f} | {r['q']} | "
                     f"{r['n']} | {r['q_r']:.2f} | {r['q_c']:.3f} | {r['g_r']:.2f} | "
                     f"{r['g_c']:.2f} | {r['cos_r']:+.2f} | {r['cos_c']:+.2f} | "
                     f"{r['cos_mu']:+.2f} | {r['cos_expert']:+.2f} |")
    RESULTS.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
