"""ilcl_lite: Inverse Logic-Constraint Learning (ILCL, RA-L 2025).

Importing the package registers the gymnasium ids of the tasks (:mod:`ilcl_lite.registration`);
that imports gymnasium only, the simulators and torch load when an env is made.
"""

from .registration import register_envs as _register_envs

_register_envs()
