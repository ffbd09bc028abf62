"""The suite's compile flags (tests/conftest.py): fast-compile flags in this process, and a `full_opt` test run
in a child that compiles as users do."""

from __future__ import annotations

import os

import pytest

from conftest import FAST_COMPILE_FLAGS, FULL_OPT, full_opt_env


def test_the_suite_compiles_with_the_fast_flags_unless_told_not_to():
    flags = os.environ.get("XLA_FLAGS", "").split()
    assert all((f in flags) != FULL_OPT for f in FAST_COMPILE_FLAGS), flags


@pytest.mark.full_opt
def test_a_full_opt_test_runs_in_a_process_without_them():
    assert os.environ["JAXPHASE_TEST_FULL_OPT"] == "1"
    assert not set(FAST_COMPILE_FLAGS) & set(os.environ.get("XLA_FLAGS", "").split())


def test_the_child_environment_keeps_the_other_flags():
    env = full_opt_env({"XLA_FLAGS": " ".join(("--xla_cpu_x=1",) + FAST_COMPILE_FLAGS), "HOME": "/h"})
    assert env == {"XLA_FLAGS": "--xla_cpu_x=1", "HOME": "/h", "JAXPHASE_TEST_FULL_OPT": "1"}
    assert "XLA_FLAGS" not in full_opt_env({"XLA_FLAGS": " ".join(FAST_COMPILE_FLAGS)})
