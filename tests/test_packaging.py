"""Packaging: the gymnasium ids register on ``import ilcl_lite`` (cheaply), the wheel and sdist
carry the demonstrations and the cached paper-budget runs (``ilcl_lite/data/cached/``), an
installed wheel loads the demonstrations, damaged demo files raise clearly."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

import pytest

from ilcl_lite.data import data_dir, load_demos, load_unconstrained
from ilcl_lite.task_specs import get_task

REPO = Path(__file__).resolve().parents[1]
TASKS = ("navigation-gt1", "navigation-gt2", "wiping", "peg")
IDS = {t: get_task(t).env_id for t in TASKS}
FILES = ("demos.npz", "unconstrained.npz")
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


def test_data_dir_is_the_checkout_or_the_environment_variable(monkeypatch, tmp_path):
    monkeypatch.delenv("ILCL_LITE_DATA", raising=False)
    assert data_dir() == REPO / "data"
    monkeypatch.setenv("ILCL_LITE_DATA", str(tmp_path))
    assert data_dir() == tmp_path


@pytest.mark.parametrize("loader,name", [(load_demos, "demos.npz"),
                                         (load_unconstrained, "unconstrained.npz")])
@pytest.mark.parametrize("damage", ["empty", "truncated", "flipped byte", "not a zip"])
def test_damaged_file_names_file_and_regeneration(loader, name, damage, tmp_path):
    good = (REPO / "data" / "navigation-gt1" / name).read_bytes()
    bad = {"empty": b"", "truncated": good[:len(good) // 2],
           "flipped byte": good[:len(good) // 2] + bytes([good[len(good) // 2] ^ 0xFF])
           + good[len(good) // 2 + 1:],
           "not a zip": b"not an npz file\n" * 8}[damage]
    path = tmp_path / name
    path.write_bytes(bad)
    with pytest.raises(ValueError) as info:
        loader("navigation-gt1", path=path)
    msg = str(info.value)
    assert str(path) in msg
    assert "python -m ilcl_lite.data.make_demos --task navigation-gt1" in msg


def _run(cmd: list, cwd: Path) -> None:
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                         env=_env(), timeout=180)
    assert res.returncode == 0, res.stdout + res.stderr


def _pip_wheel(source: Path, dist: Path) -> Path:
    """The wheel pip builds of ``source`` (a tree, as for a git URL, or an sdist)."""
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
          "-q", "-w", dist, source], cwd=dist.parent)
    (wheel,) = dist.glob("*.whl")
    return wheel


def _shipped(wheel: Path, prefix: str = "ilcl_lite/data/shipped/") -> dict[str, bytes]:
    """The files under ``prefix`` in a wheel (default: the demos): name -> bytes."""
    with zipfile.ZipFile(wheel) as zf:
        return {n: zf.read(n) for n in zf.namelist() if n.startswith(prefix)}


CACHED = "ilcl_lite/data/cached/"


def _cached_files() -> dict[str, bytes]:
    """The cached-run files of the checkout: wheel name -> bytes (at least the README)."""
    root = REPO / CACHED
    return {(CACHED + p.relative_to(root).as_posix()): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file() and "__pycache__" not in p.parts}


def _fresh_venv(root: Path) -> Path:
    """A venv without pip whose ``sys.path`` ends with the site-packages of the interpreter
    running the tests (the dependencies) without running that folder's ``.pth`` files (so the
    editable install of the checkout is not active there)."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root)], check=True,
                   timeout=120)
    python = root / "bin" / "python"
    site = Path(_python("import json, sysconfig; "
                        "print(json.dumps(sysconfig.get_path('purelib')))", python=python))
    deps = dict.fromkeys([sysconfig.get_path("purelib"), sysconfig.get_path("platlib")])
    (site / "zz_ilcl_lite_test_deps.pth").write_text("".join(p + "\n" for p in deps))
    return python


def test_wheel_and_sdist_carry_the_demos_and_the_installed_wheel_loads_them(tmp_path):
    """Build from a copy of the work tree (the build writes build/ and *.egg-info), install the
    wheel into a fresh venv, load every task's rollouts there from outside the repository."""
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "runs", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
        ".hypothesis", ".ipynb_checkpoints"))
    (tmp_path / "dist").mkdir()
    wheel = _pip_wheel(src, tmp_path / "dist")
    expected = {f"ilcl_lite/data/shipped/{t}/{f}": (REPO / "data" / t / f).read_bytes()
                for t in TASKS for f in FILES}
    assert _shipped(wheel) == expected
    cached = _cached_files()
    assert CACHED + "README.md" in cached
    assert _shipped(wheel, CACHED) == cached

    (tmp_path / "sdist").mkdir()
    _run([sys.executable, "-c", "import sys; from setuptools import build_meta as b; "
          "b.build_sdist(sys.argv[1])", tmp_path / "sdist"], cwd=src)
    (sdist,) = (tmp_path / "sdist").glob("*.tar.gz")
    with tarfile.open(sdist) as tf:
        members = {m.name.partition("/")[2] for m in tf.getmembers()}
    assert {f"data/{t}/{f}" for t in TASKS for f in FILES} | {"setup.py", "MANIFEST.in"} <= members
    assert set(cached) <= members
    from_sdist = _pip_wheel(sdist, tmp_path / "sdist")
    assert _shipped(from_sdist) == expected and _shipped(from_sdist, CACHED) == cached

    venv = tmp_path / "venv"
    python = _fresh_venv(venv)
    _run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps",
          "--no-index", wheel], cwd=tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = _python(
        "import json, ilcl_lite\n"
        "from ilcl_lite.data import data_dir, load_demos, load_unconstrained\n"
        f"fp = {{t: [load_demos(t).fingerprint(), load_unconstrained(t).fingerprint()] "
        f"for t in {TASKS!r}}}\n"
        "print(json.dumps({'file': ilcl_lite.__file__, 'data_dir': str(data_dir()), 'fp': fp}))",
        python=python, cwd=elsewhere, timeout=300)
    assert Path(out["file"]).resolve().is_relative_to(venv.resolve())
    assert Path(out["data_dir"]).resolve().is_relative_to(venv.resolve())
    assert Path(out["data_dir"]).parts[-3:] == ("ilcl_lite", "data", "shipped")
    assert out["fp"] == {t: [load_demos(t, path=REPO / "data" / t / "demos.npz").fingerprint(),
                             load_unconstrained(t, path=REPO / "data" / t / "unconstrained.npz")
                             .fingerprint()] for t in TASKS}
