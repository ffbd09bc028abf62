"""The suite's compile flags (tests/conftest.py): fast-compile flags in this process, and a `full_opt` test run
in a child that compiles as users do."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import FAST_COMPILE_FLAGS, FULL_OPT, full_opt_env, plain_env


def test_the_suite_compiles_with_the_fast_flags_unless_told_not_to():
    flags = os.environ.get("XLA_FLAGS", "").split()
    assert all((f in flags) != FULL_OPT for f in FAST_COMPILE_FLAGS), flags


@pytest.mark.full_opt
def test_a_full_opt_test_runs_in_a_process_without_them():
    assert os.environ["JAXPHASE_TEST_FULL_OPT"] == "1"
    assert not set(FAST_COMPILE_FLAGS) & set(os.environ.get("XLA_FLAGS", "").split())


def test_the_child_environment_keeps_the_other_flags():
    env = full_opt_env({"XLA_FLAGS": " ".join(("--xla_cpu_x=1",) + FAST_COMPILE_FLAGS), "HOME": "/h",
                        "PYTEST_XDIST_WORKER": "gw0"})
    assert env == {"XLA_FLAGS": "--xla_cpu_x=1", "HOME": "/h", "JAXPHASE_TEST_FULL_OPT": "1"}
    assert "XLA_FLAGS" not in full_opt_env({"XLA_FLAGS": " ".join(FAST_COMPILE_FLAGS)})


def test_the_compile_report_names_each_test_with_its_compile_and_cpu_seconds_and_cache_loads(tmp_path):
    node = "tests/test_permutation.py::test_equals_jax_random_permutation[2]"
    env = {**plain_env(dict(os.environ)), "JAX_COMPILATION_CACHE_DIR": str(tmp_path / "cache"),
           "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}
    rows = []
    for run in ("first", "second"):  # the second run finds every program of the first in the cache
        done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", node],
                              cwd=Path(__file__).resolve().parents[1], capture_output=True, text=True, timeout=300,
                              env={**env, "JAXPHASE_TEST_COMPILE_REPORT": str(tmp_path / run)})
        assert done.returncode == 0, done.stdout[-2000:]
        rows.append((tmp_path / run / "main.tsv").read_text().splitlines()[0].split("\t"))
    wall, compile_s, name, own_cpu, children_cpu, compiled, loaded = rows[0]
    assert name == node and float(compile_s) > 0.0 and float(wall) > 0.0
    assert float(own_cpu) > 0.0 and float(children_cpu) == 0.0  # it starts no process
    assert int(compiled) > 0 and int(loaded) == 0
    assert (int(rows[1][5]), int(rows[1][6])) == (0, int(compiled))
