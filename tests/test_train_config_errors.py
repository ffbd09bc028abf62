"""Bad configs and bad CLI calls: each exits 2 with one line that names the problem, never a traceback."""

from __future__ import annotations

import pytest
import yaml

from jaxphase.cli import main
from jaxphase.config import config_to_dict, load_config, TrainConfig

GOOD = config_to_dict(TrainConfig())


def _write(tmp_path, edit=None, text=None):
    path = tmp_path / "cfg.yaml"
    if text is not None:
        path.write_text(text)
        return str(path)
    cfg = yaml.safe_load(yaml.safe_dump(GOOD))
    if edit:
        edit(cfg)
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


def _set(section, key, value):
    def edit(cfg):
        cfg[section][key] = value
    return edit


CASES = [
    ("missing file", lambda p: ["train", str(p / "nope.yaml")], "not found"),
    ("broken yaml", lambda p: ["train", _write(p, text="ppo: [1, 2\n")], "not valid YAML"),
    ("unknown top key", lambda p: ["train", _write(p, lambda c: c.update(algo="ppo"))], "unknown key algo"),
    ("unknown nested key", lambda p: ["train", _write(p, _set("ppo", "lr", 0.1))], "unknown key ppo.lr"),
    ("string for a number", lambda p: ["train", _write(p, _set("ppo", "learning_rate", "fast"))], "ppo.learning_rate"),
    ("gamma out of range", lambda p: ["train", _write(p, _set("ppo", "gamma", 1.5))], "ppo.gamma"),
    ("unknown env", lambda p: ["train", _write(p, _set("env", "name", "atari"))], "env.name"),
    ("unknown activation", lambda p: ["train", _write(p, _set("network", "activation", "sigmoid"))], "network.activation"),
    ("empty network", lambda p: ["train", _write(p, _set("network", "hidden", []))], "network.hidden"),
    ("minibatches do not divide", lambda p: ["train", _write(p, _set("ppo", "num_minibatches", 7))], "ppo.num_minibatches"),
    ("respawn range reversed", lambda p: ["train", _write(p, _set("env", "respawn_max", 50))], "env.respawn_max"),
    ("bool for an int", lambda p: ["train", _write(p, _set("run", "seeds", True))], "run.seeds"),
    ("string for a bool", lambda p: ["train", _write(p, _set("network", "shared", "yes"))], "network.shared"),
    ("missing map file", lambda p: ["train", _write(p, _set("env", "map_file", "/nope/map.json"))], "env.map_file"),
    ("unknown fetch backend", lambda p: ["train", _write(p, _set("env", "backend", "warp"))], "env.backend"),
    ("unknown reward form", lambda p: ["train", _write(p, _set("env", "reward_form", "dense"))], "env.reward_form"),
    ("unknown action space", lambda p: ["train", _write(p, _set("env", "action_space", "brax"))], "env.action_space"),
    ("unit actions with temporal phasing", lambda p: ["train", _write(p, lambda c: (c.update(method="temporal"),
                                                                                 c["env"].update(action_space="unit")))],
     "env.action_space='unit'"),
    ("unknown method", lambda p: ["train", _write(p, lambda c: c.update(method="sac"))], "method"),
    ("--set without =", lambda p: ["train", _write(p), "--set", "ppo.gamma"], "key=value"),
    ("--set unknown key", lambda p: ["train", _write(p), "--set", "ppo.gama=0.9"], "unknown key ppo.gama"),
    ("--set negative steps", lambda p: ["train", _write(p), "--set", "ppo.total_steps=-5"], "ppo.total_steps"),
    ("--seeds 0", lambda p: ["train", _write(p), "--seeds", "0"], "--seeds"),
    ("eval of a non-run directory", lambda p: ["eval", str(p)], "not a run directory"),
    ("--out holds a run already", lambda p: ["train", _write(p), "--out", _old_run(p)], "--resume"),
    ("unknown mixing", lambda p: ["train", _write(p, _temporal(mixing="random"))], "temporal.mixing"),
    ("demonstrator without noise", lambda p: ["train", _write(p, _temporal(demo_noise=0.0))], "temporal.demo_noise"),
    ("unknown schedule", lambda p: ["train", _write(p, _temporal(schedule="linear"))], "temporal.schedule"),
    ("w_r_init outside its bounds", lambda p: ["train", _write(p, _temporal(w_r_init=0.5))], "temporal.w_r_init"),
    ("unknown log_z sign", lambda p: ["train", _write(p, _temporal(log_z="plus"))], "temporal.log_z"),
    ("temporal phasing without a demonstrator", lambda p: ["train", _write(p, lambda c: (c.update(method="temporal"),
                                                                                      c["env"].update(name="pyflags-reach")))],
     "method=temporal"),
    ("unknown bc_target", lambda p: ["train", _write(p, _temporal(bc_target="intent"))], "temporal.bc_target"),
    ("DAgger labels with the noisy action", lambda p: ["train", _write(p, _temporal(imitation_steps="all"))],
     "'rule' or 'rule_intent'"),
    ("reproduce an unknown experiment", lambda p: ["reproduce", "atari-temporal"], "experiment"),
    ("reproduce --scale", lambda p: ["reproduce", "pyflags-temporal", "--scale", "huge"], "--scale"),
    ("reproduce --seeds 0", lambda p: ["reproduce", "pyflags-temporal", "--seeds", "0"], "--seeds"),
    ("reproduce into an old run", lambda p: ["reproduce", "pyflags-temporal", "--scale", "smoke", "--out", _old_reproduction(p)],
     "--resume"),
]


def _temporal(**values):
    def edit(cfg):
        cfg["method"] = "temporal"
        cfg["temporal"].update(values)
    return edit


def _old_reproduction(tmp_path):
    (tmp_path / "rep" / "temporal" / "checkpoints" / "2").mkdir(parents=True)
    return str(tmp_path / "rep")


def _old_run(tmp_path):
    (tmp_path / "old" / "checkpoints" / "1").mkdir(parents=True)
    return str(tmp_path / "old")


@pytest.mark.parametrize("name,argv,needle", CASES, ids=[c[0] for c in CASES])
def test_bad_input_exits_2_with_a_named_one_line_message(tmp_path, capsys, name, argv, needle):
    try:
        code = main(argv(tmp_path))
    except SystemExit as exc:  # argparse-level errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert needle in err and "Traceback" not in err


def test_every_preset_loads():
    from pathlib import Path

    presets = sorted(Path(__file__).parent.parent.glob("configs/**/*.yaml"))
    assert presets
    for path in presets:
        cfg = load_config(path)
        assert cfg.ppo.batch_size % cfg.ppo.num_minibatches == 0


def test_overrides_are_typed():
    cfg = load_config("configs/pyflags/ppo.yaml", ["ppo.learning_rate=1e-4", "network.hidden=[32, 32]", "run.seeds=3"])
    assert cfg.ppo.learning_rate == 1e-4 and cfg.network.hidden == (32, 32) and cfg.run.seeds == 3
