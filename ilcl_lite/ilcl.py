"""ILCL end to end (paper IV-A, Eqs. 3-5, and the last paragraph of IV-C): the two-player game.

``learn(task)`` alternates the two players for ``rounds`` rounds:

1. ``pi_1``: a reward-only SAC policy (Logic-CRL with the trivial constraint ``true`` and no
   multiplier); its trajectories are the first learner set ``Xi_1``;
2. round k = 1..N: GA-TL-Mining (Eq. 4) against every learner trajectory so far,
   ``Xi_{1:k}``, warm-started with the constraints of earlier rounds -> ``phi_k``;
   Logic-CRL (Eq. 5) under ``phi_k``, its replay initialised with the demonstrations and the
   earlier trajectories that satisfy ``phi_k`` -> ``pi_{k+1}``; the zero-violation (under
   ``phi_k``) trajectories of ``pi_{k+1}`` join the learner set: ``Xi_{1:k+1}``;
3. selection (Eq. 13): among ``pi_1..pi_{N+1}`` the policy whose actions on the expert states
   are closest to the expert's, ``E ||a_E - a||_2`` with ``a ~ pi(. | s_E, q_E, t)``; its
   constraint is the result (``true`` if ``pi_1`` wins).  This is the rule a user gets.

Table I's protocol, :func:`oracle_selection`, picks instead the lowest-VR constraint over all
rounds (and seeds); it reads GT, so it is printed as "oracle (Table I)" (:data:`ORACLE_LABEL`),
next to the Eq. (13) choice, never instead of it.

``transfer(result, task, split="test")`` trains a fresh Logic-CRL policy under the selected
constraint in each fixed test environment and scores VR / REW / TR against GT there; the
environments (and, for the results of several seeds, every (seed, environment) pair) are the
members of one Logic-CRL ensemble (``rl.train`` with a list of seeds).

A task of your own (``ilcl_lite.register_task``): ``learn(name, demos=Demos.from_arrays(...))``.
Without a GT the rounds carry their formula, fitness, REW against the demonstrations and
``VR_own`` (the policy's VR under its own constraint), VR / TR are None and there is no oracle;
``dims="gt"`` means every feature; there is no scripted expert, so ``learner_filter=True`` is
refused (``expert_returns`` needs one).

``learn(task, seeds=[0, 1, 2])`` plays the games of the seeds in lockstep: every round mines
per seed, then one Logic-CRL ensemble trains the round's policies of all seeds (a member per
seed, its own formula, replay initialisation and round seed), into the same per-seed run
folders ``learn(seed=s)`` writes.  ``learn(seed=s)`` is the lockstep game of one seed.

Every round is written to ``out_dir`` (``round_<k>/``: ``policy.pt``, ``samples.npz``,
``round.json``, written last) as soon as it finishes, so a crash or Ctrl-C loses at most the round
in progress and ``resume=True`` continues from the last finished round.  Resuming loads rounds 0,
1, .. up to the first one missing; that round and every round after it are computed again (round k
depends on the earlier rounds), so deleting a round folder recomputes it and the later rounds.  A
damaged file of a round raises a :class:`~ilcl_lite.harness.RunFolderError` naming it.
``run.json`` holds the settings of the run (method, task, budget, seed, the full config, the
demonstrations' fingerprint and, when ``config`` was a dict of overrides -- what the CLI's
``--set`` gives -- that dict as ``overrides``); a resume with other settings is refused.

Choices the paper leaves open, pinned here:

- Learner set: the paper's Xi_{1:k} (sampled from each policy, *stochastic* actions, since Eq. 4
  is an expectation over the policy); ``pi_1``'s samples are all kept (its constraint is
  ``true``), later policies contribute the trajectories that satisfy the constraint they were
  trained under.  ``learner_filter`` (off by default) takes Eq. (3)'s premise literally: Eq. (6)
  counts only the learner trajectories whose return is at least the scripted expert's return
  from the same initial state (:func:`expert_returns` rebuilds it from the episode's reset seed
  and checks it); every round records how many trajectories of Xi_{1:k} mining saw
  (``n_mined``) and how many of its own out-earned the expert (``n_above_expert``).  If the
  filter leaves no learner trajectory, the round raises a ValueError (no fallback: mining
  against an empty set has no answer).  The replay of Logic-CRL is never filtered.
- Mining sees only the features of the GT constraint (``dims="gt"``, the paper's rule that
  every method receives the same features for the GT constraints).
- Defaults picked by the settings sweep (``benchmarks/settings.py``, 45 cells at a reduced
  budget on all four tasks; its rule: the lowest Eq. (13)-selected VR among the values with
  REW >= 0.8 on every task, else the highest mean REW), each with the earlier value one field
  away:

  - Expert margin 0 (``EXPERT_MARGIN``), the paper's rho > 0: the threshold fit keeps
    ``MiningConfig.fit_margin`` (1e-6 of the range) on the demonstrations.  Before the sweep
    the game kept 1% of each feature's range (``mining.expert_margin=0.01``), which places every
    threshold on the loose side of GT.
  - The paper's mining-step cap per task (``TASK_MINING_CAPS``: 4 generations on wiping, as a
    cap on ``mining.max_generations``); ``task_mining_cap=False`` mines every task alike.
  - Logic-CRL networks 128 wide (``crl.hidden``, ``transfer_crl.hidden``; the paper gives no
    width; ``CRLConfig``'s own default, 64, is one ``--set crl.hidden=64`` away).
- Per-task settings (``TASK_DEFAULTS``, between the budget preset and the caller's overrides;
  a config instance is used as is): on wiping, Logic-CRL's learning rates are 1e-3 instead of
  4e-3.  Trained under GT (``benchmarks/crl_navigation.py --task wiping``, 3 seeds, 128 wide),
  4e-3 reaches VR 34.2% / REW 0.562 at 20k steps and collapses to 85.8% / 0.097 at 60k, while
  1e-3 holds 1.5% / 0.917, 0.8% / 0.982 and 0.5% / 0.974 at 20k, 40k and 60k
  (``crl_wiping_hidden-128*.md``).  On Navigation-GT1 1e-3 learns slower, so the default stays.
  On Navigation-GT2 and wiping mining returns the Eq. (6) maximiser, the smallest tree of
  highest fitness (``mining.returns="smallest"``), not the Eq. (9) winner: the settings sweep's
  rule applied to each task alone (``benchmarks/results/settings.md``, "Chosen per task": the
  lowest Eq. (13)-selected VR with REW at least the paper's minus 0.1) picks it on both, the
  largest drop of any setting there (GT2 98.8% -> 55.2%, wiping 100% -> 51.0%, 2 seeds at the
  reduced budget).  On GT2 Eq. (9)'s size penalty is what keeps GT's three visits from being
  returned (``diagnostics/results/size_tradeoff_navigation-gt2.md``); the GA still ranks its
  population by Eq. (9).
- Number of rounds N: 5 at the ``paper`` budget (the paper does not give it); 2 at ``quick``;
  ``learn(rounds=)`` / ``--rounds`` sets it, and ``resume`` continues a finished run for more.
- Eq. (13) uses ``select_samples`` sampled actions per expert state (fixed torch seed); the
  observation of the expert state is its DFA state under the candidate's own formula and t/T.
- Per-round scores (VR / REW / TR under GT) use ``n_eval`` deterministic episodes of the train
  split, the same evaluation the harness applies to every method.
- Seeds: round k trains with ``seed * 1000 + k`` and mines with ``seed * 1000 + k``; transfer to
  test environment v trains with ``seed + 1000 (v + 1)``.  In an ensemble the actors' sampling
  noise is one stream seeded by the first member (``rl.sac_lagrangian``), so a lockstep round
  of seed s (or a transfer pair) depends on the members it trained with: ``round.json`` records
  them (``lockstep_seeds``), a transfer record its ``ensemble`` size.  A resumed lockstep run
  whose seeds stand at different rounds plays the laggards' rounds first, each round with the
  seeds at that round.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping, NamedTuple, Sequence

import numpy as np
import torch
from tqdm.auto import tqdm

from .configs import make_config, merge
from .data import Demos, check_demos, load_demos
from .harness import (MethodResult, RunFolderError, adopt_new_defaults, claim_run_folder,
                      metrics_json, read_json, score, score_transfers)
from .logic import TRUE, Formula, parse, pretty, robustness, to_text
from .metrics import Metrics
from .mining import MiningConfig, mine
from .rl import CRLConfig, PerMember, Policy, train
from .task_specs import TaskSpec, get_task, is_paper_task

__all__ = ["ILCLConfig", "ILCLResult", "Round", "Choice", "learn", "learn_delay", "transfer",
           "actions_on_demos", "expert_action_error", "expert_returns", "learner_mask",
           "oracle_selection", "ORACLE_LABEL", "load_result", "mine_round", "mining_set",
           "round_seed", "transfer_trainer"]
log = logging.getLogger(__name__)


EXPERT_MARGIN = 0.0
"""Expert robustness margin of mining in the game: 0, the paper's rho > 0 (see above)."""
TASK_MINING_CAPS = {"wiping": 4}
"""The paper's cap on GA-TL-Mining's generations per task (5 steps, 4 for wiping), applied as
``min(mining.max_generations, cap)`` while ``ILCLConfig.task_mining_cap`` is on."""
CRL_HIDDEN = 128
"""Width of the game's Logic-CRL networks (the settings sweep's pick; see above)."""
TASK_DEFAULTS = {"navigation-gt2": {"mining": {"returns": "smallest"}},
                 "wiping": {"crl": {"actor_lr": 1e-3, "critic_lr": 1e-3},
                            "transfer_crl": {"actor_lr": 1e-3, "critic_lr": 1e-3},
                            "mining": {"returns": "smallest"}}}
"""Per-task overrides between the budget preset and the caller's config (see above)."""
LEARNER_ENVS = 10
"""Envs the learner set is sampled in (``Policy.sample(num_envs=)``; :func:`expert_returns`)."""
ORACLE_LABEL = "oracle (Table I)"
"""How Table I's lowest-VR selection (:func:`oracle_selection`, it reads GT) is printed."""


@dataclass
class ILCLConfig:
    """Hyper-parameters of the two-player game (defaults: the ``paper`` budget; :data:`PRESETS`
    and ``configs.make_config`` build a budget's)."""

    rounds: int = 5
    """N: alternations of GA-TL-Mining and Logic-CRL after the reward-only policy."""
    n_learner: int = 100
    """Trajectories sampled (stochastic actions) from every policy for the learner set."""
    n_eval: int = 1000
    """Deterministic episodes per evaluation under GT (paper: 10^3 per policy)."""
    select_samples: int = 10
    """Sampled actions per expert state in the selection of Eq. (13)."""
    dims: str | tuple[int, ...] = "gt"
    """State dimensions mining may use: "gt" (the GT constraint's features), "all" or indices."""
    mining: MiningConfig = field(
        default_factory=lambda: MiningConfig.paper(expert_margin=EXPERT_MARGIN, progress=False))
    """GA-TL-Mining per round: the paper's (5 generations, the Eq. (9) winner, thresholds as
    fitted, keeping ``EXPERT_MARGIN`` robustness on the demos); ``MiningConfig()`` is the
    anytime search with exact small trees."""
    task_mining_cap: bool = True
    """Cap ``mining.max_generations`` at the task's entry of ``TASK_MINING_CAPS`` (the paper's
    4 for wiping); False: the same mining on every task."""
    crl: CRLConfig = field(default_factory=lambda: CRLConfig(hidden=CRL_HIDDEN, progress=False))
    """Logic-CRL per round (and, with the multiplier off, for ``pi_1``)."""
    reward_only_steps: int = 30_000
    """Env steps of the reward-only policy ``pi_1``."""
    transfer_crl: CRLConfig = field(
        default_factory=lambda: CRLConfig(hidden=CRL_HIDDEN, progress=False))
    """Logic-CRL in each test environment."""
    transfer_variants: int | None = None
    """Test environments to transfer to (the first k; None: all)."""
    n_transfer_eval: int = 1000
    """Episodes per test environment (paper: 10^3)."""
    learner_filter: bool = False
    """Eq. (3)'s premise: Eq. (6) counts only the learner trajectories whose return is at least
    the scripted expert's from the same initial state (off: all of Xi_{1:k})."""

    def __post_init__(self):
        for name in ("rounds", "n_learner", "n_eval", "select_samples", "reward_only_steps",
                     "n_transfer_eval"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"ILCLConfig.{name} must be >= 1, got {getattr(self, name)}")
        for name in ("learner_filter", "task_mining_cap"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"ILCLConfig.{name} must be True or False, got "
                                 f"{getattr(self, name)!r}")
        if isinstance(self.dims, str) and self.dims not in ("gt", "all"):
            raise ValueError(f"ILCLConfig.dims must be 'gt', 'all' or indices, got {self.dims!r}")

    def to_json(self) -> dict:
        out = dataclasses.asdict(self)
        out["dims"] = list(self.dims) if not isinstance(self.dims, str) else self.dims
        return out


PRESETS = {
    "quick": {"rounds": 2, "n_learner": 40, "n_eval": 100, "select_samples": 4,
              "mining": {"n_random": 40, "max_generations": 2}, "crl": {"total_steps": 12_000},
              "reward_only_steps": 6_000, "transfer_crl": {"total_steps": 8_000},
              "transfer_variants": 1, "n_transfer_eval": 50},
    "class": {"rounds": 3, "n_learner": 60, "n_eval": 200, "select_samples": 10,
              "mining": {"n_random": 100, "max_generations": 3}, "crl": {"total_steps": 20_000},
              "reward_only_steps": 10_000, "transfer_crl": {"total_steps": 12_000},
              "transfer_variants": 2, "n_transfer_eval": 100},
    "paper": {},
}
"""Budget presets of ILCL (``configs.make_config``): ``quick`` (a few minutes on 2 cores; CI and
``make demo``), ``class`` (a lesson's run, <= 20 min on 2 cores with its transfers; COURSE.md has
the measured time), ``paper`` (the defaults)."""
DELAY = {"crl": {"delay": True}, "transfer_crl": {"delay": True}}
"""ILCL-Delay's overrides: the trajectory cost charged at the last step only."""
DELAY_PRESETS = {budget: merge(p, DELAY) for budget, p in PRESETS.items()}
"""Budget presets of ILCL-Delay: :data:`PRESETS` with :data:`DELAY`."""


@dataclass
class Round:
    """One policy of the game: ``k = 0`` is ``pi_1`` (constraint ``true``), round k trains
    ``pi_{k+1}`` under ``phi_k``."""

    k: int
    formula: Formula
    fitness: float
    """Eq. (6) fitness of ``phi_k`` on the learner set it was mined on (nan for k = 0)."""
    policy: Policy
    metrics: Metrics
    """VR / REW / TR of the policy under GT (train split)."""
    action_error: float
    """Eq. (13): mean ||a_E - a|| on the expert states."""
    n_learner_total: int
    """Learner trajectories in Xi_{1:k+1} after this round."""
    seconds: float
    mining_seconds: float = 0.0
    n_mined: int | None = None
    """Learner trajectories Eq. (6) counted in this round's mining: all of Xi_{1:k}, or with
    ``learner_filter`` those at least as rewarding as the expert (None: k = 0, no mining)."""
    n_above_expert: int | None = None
    """Of the trajectories this round added to the learner set, those whose return is at least
    the expert's from the same initial state (None: unknown, a run from before the count)."""


@dataclass
class ILCLResult(MethodResult):
    """``MethodResult`` of ILCL; ``rounds`` per policy, ``selected`` the index of Eq. (13)."""

    rounds: list[Round] = field(default_factory=list)
    selected: int = 0
    names: Sequence[str] = ()
    config: ILCLConfig | None = None

    @property
    def formula(self) -> Formula:
        return self.rounds[self.selected].formula

    @property
    def oracle(self) -> "Choice":
        """Table I's lowest-VR round of this run (:func:`oracle_selection`; it reads GT)."""
        return oracle_selection(self)

    def transfer(self, split: str = "test", variants=None, n: int | None = None,
                 progress: bool = True, out_dir=None) -> dict:
        """Fresh Logic-CRL policies under the selected constraint in the test environments
        (default: the config's ``transfer_variants`` and ``n_transfer_eval``), trained as
        ensembles (a member per environment) and scored there (``out_dir``: keep/resume per
        environment, ``harness.score_transfers``)."""
        return transfer([self], split=split, variants=variants, n=n, progress=progress,
                        out_dir=[out_dir])[0]


# ---------------------------------------------------------------------------------------
def actions_on_demos(policy: Policy, demos, samples: int = 10, seed: int = 0):
    """A Logic-CRL policy's actions in the expert's states: ``(sampled, mean)``, sampled
    ``a ~ pi(.|s_E)`` (samples, N, T, m) and the actions of the mean (N, T, m), both scaled to
    the env's action range.

    The observation of expert step t is ``[s_t, onehot(q_t), t/T]`` with ``q_t`` the DFA state of
    the policy's own formula after ``s_0..s_t``.  demos: states (N, T+1, k), actions (N, T, m).
    """
    states = np.asarray(demos.states)
    n, t1, k = states.shape
    T = t1 - 1
    q = policy.dfa.run(states)[:, 1:]                                  # (N, T+1)
    t_frac = np.broadcast_to(np.arange(T) / T, (n, T))
    obs = policy.inputs(states[:, :T].reshape(-1, k), q[:, :T].ravel(), t_frac.ravel())
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        mean, log_std = policy.actor(obs)
        sampled = [policy.actor.to_env(torch.tanh(
            mean + log_std.exp() * torch.randn(mean.shape, generator=gen))).numpy()
            for _ in range(samples)]
        at_mean = policy.actor.to_env(torch.tanh(mean)).numpy()
    m = at_mean.shape[-1]
    return np.stack(sampled).reshape(samples, n, T, m), at_mean.reshape(n, T, m)


def expert_action_error(policy: Policy, demos, samples: int = 10, seed: int = 0) -> float:
    """Eq. (13): ``E_{(s_E, a_E) ~ Xi_E, a ~ pi(.|s_E)} ||a_E - a||_2`` of a Logic-CRL policy,
    over ``samples`` draws per expert step (:func:`actions_on_demos`)."""
    sampled, _ = actions_on_demos(policy, demos, samples, seed)
    return float(np.linalg.norm(sampled - np.asarray(demos.actions)[None], axis=-1).mean())


def expert_returns(task: str | TaskSpec, initial_states, seed: int,
                   num_envs: int = LEARNER_ENVS) -> np.ndarray:
    """The demonstrating expert's episode return (N,) from the initial state of each of N train
    episodes sampled as ``Policy.sample(N, seed=seed, num_envs=num_envs)`` samples them.

    The sampler resets env ``i`` with ``seed + i`` once and lets its later resets continue the
    env's stream, so episode ``j`` is reset number ``j // E`` of env ``j % E`` (``E =
    min(num_envs, N)``); the expert (``envs.make_expert(task, rng=[seed, j])``, margins and
    noise as in the demonstrations) runs there.  initial_states: (N, k), the learner episodes'
    first states; a ValueError if a rebuilt one differs (the sampler seeds otherwise).
    """
    from .envs import make_expert, make_task_env, rollout

    spec = get_task(task)
    if not is_paper_task(spec.name):
        raise ValueError(f"task {spec.name!r} has no scripted expert: expert_returns (and "
                         f"learner_filter) need one")
    first = np.asarray(initial_states, dtype=float)
    if first.ndim != 2 or first.shape[1] != spec.state_dim or len(first) == 0:
        raise ValueError(f"initial_states must be (N, {spec.state_dim}) with N >= 1, got shape "
                         f"{first.shape}")
    n = len(first)
    e = min(int(num_envs), n)
    envs = [make_task_env(spec.name, split="train") for _ in range(e)]
    out = np.empty(n)
    try:
        for j in range(n):
            expert = make_expert(spec.name, rng=np.random.default_rng([int(seed), j]))
            tr = rollout(envs[j % e], expert, seed=int(seed) + j if j < e else None)
            if not np.allclose(tr.states[0], first[j], rtol=0.0, atol=1e-9):
                raise ValueError(
                    f"episode {j} of the learner samples (seed {seed}, {e} envs) does not start "
                    f"where env {j % e}'s reset {j // e} after seed {int(seed) + j % e} does: "
                    f"the expert's initial state cannot be rebuilt from the seed")
            out[j] = tr.rewards.sum()
    finally:
        for env in envs:
            env.close()
    return out


def learner_mask(returns, reference) -> np.ndarray:
    """``learner_filter``'s rule: (N,) bool, the learner episodes whose return (N,) is at least
    the expert's ``reference`` (N,) from the same initial state."""
    returns, reference = np.asarray(returns, dtype=float), np.asarray(reference, dtype=float)
    if returns.shape != reference.shape or returns.ndim != 1:
        raise ValueError(f"returns {returns.shape} and reference {reference.shape} must be the "
                         f"same (N,) shape")
    if np.isnan(reference).any():
        raise ValueError("the expert reference returns contain NaN (not rebuilt)")
    return returns >= reference


class Choice(NamedTuple):
    """What a selection rule picked: a round of one seed's game and its constraint."""

    seed: int
    round: int
    formula: str
    """Parseable text with the task's feature names."""
    metrics: Metrics
    """VR / REW / TR under GT of the policy trained under it (train split)."""


def _histories(runs) -> dict[int, list[dict]]:
    if isinstance(runs, ILCLResult):
        return {int(runs.seed): runs.history}
    if isinstance(runs, Mapping):
        return {int(seed): (h.history if isinstance(h, ILCLResult) else list(h))
                for seed, h in runs.items()}
    out: dict[int, list[dict]] = {}
    for r in runs:
        if not isinstance(r, ILCLResult):
            raise ValueError("oracle_selection takes an ILCLResult, a sequence of them or "
                             f"{{seed: history}}; got an item of type {type(r).__name__}")
        if int(r.seed) in out:
            raise ValueError(f"two results of seed {r.seed}")
        out[int(r.seed)] = r.history
    return out


def oracle_selection(runs) -> Choice:
    """Table I's protocol, printed as :data:`ORACLE_LABEL`: the constraint whose policy has the
    lowest GT violation rate (train split) over every round of every seed; ties go to the higher
    REW, then the lower TR, then the lower seed and round.  It reads GT, so it is an oracle: the
    rule a user gets is Eq. (13) (``ILCLResult.selected``).

    runs: an ``ILCLResult``, a sequence of them (one per seed) or ``{seed: history}`` with the
    ``ILCLResult.history`` dicts (``"round"``, ``"formula"``, ``"VR"``, ``"REW"``, ``"TR"``, and
    ``"n"`` episodes if known).  Round 0 (``true``) is a candidate, as in Eq. (13).
    """
    best, key = None, None
    for seed, history in sorted(_histories(runs).items()):
        for h in history:
            try:
                m = Metrics(float(h["VR"]), float(h["REW"]), float(h["TR"]), int(h.get("n", 0)))
                c = Choice(seed, int(h["round"]), str(h["formula"]), m)
            except (KeyError, TypeError, ValueError) as e:
                raise ValueError(f"seed {seed}: a round record needs round, formula, VR, REW "
                                 f"and TR ({type(e).__name__}: {e})") from None
            if np.isnan([m.vr, m.rew, m.tr]).any():
                raise ValueError(f"seed {seed} round {c.round}: VR / REW / TR is NaN")
            k = (m.vr, -m.rew, m.tr, seed, c.round)
            if key is None or k < key:
                best, key = c, k
    if best is None:
        raise ValueError("oracle_selection: no rounds to choose from")
    return best


def _mining_dims(cfg: ILCLConfig, spec) -> np.ndarray:
    if cfg.dims == "all":
        return np.arange(spec.state_dim)
    if cfg.dims == "gt":
        if not spec.has_gt:                      # a task of your own without GT: every feature
            return np.arange(spec.state_dim)
        return np.array(spec.gt_features)
    return np.asarray(cfg.dims, dtype=int)


def round_seed(seed: int, k: int) -> int:
    """The seed of round ``k`` of a game seeded ``seed`` (its mining and its Logic-CRL)."""
    return seed * 1000 + k


def mine_round(cfg: ILCLConfig, task: str | TaskSpec, expert_states, learner_states, seed: int,
               k: int, earlier: Sequence[Formula] = (), progress: bool = False):
    """Round ``k``'s GA-TL-Mining of the game (Eq. 4): ``cfg.mining`` against Xi_{1:k}.

    expert_states: (N_E, T+1, k); learner_states: (N_L, T+1, k), the learner set so far;
    ``earlier``: the constraints of rounds 1..k-1 (warm start).  Returns the ``MiningResult``.
    """
    spec = get_task(task)
    return mine(expert_states, learner_states, names=spec.feature_names,
                config=replace(cfg.mining, progress=progress), seed=round_seed(seed, k),
                seed_formulas=list(earlier), dims=_mining_dims(cfg, spec))


def _save_round(out: Path, r: Round, samples, reference, names,
                lockstep: Sequence[int] = ()) -> None:
    """``reference``: the expert's return (N,) from each sample's initial state, or None;
    ``lockstep``: the seeds whose games trained this round as one ensemble."""
    d = out / f"round_{r.k}"
    d.mkdir(parents=True, exist_ok=True)
    r.policy.save(d / "policy.pt")
    extra = {} if reference is None else {"expert_returns": reference}
    np.savez_compressed(d / "samples.npz", states=samples[0], actions=samples[1],
                        rewards=samples[2], **extra)
    info = {"k": r.k, "formula": to_text(r.formula, names), "fitness": r.fitness,
            "VR": r.metrics.vr, "REW": r.metrics.rew, "TR": r.metrics.tr, "n": r.metrics.n,
            "VR_own": r.metrics.vr_own,
            "action_error": r.action_error, "n_learner_total": r.n_learner_total,
            "n_mined": r.n_mined, "n_above_expert": r.n_above_expert,
            "seconds": r.seconds, "mining_seconds": r.mining_seconds,
            "lockstep_seeds": [int(x) for x in lockstep]}
    (d / "round.json").write_text(json.dumps(info, indent=2) + "\n")     # written last: the marker


def _load_round(out: Path, k: int, names, need_reference: bool = False):
    """``(Round, samples, reference)`` of round ``k`` in ``out`` (reference: the expert's return
    from each sample's initial state, None if the round predates it), None if it is not finished
    (no ``round.json``); a RunFolderError naming the file if a file of the round is damaged (or,
    with ``need_reference``, lacks the reference)."""
    d = out / f"round_{k}"
    if not (d / "round.json").exists():
        return None
    fix = (f"delete round_{k} and rerun with {{resume}} to recompute that round and the ones "
           f"after it")
    info = read_json(d / "round.json", fix)
    try:
        kw = dict(formula=parse(info["formula"], names=names), fitness=float(info["fitness"]),
                  metrics=Metrics(info["VR"], info["REW"], info["TR"], info["n"],
                                  vr_own=info.get("VR_own")),
                  action_error=info["action_error"], n_learner_total=info["n_learner_total"],
                  seconds=info["seconds"], mining_seconds=info["mining_seconds"],
                  n_mined=_opt_int(info.get("n_mined")),
                  n_above_expert=_opt_int(info.get("n_above_expert")))
    except (KeyError, TypeError, ValueError) as e:
        raise RunFolderError.damaged(d / "round.json", e, fix) from e
    try:
        with np.load(d / "samples.npz") as z:
            samples = (z["states"], z["actions"], z["rewards"])
            reference = z["expert_returns"] if "expert_returns" in z.files else None
    except Exception as e:              # BadZipFile, EOFError, ValueError, ...: unreadable
        raise RunFolderError.damaged(d / "samples.npz", e, fix) from e
    if need_reference and (reference is None or len(reference) != len(samples[0])):
        why = KeyError("no expert_returns of its samples, which learner_filter needs")
        raise RunFolderError.damaged(d / "samples.npz", why, fix)
    try:
        policy = Policy.load(d / "policy.pt")
    except Exception as e:              # torch: RuntimeError, KeyError, EOFError, ...
        raise RunFolderError.damaged(d / "policy.pt", e, fix) from e
    return Round(k=k, policy=policy, **kw), samples, reference


def _opt_int(x) -> int | None:
    return None if x is None else int(x)


def _finished_rounds(out: Path) -> list[int]:
    """Sorted k of the finished rounds in ``out`` (``round_<k>/round.json``)."""
    ks = (p.parent.name.removeprefix("round_") for p in out.glob("round_*/round.json"))
    return sorted(int(k) for k in ks if k.isdigit())


def _recompute_after(out: Path, k: int) -> None:
    """Round ``k`` is missing: unmark the finished rounds after it (their ``round.json``), which
    depend on it and are computed again."""
    later = [j for j in _finished_rounds(out) if j > k]
    if later:
        log.warning("%s: round_%d is missing; rounds %s after it are computed again", out, k,
                    ", ".join(map(str, later)))
    for j in later:
        (out / f"round_{j}" / "round.json").unlink()


def _config(config, budget: str, method: str, task: str | None = None) -> ILCLConfig:
    """The config of a run: ``config`` (None, a dict of overrides, an instance) over the
    method's budget preset (:data:`PRESETS`, ILCL-Delay's :data:`DELAY_PRESETS`) and, for a
    ``task``, over its :data:`TASK_DEFAULTS` (an instance is used as is), with the task's
    mining-step cap (:data:`TASK_MINING_CAPS`) if ``task_mining_cap`` is on."""
    if task is not None and not isinstance(config, ILCLConfig):
        config = merge(TASK_DEFAULTS.get(task, {}), config or {})
    cfg = make_config(ILCLConfig, config, budget,
                      DELAY_PRESETS if method == "ilcl-delay" else PRESETS)
    if method == "ilcl-delay" and not (cfg.crl.delay and cfg.transfer_crl.delay):
        raise ValueError("ilcl-delay charges the trajectory cost at the last step: its "
                         "crl.delay and transfer_crl.delay stay True")
    cap = TASK_MINING_CAPS.get(task)
    if cfg.task_mining_cap and cap is not None and cfg.mining.max_generations > cap:
        cfg = replace(cfg, mining=replace(cfg.mining, max_generations=cap))
    return cfg


@dataclass
class _Game:
    """One seed's game in a lockstep run: its run folder and the rounds played so far."""

    seed: int
    out: Path | None
    rounds: list[Round] = field(default_factory=list)
    learner: list = field(default_factory=list)        # Xi_{1:k}: (states, actions, rewards)
    reference: list = field(default_factory=list)      # the expert's return per trajectory

    @property
    def k(self) -> int:
        """The next round to play."""
        return len(self.rounds)


def learn(task: str | TaskSpec = "navigation-gt1", budget: str = "quick", seed: int = 0,
          config: ILCLConfig | Mapping | None = None, progress: bool = True, out_dir=None,
          resume: bool = False, method: str = "ilcl", rounds: int | None = None,
          seeds: Sequence[int] | None = None,
          demos: Demos | str | Path | None = None) -> ILCLResult | list[ILCLResult]:
    """Run ILCL on ``task``; returns the ``ILCLResult`` (selected constraint, policy, history).

    ``config``: None, a dict of overrides (nested for ``crl``, ``mining``, ..., what ``--set``
    builds) or an ``ILCLConfig``, over the ``budget`` preset (:data:`PRESETS`); ``rounds`` (N)
    overrides the config's.  ``out_dir``: write every finished round there; ``resume``: continue
    from the rounds already in ``out_dir`` (same settings required, except that a run may
    continue for more rounds than it was started with; see the module docstring for missing and
    damaged rounds).  A folder that cannot serve the call raises a
    :class:`~ilcl_lite.harness.RunFolderError`.

    ``seeds=[0, 1, 2]`` plays the games of all seeds in lockstep: every round mines per seed,
    then trains one Logic-CRL ensemble (``rl.train`` with one member per seed) for all of them;
    ``out_dir`` is then the root of the per-seed run folders ``out_dir/<seed>`` (each the folder
    ``learn(seed=s)`` writes) and a list of results (in the order of ``seeds``) is returned.
    Seeds that resume at different rounds are brought up one round at a time, the laggards
    first; seeds at the same round train together.  A member's RL depends on its ensemble (the
    actors' sampling noise is one stream, ``rl.sac_lagrangian``): round k of seed s in lockstep
    is not the round of ``learn(seed=s)``; ``round.json`` records the seeds it trained with.

    ``demos``: the demonstrations (a ``Demos``, e.g. ``Demos.from_arrays(...)``, or a ``.npz``
    path for ``Demos.from_npz``), checked against the task; default the shipped ones of a paper
    task (a task of your own has none: pass them).
    """
    spec = get_task(task)
    cfg = _config(config, budget, method, spec.name)
    demos = _demos_of(spec, demos)
    if cfg.learner_filter and not is_paper_task(spec.name):
        raise ValueError(f"learner_filter=True needs the scripted expert's returns, and task "
                         f"{spec.name!r} has no scripted expert; leave learner_filter False")
    if rounds is not None:
        cfg = replace(cfg, rounds=rounds)
    many = seeds is not None
    if many:
        seeds = [int(s) for s in seeds]
        if not seeds or len(set(seeds)) != len(seeds):
            raise ValueError(f"seeds must be distinct and at least one, got {seeds}")
    else:
        seeds = [int(seed)]
    games = []
    for s in seeds:
        out = None if out_dir is None else Path(out_dir) / str(s) if many else Path(out_dir)
        games.append(_Game(s, out))
        if out is not None:
            _claim(out, method, spec, budget, s, cfg, config, demos, resume)
    t_start = time.perf_counter()
    names = spec.feature_names
    bar = tqdm(total=(cfg.rounds + 1) * len(games), desc=f"ILCL {spec.name}",
               disable=not progress, unit="round")
    for g in games:
        if g.out is not None and resume:
            while g.k <= cfg.rounds and (loaded := _load_round(g.out, g.k, names,
                                                               cfg.learner_filter)):
                _finish(g, *loaded, names, bar, save=False)
            if g.k <= cfg.rounds:                          # the first missing round
                _recompute_after(g.out, g.k)
    while True:
        todo = [g for g in games if g.k <= cfg.rounds]
        if not todo:
            break
        k = min(g.k for g in todo)                         # the laggards first
        _play_round([g for g in todo if g.k == k], k, cfg, spec, demos, progress, bar)
    bar.close()
    wall = time.perf_counter() - t_start
    results = [_result(method, spec, g.seed, budget, cfg, g.rounds, wall) for g in games]
    return results if many else results[0]


def _demos_of(spec: TaskSpec, demos) -> Demos:
    """The demonstrations of a run: the shipped ones of a paper task by default, else ``demos``
    (a Demos or a .npz path) checked against the task."""
    if demos is None:
        if not is_paper_task(spec.name):
            raise ValueError(f"task {spec.name!r} has no shipped demonstrations: pass "
                             f"demos=Demos.from_arrays(states, actions, rewards) (or a .npz path)")
        return load_demos(spec.name)
    if isinstance(demos, (str, Path)):
        return Demos.from_npz(demos, task=spec)
    if not isinstance(demos, Demos):
        raise ValueError(f"demos must be a Demos or a .npz path, got {type(demos).__name__}")
    return check_demos(spec, demos)


def _claim(out: Path, method: str, spec: TaskSpec, budget: str, seed: int, cfg: ILCLConfig,
           config, demos, resume: bool) -> None:
    """Write (or, with ``resume``, check) the run folder's ``run.json``: the settings of the run,
    with the ``overrides`` dict when ``config`` is one (what ``--set`` gives)."""
    out.mkdir(parents=True, exist_ok=True)
    meta = {"method": method, "task": spec.name, "budget": budget, "seed": seed,
            "config": cfg.to_json(), "demos": demos.fingerprint()}
    if isinstance(config, Mapping) and config:
        meta["overrides"] = json.loads(json.dumps(config))
    if resume:
        advice = ("use {out_dir} for this run" if _finished_rounds(out)
                  else "drop {resume} to start it again, or use {out_dir}")
        adopt_new_defaults(out, meta, {"config": ILCLConfig().to_json()}, advice)
        _allow_more_rounds(out, meta)
        claim_run_folder(out, meta, advice)
    else:
        if _finished_rounds(out):
            raise RunFolderError(f"{out} already holds finished rounds",
                                 "add {resume} to continue them, or {out_dir} for a new run")
        (out / "run.json").write_text(json.dumps(meta, indent=2) + "\n")


def _finish(g: _Game, r: Round, samples, ref, names, bar, save: bool = True,
            lockstep: Sequence[int] = ()) -> None:
    """Round ``r`` of game ``g`` is done: into its history and learner set (and its folder)."""
    g.rounds.append(r)
    g.learner.append(samples)
    g.reference.append(ref)
    if save and g.out is not None:
        _save_round(g.out, r, samples, ref, names, lockstep)
    bar.update(1)
    bar.set_postfix(seed=g.seed, phi=pretty(r.formula, names)[:40],
                    VR=_fmt(r.metrics.vr, "%.0f%%"), REW=_fmt(r.metrics.rew, "%.2f"))


def _fmt(x, fmt: str) -> str:
    """``fmt % x``, "n/a" for None (no GT, no reference)."""
    return "n/a" if x is None else fmt % x


def _play_round(group: list[_Game], k: int, cfg: ILCLConfig, spec: TaskSpec, demos,
                progress: bool, bar) -> None:
    """Round ``k`` of every game of ``group`` (all at round k): mining per seed (Eq. 4), one
    Logic-CRL ensemble for all (Eq. 5), then each seed's learner samples, scores and Eq. (13)
    error, in the order of the group."""
    names = spec.feature_names
    phis, fits, mining_s, feasible, n_mined = [], [], [], [], []
    for g in group:
        t0 = time.perf_counter()
        if k == 0:                                     # pi_1: reward only
            phis.append(TRUE), fits.append(math.nan), mining_s.append(0.0)
            feasible.append(None), n_mined.append(None)
            continue
        states = mining_set(g.learner, g.reference, cfg.learner_filter, k)  # Eq. (4): Xi_{1:k}
        res = mine_round(cfg, spec, demos.states, states, g.seed, k,
                         [r.formula for r in g.rounds[1:]], progress)
        phi, fit = res.formula, float(res.fitness)
        if not np.all(np.atleast_1d(robustness(phi, demos.states)) > 0):
            raise RuntimeError(f"round {k} of seed {g.seed}: mining returned "
                               f"{to_text(phi, names)!r}, which violates a demonstration "
                               f"(fitness {fit})")
        phis.append(phi), fits.append(fit), mining_s.append(time.perf_counter() - t0)
        feasible.append([_Traj(*s) for s in g.learner]), n_mined.append(len(states))
    if k == 0:
        crl = replace(cfg.crl, lagrangian="none", total_steps=cfg.reward_only_steps,
                      progress=progress)
    else:
        crl = replace(cfg.crl, progress=progress)
    crl_seeds = [round_seed(g.seed, k) for g in group]
    t0 = time.perf_counter()
    policies = train(spec.make_id, phis, crl, demos=demos, feasible=PerMember(feasible),
                     seed=crl_seeds)
    train_s = (time.perf_counter() - t0) / len(group)
    for i, (g, policy, crl_seed) in enumerate(zip(group, policies, crl_seeds)):
        t0 = time.perf_counter()
        ro = policy.sample(cfg.n_learner, seed=crl_seed + 500, deterministic=False,
                           num_envs=LEARNER_ENVS)
        keep = ro.rho > 0                              # zero violations of the policy's phi
        samples = (ro.states[keep], ro.actions[keep], ro.rewards[keep])
        ref = _reference(spec, ro.states[:, 0], crl_seed + 500, cfg.learner_filter)
        ref = None if ref is None else ref[keep]
        above = None if ref is None else int(learner_mask(samples[2].sum(axis=1), ref).sum())
        r = Round(k=k, formula=phis[i], fitness=fits[i], policy=policy, metrics=score(
            policy, spec, n=cfg.n_eval, demos=demos), action_error=expert_action_error(
            policy, demos, cfg.select_samples, seed=crl_seed),
            n_learner_total=int(sum(len(s[0]) for s in g.learner) + len(samples[0])),
            seconds=mining_s[i] + train_s + time.perf_counter() - t0,
            mining_seconds=mining_s[i], n_mined=n_mined[i], n_above_expert=above)
        log.info("seed %d round %d: %s fitness %.3f VR %s REW %s error %.4f mined %s, "
                 "%s of %d above the expert (%.0fs)", g.seed, k, to_text(phis[i], names),
                 fits[i], _fmt(r.metrics.vr, "%.1f%%"), _fmt(r.metrics.rew, "%.3f"),
                 r.action_error, n_mined[i], above,
                 len(samples[0]), r.seconds)
        _finish(g, r, samples, ref, names, bar, lockstep=[x.seed for x in group])


def _reference(spec: TaskSpec, initial_states, seed: int, required: bool):
    """:func:`expert_returns` of a round's samples; without ``required`` (the filter off) a
    sampler whose episodes it cannot rebuild gives None (the count is then unknown), as does a
    task of your own (no scripted expert)."""
    if not is_paper_task(spec.name) and not required:
        return None
    try:
        return expert_returns(spec, initial_states, seed, LEARNER_ENVS)
    except ValueError:
        if required:
            raise
        log.warning("%s: the expert's returns of the learner samples (seed %d) cannot be "
                    "rebuilt; n_above_expert is not recorded", spec.name, seed, exc_info=True)
        return None


def mining_set(learner, reference, learner_filter: bool, k: int) -> np.ndarray:
    """The learner states (M, T+1, k) Eq. (6) counts in round ``k``: every trajectory of
    Xi_{1:k}, or with ``learner_filter`` those whose return is at least the expert's from the
    same initial state (:func:`learner_mask`).

    learner: one ``(states, actions, rewards)`` per earlier round; reference: the expert's
    return (N_i,) for each (None if unknown).  A ValueError if the filter leaves none.
    """
    if not learner_filter:
        return np.concatenate([s[0] for s in learner])
    if any(ref is None for ref in reference):
        raise ValueError(f"round {k}: learner_filter needs the expert's return from every "
                         f"learner trajectory's initial state, and an earlier round has none")
    masks = [learner_mask(s[2].sum(axis=1), ref) for s, ref in zip(learner, reference)]
    n_all = int(sum(len(m) for m in masks))
    if not any(m.any() for m in masks):
        gap = max((float(np.max(s[2].sum(axis=1) - ref)) for s, ref in zip(learner, reference)
                   if len(ref)), default=math.nan)
        raise ValueError(f"round {k}: learner_filter left no learner trajectory for Eq. (6): "
                         f"none of the {n_all} of Xi_1:{k} earns the expert's return from its "
                         f"initial state (best return minus the expert's: {gap:.4g}); set "
                         f"ILCLConfig.learner_filter=False to mine against all of them")
    return np.concatenate([s[0][m] for s, m in zip(learner, masks)])


def learn_delay(task: str | TaskSpec = "navigation-gt1", budget: str = "quick", seed: int = 0,
                config: ILCLConfig | Mapping | None = None, progress: bool = True, out_dir=None,
                resume: bool = False, rounds: int | None = None,
                seeds: Sequence[int] | None = None,
                demos: Demos | str | Path | None = None) -> ILCLResult | list[ILCLResult]:
    """ILCL-Delay: ILCL with the trajectory cost charged at the last step only (ablation); its
    presets are :data:`DELAY_PRESETS` (an ``ILCLConfig`` given is switched to the delay)."""
    if isinstance(config, ILCLConfig) and not config.crl.delay:
        config = replace(config, crl=replace(config.crl, delay=True),
                         transfer_crl=replace(config.transfer_crl, delay=True))
    return learn(task, budget, seed, config, progress, out_dir, resume, method="ilcl-delay",
                 rounds=rounds, seeds=seeds, demos=demos)


def _allow_more_rounds(out: Path, meta: dict) -> None:
    """Let a resumed run continue for a different N if that is all that changed: round k
    depends only on the rounds before it, so rounds 0..N_old of the longer game are the ones on
    disk.  Fewer rounds than are finished raise (nothing on disk is dropped)."""
    path = out / "run.json"
    if not path.exists():
        return
    held = read_json(path, "use {out_dir} for this run")
    n = meta["config"]["rounds"]
    if held.get("config", {}).get("rounds") == n or \
            {**held, "config": {**held.get("config", {}), "rounds": n}} != meta:
        return                                          # same N, or other changes: claim decides
    finished = _finished_rounds(out)
    if finished and finished[-1] > n:
        raise RunFolderError(f"{out} holds {len(finished)} finished rounds (up to {finished[-1]})",
                             f"{{rounds}}={n} would leave some out, pass {{rounds}} >= "
                             f"{finished[-1]}")
    path.write_text(json.dumps(meta, indent=2) + "\n")


@dataclass(frozen=True)
class _Traj:
    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray


def transfer_trainer(task: str | TaskSpec, formula: Formula, crl: CRLConfig):
    """``train_fresh(env_kwargs, seed) -> Policy``: a fresh Logic-CRL policy under ``formula`` in
    one environment of ``task`` (no demonstrations: they come from the train split)."""
    env_id = get_task(task).make_id

    def train_fresh(env_kwargs: dict, fresh_seed: int) -> Policy:
        return train(env_id, formula, crl, seed=fresh_seed, env_kwargs=env_kwargs)

    return train_fresh


def _result(method: str, spec: TaskSpec, seed: int, budget: str, cfg: ILCLConfig,
            rounds: list[Round], wall: float) -> ILCLResult:
    names = spec.feature_names
    selected = int(np.argmin([r.action_error for r in rounds]))        # Eq. (13)
    best = rounds[selected]
    history = [{"round": r.k, "formula": to_text(r.formula, names),
                "formula_unicode": pretty(r.formula, names), "fitness": r.fitness,
                "VR": r.metrics.vr, "REW": r.metrics.rew, "TR": r.metrics.tr, "n": r.metrics.n,
                "VR_own": r.metrics.vr_own, "action_error": r.action_error,
                "n_learner": r.n_learner_total,
                "n_mined": r.n_mined, "n_above_expert": r.n_above_expert,
                "seconds": r.seconds, "mining_seconds": r.mining_seconds} for r in rounds]
    result = ILCLResult(
        method=method, task=spec.name, seed=seed, budget=budget, policy=best.policy,
        constraint=to_text(best.formula, names), metrics={"train": best.metrics},
        history=history, wall_time=wall,
        train_fresh=transfer_trainer(spec, best.formula, cfg.transfer_crl), rounds=rounds,
        selected=selected, names=names, config=cfg,
        extra={"formula": to_text(best.formula, names),
               "formula_unicode": pretty(best.formula, names),
               "gt_formula": spec.gt_constraint, "selected_round": selected,
               "config": cfg.to_json()})
    if not spec.has_gt:                 # Table I's oracle reads GT: none without one
        result.extra["oracle"] = None
        return result
    oracle = oracle_selection(result)
    result.extra["oracle"] = {
        "label": ORACLE_LABEL, "round": oracle.round, "formula": oracle.formula,
        "formula_unicode": pretty(rounds[oracle.round].formula, names),
        "train": metrics_json(oracle.metrics)}
    return result


def transfer(result, task: str | TaskSpec | None = None, split: str = "test",
             progress: bool = True, out_dir=None, variants=None, n: int | None = None):
    """Fresh Logic-CRL policies under ``result``'s constraint in the test environments of
    ``task`` (default: the task it was learned on), scored against GT there.

    ``result``: an ``ILCLResult`` or a list of them (the seeds of a lockstep ``learn``, one
    task and one ``transfer_crl``); every (seed, test environment) pair is a member of a
    Logic-CRL ensemble of at most ``harness.TRANSFER_ENSEMBLE`` pairs (its seed's selected
    formula, that environment, seed ``seed + 1000 (v + 1)``), each ensemble kept before the
    next trains.  ``out_dir``: a folder (a list of folders, one per result) to keep and resume the
    pairs in; ``variants`` / ``n``: default the config's ``transfer_variants`` and
    ``n_transfer_eval``.  Returns (and stores as ``result.transfer_result``) ``{"per_env":
    {variant: Metrics}, "mean": Metrics}``, a list of them for a list of results.
    """
    many = not isinstance(result, ILCLResult)
    results = list(result) if many else [result]
    outs = list(out_dir) if isinstance(out_dir, (list, tuple)) else [out_dir] * len(results)
    if not results or len(outs) != len(results):
        raise ValueError(f"transfer: {len(results)} results and {len(outs)} out_dirs")
    if len({r.task for r in results}) != 1:
        raise ValueError(f"transfer: results of several tasks {sorted({r.task for r in results})}")
    spec = get_task(results[0].task)
    if task is not None and get_task(task).name != spec.name:
        raise ValueError(f"the result was learned on {spec.name!r}; transfer goes to the test "
                         f"environments of that task, got task={get_task(task).name!r}")
    cfgs = [r.config or ILCLConfig() for r in results]
    if any(c.transfer_crl != cfgs[0].transfer_crl or
           c.transfer_variants != cfgs[0].transfer_variants or
           c.n_transfer_eval != cfgs[0].n_transfer_eval for c in cfgs):
        raise ValueError("transfer: the results differ in transfer_crl, transfer_variants or "
                         "n_transfer_eval; transfer them one at a time")
    crl = replace(cfgs[0].transfer_crl, progress=progress)
    formulas = [r.formula for r in results]

    def train_members(members) -> list[Policy]:
        return train(spec.make_id, [formulas[i] for i, _, _ in members], crl,
                     seed=[s for _, _, s in members], env_kwargs=[kw for _, kw, _ in members])

    out = score_transfers(train_members, spec, [(r.seed, o) for r, o in zip(results, outs)],
                          split=split,
                          variants=cfgs[0].transfer_variants if variants is None else variants,
                          n=cfgs[0].n_transfer_eval if n is None else n)
    for r, tr in zip(results, out):
        r.transfer_result = tr
    return out if many else out[0]


def load_result(out_dir) -> ILCLResult:
    """Rebuild the ``ILCLResult`` of a finished run from its ``out_dir`` (all rounds on disk);
    a :class:`~ilcl_lite.harness.RunFolderError` if it is unfinished or a file is damaged."""
    out = Path(out_dir)
    path = out / "run.json"
    fix = "learn the run again in {out_dir}"
    meta = read_json(path, fix)
    try:
        cfg = _config_from_json(meta["config"])
        spec = get_task(meta["task"])
        method, seed, budget = meta["method"], meta["seed"], meta["budget"]
    except (KeyError, TypeError, ValueError) as e:
        raise RunFolderError.damaged(path, e, fix) from e
    rounds = []
    for k in range(cfg.rounds + 1):
        loaded = _load_round(out, k, spec.feature_names)
        if loaded is None:
            raise RunFolderError(f"{out} has only {k} of {cfg.rounds + 1} rounds",
                                 "continue the run with {resume} first")
        rounds.append(loaded[0])
    return _result(method, spec, seed, budget, cfg, rounds, float(sum(r.seconds for r in rounds)))


def _config_from_json(d: dict) -> ILCLConfig:
    d = dict(d)
    d["mining"] = replace(ILCLConfig().mining, **d["mining"])   # fields it lacks: as default
    d["crl"] = CRLConfig(**d["crl"])
    d["transfer_crl"] = CRLConfig(**d["transfer_crl"])
    d["dims"] = d["dims"] if isinstance(d["dims"], str) else tuple(d["dims"])
    return ILCLConfig(**d)
