"""Issue 40, item 4: `reproduce` writes under runs/ by default, and refuses (exit 2, one line naming the file
and --force) to overwrite a result committed to git, before any training. No test here trains."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from jaxphase.cli import main
from jaxphase.config import ConfigError
from jaxphase.reproduce.outputs import default_out, is_committed, output_dirs, refuse_overwrite

ROOT = Path(__file__).resolve().parents[1]
needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


@pytest.mark.parametrize("experiment,task", [("pyflags-temporal", None), ("fetch-reward", "slide"),
                                             ("fetch-temporal", "pick-and-place")])
def test_the_default_output_is_under_runs(experiment, task):
    out, results = output_dirs(experiment, "cpu", None, None, task)
    assert out == results == default_out(experiment, "cpu", task)
    assert out.parts[0] == "runs" and experiment in out.name and out.name.endswith("-cpu")
    assert (task or "") in out.name
    assert output_dirs(experiment, "cpu", "x", None, task) == (Path("x"), Path("x"))
    assert output_dirs(experiment, "cpu", "x", "docs/results", task) == (Path("x"), Path("docs/results"))


def _git_repo(root: Path) -> Path:
    """A git checkout with docs/results/committed.json committed and docs/results/untracked.json not."""
    run = lambda *a: subprocess.run(["git", "-C", str(root), *a], check=True, capture_output=True)  # noqa: E731
    root.mkdir()
    run("init", "-q")
    (root / "docs" / "results").mkdir(parents=True)
    (root / "docs" / "results" / "committed.json").write_text("{}")
    run("add", "docs/results/committed.json")
    run("-c", "user.email=t@t", "-c", "user.name=t", "commit", "-q", "-m", "results")
    (root / "docs" / "results" / "untracked.json").write_text("{}")
    return root / "docs" / "results"


@needs_git
def test_committed_means_tracked_by_git_inside_a_checkout(tmp_path):
    results = _git_repo(tmp_path / "repo")
    assert is_committed(results / "committed.json")
    assert not is_committed(results / "untracked.json")  # under docs/results, but not committed
    assert not is_committed(results / "absent.json")
    if (ROOT / ".git").exists():
        assert is_committed(ROOT / "docs" / "results" / "pyflags-temporal.json")


def test_outside_a_checkout_every_file_under_docs_results_counts_as_committed(tmp_path):
    (tmp_path / "docs" / "results").mkdir(parents=True)
    (tmp_path / "docs" / "results" / "a.json").write_text("{}")
    (tmp_path / "b.json").write_text("{}")
    assert is_committed(tmp_path / "docs" / "results" / "a.json")
    assert not is_committed(tmp_path / "b.json")


@needs_git
def test_refuse_overwrite_names_the_file_and_force(tmp_path):
    results = _git_repo(tmp_path / "repo")
    with pytest.raises(ConfigError, match="committed.json.*--force"):
        refuse_overwrite([results / "untracked.json", results / "committed.json"], force=False)
    refuse_overwrite([results / "committed.json"], force=True)
    refuse_overwrite([results / "untracked.json", results / "new.json"], force=False)


@needs_git
@pytest.mark.parametrize("argv,name", [
    (["pyflags-temporal", "--scale", "smoke"], "pyflags-temporal-smoke.json"),
    (["pyflags-temporal", "--scale", "cpu"], "pyflags-temporal.png"),
    (["fetch-reward", "--scale", "smoke", "--env", "fetch-slide"], "fetch-reward-slide-smoke.md"),
    (["fetch-temporal", "--scale", "smoke"], "fetch-temporal-pick-and-place-smoke.json"),
])
def test_reproduce_refuses_a_committed_result_before_training(tmp_path, capsys, argv, name):
    results = _git_repo(tmp_path / "repo")
    shutil.copy(results / "committed.json", results / name)
    subprocess.run(["git", "-C", str(results), "add", name], check=True, capture_output=True)
    out = tmp_path / "runs"
    assert main(["reproduce", *argv, "--out", str(out), "--results", str(results), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and name in err and "--force" in err and "Traceback" not in err
    assert not out.exists()  # nothing trained, no run directory made


@needs_git
def test_the_mountaincar_example_refuses_a_committed_result_before_training(tmp_path, capsys):
    import importlib.util

    pytest.importorskip("gymnax")
    spec = importlib.util.spec_from_file_location("example_mountaincar", ROOT / "examples" / "mountaincar_temporal.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    results = _git_repo(tmp_path / "repo")
    shutil.copy(results / "committed.json", results / "mountaincar-temporal-smoke.json")
    subprocess.run(["git", "-C", str(results), "add", "mountaincar-temporal-smoke.json"], check=True, capture_output=True)
    out = tmp_path / "runs"
    assert module.main(["--smoke", "--out", str(out), "--results", str(results)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "mountaincar-temporal-smoke.json" in err and "--force" in err
    assert not out.exists()
