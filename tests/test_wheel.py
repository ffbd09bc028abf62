"""The wheel works outside the repository (issue 40).

The wheel is built from a copy of the working tree's files (what a clean clone has: tracked and untracked files
that git does not ignore, so no stale build/ or egg-info joins it), installed with --no-deps into a fresh venv
that takes its dependencies from this interpreter's site-packages through a .pth file (nothing is downloaded),
and from a directory outside the repository it trains a preset shipped in the wheel.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # about 10 s to build and install, then a training process (compiles: 30-60 s)

ROOT = Path(__file__).resolve().parents[1]
# the smallest PyFlags run: 2 iterations of 4 envs x 16 steps, one seed, a 16-unit network
TINY = ["env.horizon=32", "ppo.total_steps=128", "ppo.num_envs=4", "ppo.unroll_length=16", "ppo.num_minibatches=2",
        "ppo.update_epochs=1", "network.hidden=[16, 16]", "run.seeds=1", "run.chunk_iterations=1",
        "run.eval_episodes=1"]


def _copy_source_tree(dest: Path) -> Path:
    """The files a clean clone of the working tree would have, copied to `dest`."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        source = ROOT / name
        if source.is_file():  # a tracked file deleted in the working tree is left out, as a commit would
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)
    return dest


def _env() -> dict[str, str]:
    """This process's environment without what would put the repository or another venv on the path."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}


@pytest.fixture(scope="module")
def venv(tmp_path_factory) -> Path:
    """A fresh venv with the wheel installed; its dependencies are this interpreter's."""
    tmp = tmp_path_factory.mktemp("wheel")
    source = _copy_source_tree(tmp / "source")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                    "--disable-pip-version-check", "-w", str(tmp / "dist"), str(source)], check=True, env=_env())
    wheel, = (tmp / "dist").glob("jaxphase-*.whl")
    fresh = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(fresh)], check=True, env=_env())
    python = fresh / "bin" / "python"
    # installed before the .pth exists, so that pip sees only the fresh venv (and never this one's jaxphase)
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps", "--no-index",
                    "--disable-pip-version-check", str(wheel)], check=True, env=_env())
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True, env=_env()).stdout.strip())
    ours = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    (site / "_dependencies.pth").write_text("".join(f"{p}\n" for p in ours))
    return fresh


def test_the_installed_package_is_the_wheel_not_the_repository(venv, tmp_path):
    probe = ("import json, envs, jaxphase; from jaxphase import config; "
             "print(json.dumps({'jaxphase': jaxphase.__file__, 'envs': envs.__file__, 'version': jaxphase.__version__, "
             "'presets': str(config.PRESETS_DIR), 'preset': str(config.resolve_config_path('pyflags/ppo_cpu.yaml'))}))")
    proc = subprocess.run([str(venv / "bin" / "python"), "-c", probe], cwd=tmp_path, capture_output=True, text=True,
                          env=_env())
    assert proc.returncode == 0, proc.stderr
    found = json.loads(proc.stdout)
    for key in ("jaxphase", "envs", "presets", "preset"):
        assert Path(found[key]).is_relative_to(venv) and not Path(found[key]).is_relative_to(ROOT), (key, found[key])
    assert found["version"] == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]


def test_jaxphase_train_runs_a_shipped_preset_outside_the_repository(venv, tmp_path):
    out = tmp_path / "run"
    args = [str(venv / "bin" / "jaxphase"), "train", "pyflags/ppo_cpu.yaml", "--out", str(out), "--quiet"]
    for override in TINY:
        args += ["--set", override]
    proc = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, env=_env(), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    with (out / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert rows and int(float(rows[-1]["env_steps"])) == 128, rows[-1:]
