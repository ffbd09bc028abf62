"""The public API of `import jaxphase` (issue 40): every name in `__all__` resolves, the version is pyproject's,
and the import stays cheap (no JAX until a name needs it)."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import yaml

import jaxphase

ROOT = Path(__file__).resolve().parents[1]


def test_every_public_name_resolves():
    missing = [name for name in jaxphase.__all__ if getattr(jaxphase, name, None) is None]
    assert not missing
    assert len(set(jaxphase.__all__)) == len(jaxphase.__all__)
    assert {"make_train", "load_config", "TrainConfig", "EpisodeMetrics", "Demonstrator"} <= set(jaxphase.__all__)


def test_the_public_names_are_the_modules_own():
    from envs.contract import Demonstrator
    from jaxphase.config import TrainConfig, load_config
    from jaxphase.onpolicy.train import make_train

    assert (jaxphase.make_train, jaxphase.load_config) == (make_train, load_config)
    assert (jaxphase.TrainConfig, jaxphase.Demonstrator) == (TrainConfig, Demonstrator)


def test_an_unknown_name_is_an_attribute_error():
    assert not hasattr(jaxphase, "no_such_name")


def test_the_version_is_pyprojects():
    """pyproject.toml writes the version; the package reads it from its metadata, and CITATION.cff and the
    changelog name the same."""
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert jaxphase.__version__ == version
    assert yaml.safe_load((ROOT / "CITATION.cff").read_text())["version"] == version
    assert f"## [{version}]" in (ROOT / "CHANGELOG.md").read_text()


def test_the_type_checking_imports_list_the_same_names():
    """The `if TYPE_CHECKING:` imports (what editors and type checkers see) name exactly the lazy names."""
    tree = ast.parse((ROOT / "jaxphase" / "__init__.py").read_text())
    block = next(node for node in tree.body if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING")
    imported = {(alias.name, node.module) for node in block.body for alias in node.names}
    assert imported == set(jaxphase._HOMES.items())


def test_import_jaxphase_loads_no_jax():
    code = ("import sys, json, jaxphase; "
            "print(json.dumps(sorted(m for m in ('jax', 'flax', 'brax', 'mujoco', 'jaxphase.config') if m in sys.modules)))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert json.loads(proc.stdout) == []
