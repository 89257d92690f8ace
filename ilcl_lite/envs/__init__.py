"""Gymnasium tasks of the paper (section V-A): navigation and wiping (pymunk), peg-in-shallow-hole
(MuJoCo), scripted experts.

``import ilcl_lite`` registers the ids (:mod:`ilcl_lite.registration`)::

    ilcl_lite/Navigation-GT1-v0, ilcl_lite/Navigation-GT2-v0, ilcl_lite/Wiping-v0,
    ilcl_lite/PegInShallowHole-v0

each taking ``split="train" | "test"`` (and ``variant=`` for a fixed novel test environment).
"""

from .navigation import NavigationEnv
from .wiping import WipingEnv
from .peg import PegInShallowHoleEnv
from . import peg_expert
from .experts import make_expert, make_unconstrained, rollout, Trajectory
from ..registration import register_envs, make_task_env
from .product import ProductEnv, ProductVectorEnv

__all__ = ["NavigationEnv", "WipingEnv", "PegInShallowHoleEnv", "peg_expert", "make_expert",
           "make_unconstrained", "rollout", "Trajectory", "register_envs", "make_task_env",
           "ProductEnv", "ProductVectorEnv"]
