"""Logic-CRL (paper IV-C): SAC-Lagrangian on the product MDP with constraint redistribution.

- ``costs``: Eq. (10) dense trajectory cost, Eq. (11) redistribution, the threshold d of IV-C;
- ``buffer``: replay of whole trajectories in the product space, relabelled per formula;
- ``lagrange``: multiplier updates (dual gradient ascent, PID Lagrangian);
- ``rollout``: the vector env, episode runner, action scaling of every agent;
- ``sac_lagrangian``: the agent, ``train``, ``Policy`` (sample, save, load);
- ``ppo``: the PPO / PPO-Lagrangian core of the Markovian baselines (``train_ppo``);
- ``options``: one-step option policies, Viterbi / forward-backward option inference;
- ``option_ppo``: option-PPO of the hierarchical baselines (both imported from their modules).
"""

from .buffer import TrajectoryBuffer
from .episodes import Episodes
from .costs import cost_threshold, dense_cost, step_costs, violation
from .lagrange import GradientLagrange, PIDLagrange, make_lagrange
from .ppo import PPOConfig, PPOPolicy, Trajectories, compute_gae
from .ppo import train as train_ppo
from .rollout import make_vector_env
from .sac_lagrangian import (Actor, CRLConfig, Critics, PerMember, Policy, Rollouts,
                             sample_trajectories, train)

__all__ = ["Episodes", "CRLConfig", "train", "PerMember", "Policy", "Rollouts",
           "sample_trajectories", "Actor", "Critics", "TrajectoryBuffer", "dense_cost",
           "step_costs", "cost_threshold", "violation",
           "GradientLagrange", "PIDLagrange", "make_lagrange", "make_vector_env",
           "PPOConfig", "PPOPolicy", "Trajectories", "compute_gae", "train_ppo"]
