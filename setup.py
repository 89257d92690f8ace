"""Build hook: wheels carry the demonstrations ``data/<task>/*.npz`` of the repository root as
``ilcl_lite/data/shipped/<task>/*.npz``, where ``ilcl_lite.data.data_dir()`` finds them when no
checkout is around, and the cached paper-budget runs ``ilcl_lite/data/cached/**`` (every file,
``ilcl_lite.course.cached_run``).  Everything else is configured in pyproject.toml."""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithDemos(build_py):
    """``build_py`` whose package data also maps ``data/<task>/*.npz`` into the package."""

    def _get_data_files(self):
        # setuptools' (package, src_dir, build_dir, filenames) tuples, copied by build_package_data
        # and listed by get_outputs / get_output_mapping (editable installs) alike.
        names = sorted(p.relative_to("data").as_posix() for p in Path("data").glob("*/*.npz"))
        if not names:
            raise FileNotFoundError("no data/<task>/*.npz next to setup.py: the wheel would ship "
                                    "no demonstrations (python -m ilcl_lite.data.make_demos)")
        build_dir = str(Path(self.build_lib, "ilcl_lite", "data", "shipped"))
        package = Path("ilcl_lite", "data")
        cached = sorted(p.relative_to(package).as_posix()
                        for p in (package / "cached").rglob("*") if p.is_file()
                        and not any(x.startswith(".") or x == "__pycache__" for x in p.parts))
        return [*super()._get_data_files(), ("ilcl_lite.data", "data", build_dir, names),
                ("ilcl_lite.data", str(package), str(Path(self.build_lib, package)), cached)]


setup(cmdclass={"build_py": BuildPyWithDemos})
