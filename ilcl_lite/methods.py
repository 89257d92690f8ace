"""The registry of methods the harness and the CLI run: ILCL, its Delay ablation, the baselines.

Every entry names a ``learn(task, budget="quick", seed=0, config=None, progress=True) ->
ilcl_lite.harness.MethodResult`` (``task``: a name or a ``TaskSpec``); modules are imported only
when a method is used.
"""

from __future__ import annotations

import importlib
from typing import Callable

__all__ = ["METHODS", "get_learn"]

METHODS: dict[str, str] = {
    "ilcl": "ilcl_lite.ilcl:learn",
    "ilcl-delay": "ilcl_lite.ilcl:learn_delay",
    "icrl": "ilcl_lite.baselines.icrl:learn",
    "mticl": "ilcl_lite.baselines.mticl:learn",
    "tcl": "ilcl_lite.baselines.tcl:learn",
    "option-gail": "ilcl_lite.baselines.option_gail:learn",
    "hier-airl": "ilcl_lite.baselines.hier_airl:learn",
}
"""Method name (``--method``) -> ``module:function``."""


def get_learn(method: str) -> Callable:
    """The ``learn`` function of a method name."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    module, name = METHODS[method].split(":")
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name and e.name.startswith("ilcl_lite"):
            raise NotImplementedError(f"method {method!r} ({module}) is not available in this "
                                      f"version of ilcl_lite") from e
        raise
    return getattr(mod, name)
