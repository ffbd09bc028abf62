"""Preset inheritance (issue 39): `base: other.yaml` plus only the changes, every preset resolving to exactly
the values it had before inheritance (tests/golden/presets.json, written from the full presets), and one-line
errors for a cycle, a missing base and an unknown key."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from jaxphase.cli import main
from jaxphase.config import ConfigError, TrainConfig, config_from_dict, config_to_dict, load_config, load_preset

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = json.loads((ROOT / "tests" / "golden" / "presets.json").read_text())
PRESETS = sorted(str(p.relative_to(ROOT / "configs")) for p in (ROOT / "configs").rglob("*.yaml"))


def test_every_preset_in_configs_has_a_golden_record():
    assert PRESETS == sorted(GOLDEN)


DEFAULTS = json.loads(json.dumps(config_to_dict(TrainConfig())))


def _split(got: dict, golden: dict) -> tuple[dict, dict]:
    """(got on the golden record's keys, got's keys added since, each with its default beside it)."""
    same, added = {}, {}
    for key, value in got.items():
        if key not in golden:
            added[key] = value
        elif isinstance(value, dict) and isinstance(golden[key], dict) and key != "kwargs":
            same[key], sub = _split(value, golden[key])
            added.update({f"{key}.{k}": v for k, v in sub.items()})
        else:
            same[key] = value
    return same, added


@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_resolves_to_its_values_before_inheritance(name):
    """Exactly the recorded values; a config field added after the record holds its default."""
    got = json.loads(json.dumps(config_to_dict(load_config(ROOT / "configs" / name))))
    same, added = _split(got, GOLDEN[name])
    assert same == GOLDEN[name]
    for dotted, value in added.items():
        default = DEFAULTS
        for part in dotted.split("."):
            default = default[part]
        assert value == default, dotted


def test_the_cpu_presets_list_only_their_changes():
    """What inheritance is for: a CPU preset no longer repeats its parent (temporal_v2_cpu.yaml: base
    temporal_cpu.yaml and the one key that makes it V2)."""
    raw = yaml.safe_load((ROOT / "configs" / "pyflags" / "temporal_v2_cpu.yaml").read_text())
    assert raw == {"base": "temporal_cpu.yaml", "temporal": {"mixing": "block"}}
    _, chain = load_preset(ROOT / "configs" / "pyflags" / "temporal_v2_cpu.yaml")
    assert [p.name for p in chain] == ["temporal_v2_cpu.yaml", "temporal_cpu.yaml", "temporal.yaml"]
    inheriting = [n for n in PRESETS if "base" in yaml.safe_load((ROOT / "configs" / n).read_text())]
    assert len(inheriting) >= 50


def _write(folder: Path, name: str, raw: dict) -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(raw))
    return path


def test_a_base_merges_section_by_section_and_a_list_replaces(tmp_path):
    _write(tmp_path, "parent.yaml", {"method": "ppo", "network": {"hidden": [64, 64], "activation": "relu"},
                                     "ppo": {"num_envs": 8, "learning_rate": 0.001}})
    (tmp_path / "sub").mkdir()
    child = _write(tmp_path / "sub", "child.yaml", {"base": "../parent.yaml", "network": {"hidden": [32]},
                                                    "ppo": {"num_envs": 4}})
    cfg = load_config(child)
    assert cfg.network.hidden == (32,) and cfg.network.activation == "relu"
    assert cfg.ppo.num_envs == 4 and cfg.ppo.learning_rate == 0.001 and cfg.method == "ppo"
    assert load_config(child, ["ppo.num_envs=2"]).ppo.num_envs == 2  # --set still wins


@pytest.mark.parametrize("files, match", [
    ({"a.yaml": {"base": "b.yaml"}, "b.yaml": {"base": "a.yaml"}}, r"base chain a.yaml -> b.yaml -> a.yaml is a cycle"),
    ({"a.yaml": {"base": "a.yaml"}}, r"base chain a.yaml -> a.yaml is a cycle"),
    ({"a.yaml": {"base": "missing.yaml"}}, r"base 'missing.yaml' not found"),
    ({"a.yaml": {"base": ["b.yaml"]}}, r"base=\['b.yaml'\]: expected the path of another preset"),
    ({"a.yaml": {"base": "b.yaml", "ppo": {"num_env": 4}}, "b.yaml": {"method": "ppo"}},
     r"a.yaml \(with its base b.yaml\): unknown key ppo.num_env; allowed keys: "),
])
def test_bad_inheritance_is_a_one_line_error(tmp_path, files, match):
    for name, raw in files.items():
        _write(tmp_path, name, raw)
    with pytest.raises(ConfigError, match=match) as err:
        load_config(tmp_path / "a.yaml")
    assert "\n" not in str(err.value)


def test_a_base_outside_a_preset_file_is_refused():
    with pytest.raises(ConfigError, match="only a preset file names a base"):
        config_from_dict({"base": "temporal.yaml"})


def test_the_cli_exits_2_on_a_cycle(tmp_path, capsys):
    _write(tmp_path, "a.yaml", {"base": "b.yaml"})
    _write(tmp_path, "b.yaml", {"base": "a.yaml"})
    assert main(["train", str(tmp_path / "a.yaml"), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a cycle" in err[0]
