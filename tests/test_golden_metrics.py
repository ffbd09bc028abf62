"""Nothing the redesign of issue 39 touches changes a number: a few iterations of every method on every env
write the same metrics.csv, value for value in every count, step and return and to float rounding in every other
float, as the code before it did (tests/golden/metrics/, written from commit 08416fa by
tests/golden/write_metrics.py; wall_s left out). Today's runs are trained the same way: one fresh process with the
writer's XLA flags, the suite's fast-compile flags (a pytest worker holds other tests' flags, which change XLA's
floats in the last digits).

To float rounding, not bit for bit: at -O0 the code before and after the redesign round some floats apart
(measured on 2026-12-25, one x86_64 AVX-512 machine: 9 of the 14 runs, at most 3e-4 relative, on pg_loss; every
count and return equal). At full optimisation they had matched bit for bit on the CPU kind that wrote the
earlier fixtures, but a run took 152 s against 87 s (221 s of CPU against 96 s), and on another CPU kind
(AVX-512) the check was already this one: the same rows and columns, every count, step, return and score the
same, each other float within float32 rounding grown over a few iterations (measured across CPUs: at most 0.3%
relative, 2.2e-5 absolute on a loss near zero)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "golden"))

from conftest import FAST_COMPILE_FLAGS  # noqa: E402
from write_metrics import GOLDEN_XLA_FLAGS, OUT, RUNS, clean_env  # noqa: E402

COUNTS = {"iteration", "env_steps", "seed", "episodes", "episode_return", "episode_score", "episode_success"}
REL, ABS = 1e-2, 1e-4


def _close(column: str, got: str, want: str) -> bool:
    if got == want:
        return True
    if column in COUNTS:
        return False
    try:
        g, w = float(got), float(want)
    except ValueError:
        return False
    return abs(g - w) <= ABS + REL * max(abs(g), abs(w))


@pytest.fixture(scope="module")
def today(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("golden-today")
    done = subprocess.run([sys.executable, str(HERE / "golden" / "write_metrics.py"), "--out", str(out)],
                          env=clean_env(dict(os.environ)), cwd=HERE.parent, capture_output=True, text=True,
                          timeout=1200)
    assert done.returncode == 0, done.stderr[-2000:]
    return out


def test_every_golden_run_has_its_file():
    assert sorted(p.stem for p in OUT.glob("*.csv")) == sorted(RUNS)


@pytest.mark.parametrize("name", sorted(RUNS))
def test_metrics_csv_equals_the_one_written_before_the_redesign(name, today):
    want = (OUT / f"{name}.csv").read_text().splitlines()
    got = (today / f"{name}.csv").read_text().splitlines()
    assert got[0] == want[0], "the columns changed"
    columns = want[0].split(",")
    diff = [(i, c, g, w) for i, (grow, wrow) in enumerate(zip(got[1:], want[1:]), 1)
            for c, g, w in zip(columns, grow.split(","), wrow.split(",")) if not _close(c, g, w)]
    assert len(got) == len(want) and not diff, f"{len(diff)} values beyond float rounding; first: {diff[:1]}"


def test_golden_runs_compile_with_the_suites_fast_flags_and_nothing_inherited():
    assert GOLDEN_XLA_FLAGS.split() == list(FAST_COMPILE_FLAGS)
    env = clean_env({"XLA_FLAGS": "--xla_cpu_x=1", "JAXPHASE_CPU_DEVICES": "2", "HOME": "/h"})
    assert env == {"XLA_FLAGS": GOLDEN_XLA_FLAGS, "HOME": "/h"}


def test_the_check_passes_rounding_and_fails_real_changes():
    """The tolerance: last-digit gaps pass; a changed count or return, a float off by a few percent, or a value
    that became text fail."""
    assert _close("loss", "0.05305812507867813", "0.05305813252925873")
    assert _close("pg_loss", "0.00012280046939849854", "0.0001452118158340454")  # near zero: the absolute term
    assert not _close("loss", "0.29", "0.30")
    assert not _close("episodes", "3.0", "3.0000001") and not _close("episode_return", "-0.5", "-0.4999999")
    assert not _close("loss", "nan", "0.1") and not _close("loss", "", "0.1")
