"""Method records (issue 39): every method is a record that the config, driver, sweep, stages and the
reproductions read; a method defined outside the package (tests/plugin_method.py) registers and trains through
`jaxphase train` with no edit of config.py, driver.py, sweep.py, stages.py or cli.py."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from jaxphase import method_record
from jaxphase.cli import main
from jaxphase.config import ConfigError, config_from_dict
from jaxphase.logs import read_metrics

ROOT = Path(__file__).resolve().parents[1]
BUILTIN = {"ppo", "temporal", "reward", "rnd", "her_demos", "sail"}


def test_the_built_in_methods_are_records():
    assert BUILTIN <= set(method_record.names())
    assert {r.name for r in method_record.records() if r.trainer == "off_policy"} == {"her_demos", "sail"}
    assert [r.name for r in method_record.records() if r.phased] == ["temporal", "reward"]
    assert method_record.get("rnd").intrinsic_value and method_record.get("reward").saves_demonstrations
    with pytest.raises(KeyError, match="not a registered method"):
        method_record.get("nope")
    with pytest.raises(ValueError, match="trainer='gpu'"):
        method_record.MethodRecord(name="x", build=print, trainer="gpu")


def test_method_names_are_literals_only_in_their_records():
    """No module of jaxphase outside the records compares a config's method with a literal name."""
    names = BUILTIN
    offenders = []
    for path in (ROOT / "jaxphase").rglob("*.py"):
        if path.name in ("record.py", "method_record.py") or "reproduce" in path.parts or "bench" in path.parts:
            continue  # the reproductions and benchmarks name presets (files), not methods
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                parts = [node.left, *node.comparators]
                reads_method = any(isinstance(p, ast.Attribute) and p.attr == "method" for p in parts)
                literals = [c.value for p in parts for c in ast.walk(p) if isinstance(c, ast.Constant)]
                if reads_method and any(v in names for v in literals):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


def _plugin_config(tmp_path: Path) -> Path:
    raw = {"plugins": ["plugin_method"], "method": "ppo_sign", "env": {"name": "pyflags-reach", "horizon": 32},
           "network": {"hidden": [16, 16]},
           "ppo": {"num_envs": 4, "unroll_length": 32, "num_minibatches": 2, "update_epochs": 1, "total_steps": 256},
           "run": {"seeds": 1, "chunk_iterations": 2, "checkpoint_every": 1, "eval_episodes": 1}}
    path = tmp_path / "plugin.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def test_a_method_from_outside_the_package_trains_through_jaxphase_train(tmp_path):
    """tests/plugin_method.py registers `ppo_sign` (PPO on sign(reward)); `jaxphase train` imports it from the
    config's `plugins:`, trains it, and logs its own metrics (columns of metrics.csv): the mean of sign(reward)
    is the share of positive rewards minus the share of negative ones, row by row."""
    out = tmp_path / "run"
    assert main(["train", str(_plugin_config(tmp_path)), "--out", str(out), "--quiet"]) == 0
    stored = yaml.safe_load((out / "config.yaml").read_text())
    assert stored["method"] == "ppo_sign" and stored["plugins"] == ["plugin_method"]
    m = read_metrics(out / "metrics.csv")
    np.testing.assert_allclose(m["sign_reward_mean"], m["positive_share"] - m["negative_share"], atol=1e-6)
    assert np.all(np.isfinite(m["sign_reward_mean"])) and np.any(m["positive_share"] + m["negative_share"] > 0)
    assert json.loads((out / "summary.json").read_text())["iterations"] == 2
    assert main(["eval", str(out), "--episodes", "1"]) == 0  # the stored config re-imports the plugin


def test_a_plugin_that_does_not_import_and_an_unknown_method_are_one_line_errors(tmp_path, capsys):
    with pytest.raises(ConfigError, match="plugins: module 'no_such_plugin' does not import"):
        config_from_dict({"plugins": ["no_such_plugin"], "method": "ppo"})
    with pytest.raises(ConfigError, match=r"method='ppo_sgn' is out of range: allowed one of .*ppo_sign"):
        config_from_dict({"plugins": ["plugin_method"], "method": "ppo_sgn"})
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"plugins": "plugin_method", "method": "ppo"}))
    assert main(["train", str(path), "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expected a list of module names" in err[0]


def test_both_loops_give_the_one_trainer_type():
    """jaxphase.runs.Trainer: what every caller uses of a trainer; PPO's loop and the off-policy one both have
    it (fields or methods), so nothing tells them apart with hasattr."""
    import dataclasses

    from jaxphase.offpolicy.train import OffPolicyTrainer
    from jaxphase.onpolicy.train import Trainer as OnPolicyTrainer
    from jaxphase.runs import Trainer

    wanted = set(Trainer.__annotations__) | {"policy_model", "act_with"}
    for cls in (OnPolicyTrainer, OffPolicyTrainer):
        have = {f.name for f in dataclasses.fields(cls)} | {n for n in dir(cls) if not n.startswith("_")}
        assert wanted <= have, (cls.__name__, wanted - have)
    assert OnPolicyTrainer.stochastic_policy and not OffPolicyTrainer.stochastic_policy
    source = "".join(p.read_text() for p in (ROOT / "jaxphase").rglob("*.py"))
    assert "hasattr(trainer" not in source and "hasattr(self.trainer" not in source
