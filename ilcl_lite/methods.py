"""The registry of methods the harness and the CLI run: ILCL, its Delay ablation, the baselines.

Every entry names a ``learn(task, budget="quick", seed=0, config=None, progress=True) ->
ilcl_lite.harness.MethodResult`` (``task``: a name or a ``TaskSpec``) and the method's config
dataclass with its budget presets (:data:`CONFIGS`; ``configs.make_config`` builds one, the
``config`` a ``learn`` takes is a dict of overrides of it); modules are imported only when a
method is used.
"""

from __future__ import annotations

import importlib
from typing import Callable

__all__ = ["METHODS", "CONFIGS", "LOCKSTEP", "get_learn", "get_config"]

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

CONFIGS: dict[str, str] = {
    "ilcl": "ilcl_lite.ilcl:ILCLConfig:PRESETS",
    "ilcl-delay": "ilcl_lite.ilcl:ILCLConfig:DELAY_PRESETS",
    "icrl": "ilcl_lite.baselines.icrl:ICRLConfig:PRESETS",
    "mticl": "ilcl_lite.baselines.mticl:MTICLConfig:PRESETS",
    "tcl": "ilcl_lite.baselines.tcl:TCLConfig:PRESETS",
    "option-gail": "ilcl_lite.baselines.option_gail:OptionGAILConfig:PRESETS",
    "hier-airl": "ilcl_lite.baselines.hier_airl:HierAIRLConfig:PRESETS",
}
"""Method name -> ``module:ConfigClass:PRESETS``, the config ``learn`` builds with
``configs.make_config(ConfigClass, config, budget, PRESETS)``."""

LOCKSTEP = ("ilcl", "ilcl-delay")
"""The methods whose ``learn`` takes ``seeds=[...]`` (the games of the seeds in lockstep)."""


def get_learn(method: str) -> Callable:
    """The ``learn`` function of a method name."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(METHODS)}")
    module, name = METHODS[method].split(":")
    return getattr(_module(method, module), name)


def get_config(method: str) -> tuple[type, dict]:
    """``(config dataclass, PRESETS)`` of a method name."""
    if method not in CONFIGS:
        raise ValueError(f"unknown method {method!r}; known: {', '.join(CONFIGS)}")
    module, cls, presets = CONFIGS[method].split(":")
    mod = _module(method, module)
    return getattr(mod, cls), getattr(mod, presets)


def _module(method: str, module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name and e.name.startswith("ilcl_lite"):
            raise NotImplementedError(f"method {method!r} ({module}) is not available in this "
                                      f"version of ilcl_lite") from e
        raise
