# ilcl_lite build / run targets.  `make help` lists them.
#
# The virtual environment .venv/ is built from environment.lock (every package pinned) and gets the
# package itself as an editable install.  It is rebuilt in place whenever environment.lock or
# pyproject.toml is newer than the stamp .venv/.installed; `make clean` starts from scratch.
#
# Jupyter kernel: the venv build registers a kernel named `ilcl_lite` inside the venv
# (`ipykernel install --sys-prefix`, so nothing is written to $HOME).  `make demo`/`make notebook`
# run papermill with that kernel; tests/test_notebooks.py uses the same kernel name.
#
# Notebooks: notebooks/NAME.py is a jupytext py:percent file.  `make notebook NB=NAME` converts it
# to ipynb (jupytext, into a temporary dir) and executes it with papermill at its default
# parameters, with the repository root as working directory, into runs/notebooks/NAME.ipynb.
# Figures use ipykernel's inline backend there; MPLBACKEND=Agg is set for `test` and `bench` only
# (tests/test_notebooks.py removes it again for the notebook kernels).

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:

# Python 3.11 (pyproject requires >=3.11,<3.12); plain python3 only if python3.11 is absent.
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
VPY    := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
KERNEL := ilcl_lite
LOCK   := environment.lock
TORCH  := torch==2.13.0
NB     ?= 00_quickstart
NB_ARGS ?=
RUNS   := runs

.PHONY: help venv .venv lint test test-diagnostics demo notebook student html lab bench lock clean

help:
	@echo "make demo               run notebooks/00_quickstart.py (quick budget, live, beside the cached paper run) into $(RUNS)/notebooks/"
	@echo "make test               run the test suite (notebooks included, quick parameters; 2 workers)"
	@echo "make lint               ruff check (configured in pyproject.toml); CI runs it before the tests"
	@echo "make test-diagnostics   run the tests of benchmarks/diagnostics/ (not in make test)"
	@echo "make notebook NB=NAME   run notebooks/NAME.py at its default parameters (NB_ARGS='-p quick True')"
	@echo "make student            copies of the notebooks without solution cells -> $(RUNS)/student/ (.py, .ipynb)"
	@echo "make html               execute the notebooks (quick; FULL=1: full parameters) -> $(RUNS)/html/*.html"
	@echo "make lab                JupyterLab on notebooks/ (.py files open as notebooks)"
	@echo "make bench              run the benchmarks/*.py in dependency order (benchmarks/ORDER)"
	@echo "make lock               regenerate $(LOCK) from pyproject.toml"
	@echo "make venv               build $(VENV) from $(LOCK)"
	@echo "make clean              remove $(VENV) and $(RUNS)/"

venv .venv: $(STAMP)

$(STAMP): $(LOCK) pyproject.toml
	@test -n "$(PYTHON)" || { echo "error: neither python3.11 nor python3 found" >&2; exit 1; }
	@if [ ! -x $(VPY) ]; then echo "creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV); fi
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -r $(LOCK)
	$(VPY) -m pip install --quiet --no-deps -e .
	$(VPY) -m ipykernel install --sys-prefix --name $(KERNEL) --display-name "Python 3 ($(KERNEL))"
	@# JupyterLab: double click opens jupytext .py files as notebooks (venv-local lab config).
	$(VENV)/bin/jupytext-config --settings-file $(VENV)/etc/jupyter/labconfig/default_setting_overrides.json \
	    set-default-viewer python
	$(VPY) -m pip check
	@touch $@

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# pytest exits 5 when it collected no tests; like any non-zero code, that fails the target.
# Two pytest-xdist workers (TEST_WORKERS=0: one process); tests/conftest.py groups the tests that
# share the quick ILCL run folder onto one worker (--dist loadgroup).
TEST_WORKERS ?= 2
test: $(STAMP)
	@MPLBACKEND=Agg $(VPY) -m pytest -q -n $(TEST_WORKERS) --dist loadgroup --durations=20 tests || { rc=$$?; \
	    if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests" >&2; fi; exit $$rc; }

# The tests marked `diagnostics` (of benchmarks/diagnostics/), which `make test` deselects.
test-diagnostics: $(STAMP)
	@MPLBACKEND=Agg $(VPY) -m pytest -q -m diagnostics tests || { rc=$$?; \
	    if [ $$rc -eq 5 ]; then echo "error: pytest collected no tests" >&2; fi; exit $$rc; }

# The quickstart at the quick budget: ILCL on Navigation-GT1 in a few minutes on 2 cores, live,
# beside the cached paper-budget run shipped in ilcl_lite/data/cached/ (each labelled for what it
# is; the notebook says so when none is shipped). No inline rerun viewer in a papermill run.
demo: NB = 00_quickstart
demo: NB_ARGS = -p quick True -p cached True
demo: export ILCL_LITE_VIEWER = 0
demo: notebook

# An executed notebook has no one to look at an inline rerun viewer: course.show_recording draws
# its static figure and prints the `rerun FILE.rrd` command instead (ILCL_LITE_VIEWER=0).
notebook: export ILCL_LITE_VIEWER = 0
notebook: $(STAMP)
	@test -f notebooks/$(NB).py || { echo "error: notebooks/$(NB).py does not exist" >&2; exit 1; }
	@mkdir -p $(RUNS)/notebooks
	@src=$$(mktemp -d); trap 'rm -rf "$$src"' EXIT; set -x; \
	$(VENV)/bin/jupytext --quiet --to ipynb --set-kernel $(KERNEL) --output "$$src/$(NB).ipynb" notebooks/$(NB).py; \
	$(VENV)/bin/papermill --kernel $(KERNEL) --cwd "$(CURDIR)" $(NB_ARGS) "$$src/$(NB).ipynb" $(RUNS)/notebooks/$(NB).ipynb
	@echo "wrote $(RUNS)/notebooks/$(NB).ipynb"

# The course (COURSE.md): `student` writes each notebook without its `solution` cells (each replaced
# by an empty `answer` cell) as jupytext .py and .ipynb; `html` executes every notebook like
# `make notebook` (quick parameters unless FULL=1) into runs/html/NAME.ipynb and converts it with
# nbconvert to runs/html/NAME.html, so an instructor can browse the executed pages without running
# anything (papermill records each cell's run time in the .ipynb).  NBS selects notebooks.
NBS ?= $(basename $(notdir $(wildcard notebooks/*.py)))
FULL ?=
student: $(STAMP)
	$(VPY) -m ilcl_lite.course student --out $(RUNS)/student $(addprefix notebooks/,$(addsuffix .py,$(NBS)))

html: export ILCL_LITE_VIEWER = 0
html: $(STAMP)
	@mkdir -p $(RUNS)/html
	@src=$$(mktemp -d); trap 'rm -rf "$$src"' EXIT; \
	for nb in $(NBS); do \
	    test -f notebooks/$$nb.py || { echo "error: notebooks/$$nb.py does not exist" >&2; exit 1; }; \
	    echo "== $$nb ($(if $(FULL),full,quick) parameters)"; \
	    $(VENV)/bin/jupytext --quiet --to ipynb --set-kernel $(KERNEL) --output "$$src/$$nb.ipynb" notebooks/$$nb.py; \
	    $(VENV)/bin/papermill --kernel $(KERNEL) --cwd "$(CURDIR)" $(if $(FULL),,-p quick True) \
	        --no-progress-bar "$$src/$$nb.ipynb" $(RUNS)/html/$$nb.ipynb; \
	    $(VENV)/bin/jupyter-nbconvert --to html --log-level WARN --output-dir $(RUNS)/html \
	        --output $$nb $(RUNS)/html/$$nb.ipynb; \
	done
	@echo "wrote $(RUNS)/html/ ($(words $(NBS)) pages)"

# Root dir = repository root (so jupytext.toml and runs/ are in reach); the browser opens notebooks/.
# Extra options pass through, e.g. make lab LAB_ARGS="--no-browser --port 8899".  As root (a
# container) JupyterLab refuses to start without --allow-root, so it is added for root only.
LAB_ARGS ?=
lab: $(STAMP)
	$(VENV)/bin/jupyter lab --ServerApp.root_dir="$(CURDIR)" --LabApp.default_url=/lab/tree/notebooks \
	    $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS)

# benchmarks/ORDER: the lasting benchmarks, each after the scripts whose output it reads
# (tests/test_bench_order.py checks it).  Helper modules (benchmarks/_*.py) are imported by the
# scripts, not run; the one-off benchmarks/diagnostics/ are run by hand.
BENCHES := $(addprefix benchmarks/,$(shell sed 's/\#.*//' benchmarks/ORDER))
bench: $(STAMP)
	@for b in $(BENCHES); do echo "== $$b"; MPLBACKEND=Agg $(VPY) $$b; done

# A clean temporary venv, pip's own resolver: torch first (so the pinned CPU build is what gets
# resolved), then the package with its [test,bench,cluster] extras; freeze everything but ilcl_lite itself.
# The current lock constrains the resolution, so a new requirement adds its packages and leaves
# every other pin as it is; `make lock UPGRADE=1` resolves everything afresh (newest versions).
# pip freeze reports the local CPU build as torch==2.13.0+cpu; the lock says torch==2.13.0, which
# selects that build where pip can find it and is installable from PyPI anywhere else.
lock:
	@test -n "$(PYTHON)" || { echo "error: neither python3.11 nor python3 found" >&2; exit 1; }
	@tmp=$$(mktemp -d); trap 'rm -rf "$$tmp"' EXIT; \
	set -x; \
	$(PYTHON) -m venv "$$tmp/venv"; \
	"$$tmp/venv/bin/python" -m pip install --quiet --upgrade pip; \
	"$$tmp/venv/bin/python" -m pip install --quiet "$(TORCH)"; \
	"$$tmp/venv/bin/python" -m pip install --quiet $(if $(UPGRADE),,-c $(LOCK)) '.[test,bench,cluster]'; \
	{ echo "# environment.lock -- every package of ilcl_lite's environment, pinned (name==version)."; \
	  echo "# Generated by 'make lock' from pyproject.toml: a clean $$("$$tmp/venv/bin/python" -V) venv,"; \
	  echo "# pip install $(TORCH); pip install '.[test,bench,cluster]'; pip freeze --exclude-editable (minus ilcl_lite)."; \
	  echo "# torch's local tag (+cpu) is dropped. Do not edit by hand; rerun 'make lock'."; \
	  "$$tmp/venv/bin/python" -m pip freeze --exclude-editable --exclude ilcl_lite \
	    | sed -E 's/^(torch==[^+]+)\+cpu$$/\1/'; \
	} > "$$tmp/lock"; \
	set +x; \
	if grep -qi '^nvidia-' "$$tmp/lock"; then echo "error: CUDA (nvidia-*) packages in the lock:" >&2; \
	    grep -i '^nvidia-' "$$tmp/lock" >&2; exit 1; fi; \
	if grep -vE '^#|^[A-Za-z0-9._-]+==[^ ]+$$' "$$tmp/lock"; then \
	    echo "error: the lines above are not name==version" >&2; exit 1; fi; \
	mv "$$tmp/lock" $(LOCK); \
	rm -rf build; \
	echo "wrote $(LOCK): $$(grep -vc '^#' $(LOCK)) packages; $$(grep '^torch==' $(LOCK))"

clean:
	rm -rf $(VENV) $(RUNS)
