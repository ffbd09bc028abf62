"""Nothing the redesign of issue 39 touches changes a number: a few iterations of every method on every env
write the same metrics.csv, value for value, as the code before it did (tests/golden/metrics/, written from
commit 08416fa by tests/golden/write_metrics.py; wall_s left out). Today's runs are trained the same way: one
fresh process with no inherited XLA flags (a pytest worker holds other tests' flags, which change XLA's floats
in the last digits)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "golden"))

from write_metrics import OUT, RUNS, clean_env  # noqa: E402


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
    diff = [(i, g, w) for i, (g, w) in enumerate(zip(got, want)) if g != w]
    assert len(got) == len(want) and not diff, f"{len(diff)} rows differ; first: {diff[:1]}"
