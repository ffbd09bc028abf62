"""The temporal-phasing presets and `jaxphase reproduce pyflags-temporal` (at its seconds-long smoke scale)."""

from __future__ import annotations

import dataclasses
import json

import imageio.v2 as imageio
import numpy as np

from jaxphase.config import config_to_dict, load_config
from jaxphase.reproduce.pyflags_temporal import BASELINES, METHODS, preset, reproduce_pyflags_temporal

VARIANTS = {
    "temporal_v2": {"temporal.mixing": "block", "temporal.block_steps": 4},
    "temporal_v3": {"temporal.mixing": "prefix"},
    "temporal_no_is": {"temporal.importance_sampling": False},
    "temporal_fixed_step": {"temporal.schedule": "fixed"},  # + fixed_interval, checked below
}


def _flat(tree, prefix=""):
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _diff(a, b):
    fa, fb = _flat(config_to_dict(a)), _flat(config_to_dict(b))
    return {k: fb[k] for k in fa if fa[k] != fb[k]}


def test_variant_presets_differ_from_v1_only_in_their_variant():
    # V2 and V3 are variants of the presets' V1; the ablations (no IS, fixed step) of the appendix's V1, which
    # at paper scale is temporal.yaml itself.
    for suffix, interval in (("", 1000), ("_cpu", 200)):
        for stem, change in VARIANTS.items():
            base = "temporal" if stem in ("temporal_v2", "temporal_v3") or not suffix else "temporal_appendix"
            v1 = load_config(f"configs/pyflags/{base}{suffix}.yaml")
            expect = dict(change)
            variant = load_config(f"configs/pyflags/{stem}{suffix}.yaml")
            if stem == "temporal_fixed_step":
                assert variant.temporal.fixed_interval == interval
                if v1.temporal.fixed_interval != interval:
                    expect["temporal.fixed_interval"] = interval
            if stem == "temporal_v2" and v1.temporal.block_steps == 4:
                expect.pop("temporal.block_steps")
            assert _diff(v1, variant) == expect, stem + suffix


AUTHORS = {"temporal.beta_update": "double", "temporal.free_first_window": True, "temporal.pass_bar": "running_mean",
           "temporal.demo_noise_mode": "per_step", "temporal.demo_jitter": 0.0, "temporal.demo_q": "constant",
           "temporal.z_form": "authors", "temporal.log_z": "minimise", "temporal.w_r_adapt": False,
           "temporal.reward_scale": 100.0, "ppo.gae_lambda": 0.95, "ppo.ent_coef": 0.01, "ppo.update_epochs": 3,
           "network.init_log_std": 0.0}


def test_authors_preset_turns_on_every_authors_option_and_nothing_else():
    assert _diff(load_config("configs/pyflags/temporal_appendix_cpu.yaml"),
                 load_config("configs/pyflags/temporal_authors_cpu.yaml")) == AUTHORS
    paper = load_config("configs/pyflags/temporal_authors.yaml")
    assert (paper.ppo.num_envs, paper.ppo.unroll_length, paper.ppo.num_minibatches, paper.ppo.learning_rate) == (
        1, 20480, 10, 3e-5)
    for key, value in AUTHORS.items():
        section, name = key.split(".")
        assert getattr(getattr(paper, section), name) == value, key


def test_the_appendix_preset_keeps_every_default_of_the_appendix():
    t = load_config("configs/pyflags/temporal_appendix_cpu.yaml").temporal
    assert (t.demo_loss, t.beta_update, t.free_first_window, t.pass_bar, t.demo_noise_mode, t.demo_q, t.z_form,
            t.reward_scale, t.w_r_adapt) == ("is", "add", False, "threshold", "per_dim", "density", "appendix", 1.0,
                                             True)


def test_paper_presets_carry_table_a1_and_the_spec():
    cfg = load_config("configs/pyflags/temporal.yaml")
    assert cfg.network.hidden == (512, 512) and cfg.network.activation == "tanh" and cfg.network.shared
    assert (cfg.ppo.gamma, cfg.ppo.gae_lambda, cfg.ppo.learning_rate, cfg.ppo.clip_eps, cfg.ppo.ent_coef) == (
        0.99, 0.94, 3e-5, 0.3, 0.005)
    assert cfg.ppo.batch_size == 20480 and cfg.temporal.alpha == 0.1
    t = cfg.temporal
    assert (t.window, t.threshold, t.beta_init, t.demo_noise, t.w_r_init, t.w_r_min, t.w_r_max) == (
        50, 0.0, 0.0, 0.2, 1e-3, 1e-6, 1e-2)
    ppo = load_config("configs/pyflags/ppo.yaml")
    assert ppo.method == "ppo" and ppo.env == cfg.env  # the baseline plays the same protocol
    cpu = load_config(preset("PPO", "cpu"))
    tp_env = load_config(preset("TP V1", "cpu")).env
    assert cpu.env == tp_env
    for name in BASELINES:  # the baselines play the same protocol (the off-policy actors in the unit action box)
        env = load_config(preset(name, "cpu")).env
        assert dataclasses.replace(env, action_space="appendix") == tp_env, name


# One row per kind of trainer (temporal phasing and its fixed-step schedule, an off-policy baseline, PPO + RND):
# the pipeline is the same for every row, and the rows' presets are checked apart without training (below).
SMOKE_ROWS = ("TP V1", "TP fixed step", "HER+demos", "RND")


def test_reproduce_smoke_writes_a_figure_and_a_summary(tmp_path):
    rep = reproduce_pyflags_temporal("smoke", seeds=2, out=tmp_path / "runs", results=tmp_path, show_progress=False,
                                     rows=SMOKE_ROWS)
    summary = json.loads(rep.json.read_text())
    assert set(summary["methods"]) == set(SMOKE_ROWS)
    assert summary["command"].endswith("--rows " + ",".join(SMOKE_ROWS))
    for name, r in summary["methods"].items():
        assert np.isfinite(r["final_score"]) and np.isfinite(r["policy_score"]) and r["policy_score_se"] >= 0
        assert name in ("PPO",) + BASELINES or np.isfinite(r["rule_distance"]), name  # logged by every TP method
        assert 0.0 <= r["final_beta"] <= 1.0 and len(r["final_beta_per_seed"]) == 2
    for name in ("HER+demos", "RND"):  # no demonstrator in control: the policy acts on every step
        assert summary["methods"][name]["final_beta"] == 1.0, name
    assert summary["methods"]["TP V1"]["final_beta"] > 0.0  # smoke games all end 0-0: every window passes
    assert summary["methods"]["TP fixed step"]["final_beta"] > 0.0
    assert np.isfinite(summary["demonstrator_score"])
    image = np.asarray(imageio.imread(rep.figure))
    assert image.ndim == 3 and image[..., :3].std() > 10  # a drawn figure, not a blank canvas
    assert (tmp_path / "runs" / "temporal" / "metrics.csv").is_file()  # each method keeps its run directory


def test_every_method_builds_its_config_at_every_scale_and_unknown_rows_exit_2(tmp_path, capsys):
    from jaxphase.cli import main
    from jaxphase.reproduce.pyflags_temporal import SCALE_METHODS, method_config

    for scale, names in SCALE_METHODS.items():
        for m in names:
            cfg = method_config(m, scale, seeds=3)
            assert cfg.run.seeds == 3 and cfg.env.name == "pyflags", (scale, m)
    assert set(SCALE_METHODS["smoke"]) == set(METHODS)
    code = main(["reproduce", "pyflags-temporal", "--scale", "smoke", "--out", str(tmp_path), "--rows", "TP V9"])
    err = capsys.readouterr().err
    assert code == 2 and "--rows 'TP V9': allowed at --scale smoke: TP V1, TP V2" in err and "Traceback" not in err
    assert main(["reproduce", "pyflags-temporal", "--scale", "demo", "--out", str(tmp_path), "--rows", "RND"]) == 2
    assert "allowed at --scale demo: TP V1, PPO" in capsys.readouterr().err


def test_policy_alone_refuses_an_unknown_action_mode_and_the_noise_table_a_non_run(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    import pytest

    from jaxphase.reproduce.pyflags_temporal import policy_episode_scores

    with pytest.raises(ValueError, match="actions must be one of sampled, mean"):
        policy_episode_scores(tmp_path, load_config("configs/pyflags/temporal_cpu.yaml"), 2, actions="greedy")
    path = Path(__file__).parent.parent / "benchmarks" / "policy_noise.py"
    spec = importlib.util.spec_from_file_location("policy_noise", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main([str(tmp_path)]) == 2
    assert "not a run directory" in capsys.readouterr().err


def test_window_means_by_hand_and_the_disc_option_pilots_bad_input_exits_2(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parent.parent / "benchmarks" / "disc_option_pilots.py"
    spec = importlib.util.spec_from_file_location("disc_option_pilots", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # two seeds, 10 iterations; the metric is NaN on odd iterations (no discriminator update there)
    it = np.tile(np.arange(10), 2)
    seed = np.repeat([0, 1], 10)
    v = np.where(it % 2 == 1, np.nan, it + 100.0 * seed)
    metrics = {"iteration": it, "seed": seed, "disc_acc_policy": v}
    # 5 defined values per seed (0, 2, 4, 6, 8); 20% of them is 1 value, 40% is 2
    from jaxphase.reproduce.pyflags_temporal import window_mean

    assert window_mean(metrics, "disc_acc_policy", 0.2, head=True) == [0.0, 100.0]
    assert window_mean(metrics, "disc_acc_policy", 0.4, head=False) == [7.0, 107.0]
    assert module.main(["--only", "no such option", "--out", str(tmp_path)]) == 2
    assert "unknown variant 'no such option'" in capsys.readouterr().err
    assert module.main(["--base", "configs/pyflags/temporal_cpu.yaml", "--out", str(tmp_path)]) == 2
    assert "method must be reward" in capsys.readouterr().err
    assert module.main(["--init-from", str(tmp_path / "nothing"), "--out", str(tmp_path)]) == 2
    assert "is not a run directory" in capsys.readouterr().err
