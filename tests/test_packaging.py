"""Packaging: the gymnasium ids register on ``import ilcl_lite``, cheaply."""

import json
import os
import subprocess
import sys

from ilcl_lite.task_specs import get_task

TASKS = ("navigation-gt1", "navigation-gt2", "wiping", "peg")
IDS = {t: get_task(t).env_id for t in TASKS}
HEAVY = ("torch", "pymunk", "mujoco")


def _env(**extra) -> dict:
    """The environment for a child interpreter: no ``$ILCL_LITE_DATA`` and no ``$PYTHONPATH``."""
    env = {k: v for k, v in os.environ.items() if k not in ("ILCL_LITE_DATA", "PYTHONPATH")}
    return {**env, **extra}


def _python(code: str, python=sys.executable, cwd=None, timeout=120) -> dict:
    """Run ``code`` in a fresh interpreter; it prints one JSON object, returned parsed."""
    res = subprocess.run([str(python), "-c", code], capture_output=True, text=True, cwd=cwd,
                         env=_env(), timeout=timeout)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_import_ilcl_lite_registers_ids_without_heavy_modules():
    out = _python(
        "import json, sys, gymnasium\n"
        f"before = [i for i in {list(IDS.values())!r} if i in gymnasium.registry]\n"
        "import ilcl_lite\n"
        f"after = [i for i in {list(IDS.values())!r} if i in gymnasium.registry]\n"
        f"heavy = [m for m in {HEAVY!r} if m in sys.modules]\n"
        "print(json.dumps({'before': before, 'after': after, 'heavy': heavy}))")
    assert out == {"before": [], "after": list(IDS.values()), "heavy": []}


def test_registration_table_names_every_task():
    from ilcl_lite.registration import ENV_ENTRY_POINTS

    assert sorted(ENV_ENTRY_POINTS) == sorted(IDS.values())


def test_gymnasium_make_without_importing_ilcl_lite():
    """Gymnasium 1.x loads no plugins: ``"ilcl_lite:<id>"`` imports the package, which registers."""
    out = _python(
        "import json, gymnasium\n"
        "tasks = {}\n"
        f"for task, env_id in {IDS!r}.items():\n"
        "    env = gymnasium.make('ilcl_lite:' + env_id)\n"
        "    obs, _ = env.reset(seed=0)\n"
        "    tasks[task] = [env.spec.id, env.unwrapped.task, list(obs.shape)]\n"
        "    env.close()\n"
        "print(json.dumps(tasks))", timeout=180)
    assert {t: v[:2] for t, v in out.items()} == {t: [IDS[t], t] for t in TASKS}
    assert all(v[2] == [get_task(t).state_dim] for t, v in out.items())
