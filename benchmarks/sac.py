"""SAC speed: ilcl_lite.rl vs Stable-Baselines3's SAC vs the bare update floor; then Logic-CRL
on Navigation-GT1 at our default settings until VR <= 10% and REW >= 0.8.

Part 1, equal settings: the same env (the Navigation-GT1 product env), networks 256x256, batch
256, one env and one gradient step per env step, the same torch thread count, Adam, polyak
targets, automatic entropy.  Printed: env steps per second of ours (unconstrained, i.e. plain SAC,
and with the cost critic, SAC-Lag), of SB3, and the *floor*: the rate of the bare tensor work of
one SAC update (actor on s', target twin critics, twin critic forward/backward/Adam, actor
forward, twin critic forward, backward, Adam, temperature Adam, polyak), written as plain torch
with two ``nn.Sequential`` critics and preallocated batches -- no env, no replay, no bookkeeping.
Ours/SB3 and ours/floor are ratios measured in this process (the machine is shared: compare
ratios, not absolute numbers; each rate is the best of ``--repeats`` runs).

Part 2: ``train`` with ``CRLConfig()`` defaults under the GT constraint, evaluated every few
rollout batches on 100 deterministic trajectories; prints the wall time at which VR <= 10% and
REW >= 0.8 were first reached.

    python benchmarks/sac.py [--steps 1500] [--repeats 2] [--threads 1] [--skip-train]
"""

from __future__ import annotations

import argparse
import copy
import time

import gymnasium as gym
import torch
import torch.nn as nn

from ilcl_lite.data import load_demos
from ilcl_lite.envs import register_envs
from ilcl_lite.envs.product import ProductEnv
from ilcl_lite.harness import lower_rewards
from ilcl_lite.metrics import evaluate
from ilcl_lite.rl import CRLConfig, train
from ilcl_lite.task_specs import get_task

TASK = "navigation-gt1"
HIDDEN, BATCH, STARTS = 256, 256, 256
# Repository paths read that other benchmark scripts write, and paths written (benchmarks/ORDER).
NEEDS: list[str] = []
WRITES: list[str] = []


def ours(phi, steps: int, lagrangian: str) -> float:
    cfg = CRLConfig(total_steps=STARTS + steps, num_envs=1, hidden=HIDDEN, batch_size=BATCH,
                    utd=1.0, learning_starts=STARTS, lagrangian=lagrangian, torch_threads=None,
                    critic_lr=3e-4, actor_lr=3e-4, progress=False)
    marks = {}

    def cb(stats):
        if stats["step"] >= STARTS and "t0" not in marks:
            marks["t0"], marks["s0"] = time.perf_counter(), stats["step"]

    train(get_task(TASK).env_id, phi, cfg, seed=0, callback=cb)
    end = time.perf_counter()
    return (STARTS + steps - marks["s0"]) / (end - marks["t0"])


def sb3(phi, steps: int) -> float:
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    register_envs()
    env = ProductEnv(gym.make(get_task(TASK).env_id), phi)

    class Mark(BaseCallback):
        def _on_step(self):
            if self.num_timesteps == STARTS + 25:
                self.t0 = time.perf_counter()
            return True

    mark = Mark()
    model = SAC("MlpPolicy", env, policy_kwargs=dict(net_arch=[HIDDEN, HIDDEN]), batch_size=BATCH,
                train_freq=1, gradient_steps=1, learning_starts=STARTS, buffer_size=100_000,
                seed=0, device="cpu", verbose=0)
    model.learn(STARTS + 25 + steps, callback=mark)
    return steps / (time.perf_counter() - mark.t0)


def floor(obs_dim: int, act_dim: int, steps: int) -> float:
    """Updates per second of the bare SAC update (module docstring)."""
    torch.manual_seed(0)

    def mlp(i, o):
        return nn.Sequential(nn.Linear(i, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, HIDDEN), nn.ReLU(),
                             nn.Linear(HIDDEN, o))

    actor = mlp(obs_dim, 2 * act_dim)
    q1, q2 = mlp(obs_dim + act_dim, 1), mlp(obs_dim + act_dim, 1)
    t1, t2 = copy.deepcopy(q1), copy.deepcopy(q2)
    qparams = list(q1.parameters()) + list(q2.parameters())
    tparams = list(t1.parameters()) + list(t2.parameters())
    q_opt, a_opt = torch.optim.Adam(qparams, 3e-4), torch.optim.Adam(actor.parameters(), 3e-4)
    log_alpha = torch.zeros(1, requires_grad=True)
    e_opt = torch.optim.Adam([log_alpha], 3e-4)
    obs, nobs = torch.randn(BATCH, obs_dim), torch.randn(BATCH, obs_dim)
    act, rew, done = torch.rand(BATCH, act_dim), torch.randn(BATCH), torch.zeros(BATCH)

    def pi(o):
        mean, log_std = actor(o).chunk(2, -1)
        log_std = torch.tanh(log_std)
        x = mean + log_std.exp() * torch.randn_like(mean)
        y = torch.tanh(x)
        return y, (-0.5 * ((x - mean) / log_std.exp()) ** 2 - log_std
                   - torch.log(1 - y * y + 1e-6)).sum(-1)

    def update():
        alpha = log_alpha.exp().detach()
        with torch.no_grad():
            na, nlp = pi(nobs)
            x = torch.cat([nobs, na], 1)
            y = rew + 0.99 * (1 - done) * (torch.minimum(t1(x), t2(x))[:, 0] - alpha * nlp)
        x = torch.cat([obs, act], 1)
        loss = ((q1(x)[:, 0] - y) ** 2).mean() + ((q2(x)[:, 0] - y) ** 2).mean()
        q_opt.zero_grad()
        loss.backward()
        q_opt.step()
        a, lp = pi(obs)
        x = torch.cat([obs, a], 1)
        aloss = (alpha * lp - torch.minimum(q1(x), q2(x))[:, 0]).mean()
        a_opt.zero_grad()
        aloss.backward()
        a_opt.step()
        eloss = -(log_alpha * (lp.detach() - act_dim)).mean()
        e_opt.zero_grad()
        eloss.backward()
        e_opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(tparams, qparams, 0.005)

    for _ in range(10):
        update()
    t0 = time.perf_counter()
    for _ in range(steps):
        update()
    return steps / (time.perf_counter() - t0)


def time_to_target(phi, demos, budget: float) -> None:
    spec = get_task(TASK)
    cfg = CRLConfig(progress=False, total_steps=10**7, time_limit=budget, torch_threads=None)
    found = {}
    t0 = time.perf_counter()
    batches = [0]

    def cb(stats):
        batches[0] += 1
        if batches[0] % 10:
            return False
        t_eval = time.perf_counter()
        ro = stats["policy"].sample(100, seed=12345)
        m = evaluate(phi, ro.states, ro.rewards, demos.rewards, lower_rewards(TASK))
        found["eval_time"] = found.get("eval_time", 0.0) + time.perf_counter() - t_eval
        print(f"  step {stats['step']:6d}  train {stats['time']:6.1f}s  VR {m.vr:5.1f}%  "
              f"REW {m.rew:.3f}  lambda {stats['lambda']:.3f}", flush=True)
        if m.vr <= 10.0 and m.rew >= 0.8:
            found.update(step=stats["step"], train_time=stats["time"], vr=m.vr, rew=m.rew)
            return True
        return False

    train(spec.env_id, phi, cfg, demos=demos, seed=0, callback=cb)
    wall = time.perf_counter() - t0
    if "step" in found:
        print(f"defaults reached VR {found['vr']:.1f}% <= 10% and REW {found['rew']:.3f} >= 0.8 "
              f"after {found['step']} env steps: {found['train_time']:.1f}s of training "
              f"({wall:.1f}s wall incl. {found['eval_time']:.1f}s of evaluation)")
    else:
        print(f"defaults did NOT reach VR <= 10% and REW >= 0.8 within {budget:.0f}s of training")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=1500, help="timed env steps per agent")
    ap.add_argument("--repeats", type=int, default=2, help="runs per agent (best is kept)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads for every agent")
    ap.add_argument("--skip-train", action="store_true", help="skip part 2")
    ap.add_argument("--skip-speed", action="store_true", help="skip part 1")
    ap.add_argument("--budget", type=float, default=600.0, help="part 2 training time limit (s)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    phi = get_task(TASK).gt_formula()
    env = ProductEnv(gym.make(get_task(TASK).env_id), phi)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    if not args.skip_speed:
        speed(phi, obs_dim, act_dim, args)
    if not args.skip_train:
        print("Logic-CRL defaults on Navigation-GT1 under the GT constraint:")
        time_to_target(phi, load_demos(TASK), args.budget)


def speed(phi, obs_dim: int, act_dim: int, args) -> None:
    print(f"SAC {HIDDEN}x{HIDDEN}, batch {BATCH}, 1 env, 1 gradient step per env step, "
          f"torch threads {args.threads}, {args.steps} timed steps, best of {args.repeats}")
    rates = {"ours (SAC)": [], "ours (SAC-Lag)": [], "SB3 SAC": [], "floor": []}
    for _ in range(args.repeats):             # interleaved, so load changes hit every agent
        rates["floor"].append(floor(obs_dim + 1, act_dim, args.steps))
        rates["ours (SAC)"].append(ours(phi, args.steps, "none"))
        rates["SB3 SAC"].append(sb3(phi, args.steps))
        rates["ours (SAC-Lag)"].append(ours(phi, args.steps, "pid"))
    best = {k: max(v) for k, v in rates.items()}
    for k, v in best.items():
        print(f"  {k:16s} {v:8.1f} steps/s")
    print(f"ours/SB3   = {best['ours (SAC)'] / best['SB3 SAC']:.2f}x   (target >= 1.2x)")
    print(f"ours/floor = {100 * best['ours (SAC)'] / best['floor']:.0f}%   (target >= 75%)")
    print(f"SB3/floor  = {100 * best['SB3 SAC'] / best['floor']:.0f}%")
    print(f"SAC-Lag/SB3 SAC = {best['ours (SAC-Lag)'] / best['SB3 SAC']:.2f}x "
          "(one more critic head)")


if __name__ == "__main__":
    main()
