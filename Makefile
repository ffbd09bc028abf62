# Two commands a new user needs (see README):
#   make run   - the main job: temporal phasing against PPO on PyFlags (a few minutes), the figure and a video
#   make test  - the whole test suite
# Both create .venv and install the project into it on first use.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run play test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $(STAMP)

RUN := runs/demo

run: $(STAMP)
	rm -rf $(RUN)
	$(BIN)/jaxphase reproduce pyflags-temporal --scale demo --out $(RUN)
	$(BIN)/jaxphase eval $(RUN)/temporal --episodes 16 --sample --video $(RUN)/phased-policy.mp4

play: $(STAMP)
	$(BIN)/jaxphase play --horizon 2000 --seed 0 --video runs/play.mp4

# -n 2: both cores (pytest-xdist). The persistent compilation cache lets the many tests (and their child
# processes) that compile the same small programs compile them once: 434 s -> 294 s on six test files. Every
# program is cached, not only those over JAX's default 1 s of compile: the whole suite 1,120 s -> 1,077 s
# (2026-12-25, docs/benchmarks.md; the second run also had the full_opt children, which cost about 20 s).
test: $(STAMP)
	JAX_COMPILATION_CACHE_DIR=$${JAX_COMPILATION_CACHE_DIR:-$(CURDIR)/.pytest_cache/jax-compilation} \
	JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=$${JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS:-0} \
	$(BIN)/python -m pytest -q -n 2 --dist loadscope --durations=30 --nbmake tests notebooks

bench: $(STAMP)
	$(BIN)/jaxphase bench env pyflags

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
