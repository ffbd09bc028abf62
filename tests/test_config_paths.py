"""How `load_config` finds a config (issue 40): the path as given; else the preset shipped with jaxphase
(configs/<env>/<preset>.yaml or a bare <env>/<preset>.yaml); else a preset folder's old spelling, with one
deprecation line on stderr; else the one-line error. Fast: nothing trains."""

from __future__ import annotations

from pathlib import Path

import pytest

from jaxphase.cli import main
from jaxphase.config import PRESETS_DIR, RENAMED_PRESET_DIRS, ConfigError, load_config, resolve_config_path

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def elsewhere(tmp_path, monkeypatch) -> Path:
    """A working directory outside the repository."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_presets_are_the_repositorys_configs():
    assert PRESETS_DIR == ROOT / "configs"
    assert set(RENAMED_PRESET_DIRS.values()) <= {p.name for p in PRESETS_DIR.iterdir() if p.is_dir()}


def test_a_path_that_exists_is_used_as_given(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    assert resolve_config_path("configs/pyflags/ppo.yaml") == Path("configs/pyflags/ppo.yaml")
    own = tmp_path / "mine.yaml"
    own.write_text("method: ppo\nppo:\n  num_envs: 8\n")
    assert load_config(own).ppo.num_envs == 8
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("given", ["configs/pyflags/ppo_cpu.yaml", "pyflags/ppo_cpu.yaml"])
def test_a_preset_name_finds_the_shipped_preset_from_anywhere(elsewhere, given, capsys):
    assert resolve_config_path(given) == PRESETS_DIR / "pyflags" / "ppo_cpu.yaml"
    cfg = load_config(given, ["run.seeds=3"])
    assert (cfg.env.name, cfg.env.horizon, cfg.run.seeds) == ("pyflags", 2048, 3)  # its base chain read too
    assert capsys.readouterr().err == ""


def test_a_local_file_wins_over_the_shipped_preset(elsewhere):
    (elsewhere / "pyflags").mkdir()
    (elsewhere / "pyflags" / "ppo_cpu.yaml").write_text("method: ppo\nppo:\n  num_envs: 2\n")
    assert load_config("pyflags/ppo_cpu.yaml").ppo.num_envs == 2


@pytest.mark.parametrize("cwd", ["repo", "elsewhere"])
@pytest.mark.parametrize("old", sorted(RENAMED_PRESET_DIRS))
def test_an_old_folder_name_loads_the_new_one_with_one_deprecation_line(old, cwd, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT if cwd == "repo" else tmp_path)
    new = RENAMED_PRESET_DIRS[old]
    for given in (f"configs/{old}/ppo.yaml", f"{old}/ppo.yaml"):
        cfg = load_config(given)
        assert cfg.env.name == new
        assert capsys.readouterr().err.splitlines() == [
            f"configs/{old}/ is now configs/{new}/; the old path works until 0.2"]


@pytest.mark.parametrize("given", ["configs/pyflags/no_such.yaml", "pyflags/no_such.yaml", "fetch_slide/no_such.yaml",
                                   "no_such.yaml", "/no/such/dir/ppo.yaml"])
def test_a_missing_config_is_the_one_line_error(elsewhere, given, capsys):
    with pytest.raises(ConfigError) as err:
        load_config(given)
    assert str(err.value) == (f"config file {given!r} not found (presets live in configs/, e.g. "
                              f"configs/pyflags/ppo.yaml)")
    assert capsys.readouterr().err == ""  # no deprecation line for a preset that does not exist


def test_an_error_in_a_shipped_preset_names_the_path_as_given(elsewhere):
    with pytest.raises(ConfigError, match=r"^pyflags/ppo_cpu\.yaml \(with its base ppo\.yaml\): unknown key ppo\.nope"):
        load_config("pyflags/ppo_cpu.yaml", ["ppo.nope=1"])


def test_the_cli_prints_the_deprecation_line_then_the_error(elsewhere, capsys):
    assert main(["train", "configs/fetch_slide/ppo_smoke.yaml", "--set", "ppo.nope=1"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "configs/fetch_slide/ is now configs/fetch-slide/; the old path works until 0.2"
    assert len(err) == 2 and err[1].startswith("jaxphase: error: configs/fetch_slide/ppo_smoke.yaml")
