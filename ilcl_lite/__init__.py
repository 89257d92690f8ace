"""ilcl_lite: Inverse Logic-Constraint Learning (ILCL, RA-L 2025).

Importing the package registers the gymnasium ids of the tasks (:mod:`ilcl_lite.registration`);
that imports gymnasium only, the simulators and torch load when an env is made.
``register_task(TaskSpec(...))`` adds a task of your own (README, "ILCL on your own task").
"""

from .registration import register_envs as _register_envs
from .registration import register_task, unregister_task
from .task_specs import TaskSpec

__all__ = ["register_task", "unregister_task", "TaskSpec"]

_register_envs()
