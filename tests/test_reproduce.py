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
SMOKE_ROWS = ("TP V1", "HER + demos", "RND", "BC then PPO")  # in METHODS' order, as the command lists them


def test_reproduce_smoke_writes_a_figure_and_a_summary(tmp_path):
    rep = reproduce_pyflags_temporal("smoke", seeds=2, out=tmp_path / "runs", results=tmp_path, show_progress=False,
                                     rows=SMOKE_ROWS)
    summary = json.loads(rep.json.read_text())
    assert set(summary["methods"]) == set(SMOKE_ROWS)
    assert summary["command"].endswith("--rows " + ",".join(SMOKE_ROWS))
    for name, r in summary["methods"].items():
        assert np.isfinite(r["final_score"]) and np.isfinite(r["policy_score"]) and r["policy_score_se"] >= 0
        assert name in ("PPO", "BC then PPO") + BASELINES or np.isfinite(r["rule_distance"]), name  # every TP method
        assert 0.0 <= r["final_beta"] <= 1.0 and len(r["final_beta_per_seed"]) == 2
    for name in ("HER + demos", "RND"):  # no demonstrator in control: the policy acts on every step
        assert summary["methods"][name]["final_beta"] == 1.0, name
    assert summary["methods"]["TP V1"]["final_beta"] > 0.0  # smoke games all end 0-0: every window passes
    for name, r in summary["methods"].items():  # issue 38's fields, on every row
        assert r["assumes"] in ("act-only", "queryable rule", "none"), name
        assert np.isfinite(r["mean_training_score"]) and r["mean_training_score_se"] >= 0, name
        assert 0.0 <= r["below_demonstrator_share"] <= 1.0, name
        way = r["policy_score_on_the_way"]
        assert 1 <= len(way["env_steps"]) <= 3 and way["env_steps"] == sorted(way["env_steps"]), name
        assert way["env_steps"][-1] == r["env_steps_per_seed"] and len(way["score_per_seed"][0]) == 2, name
    assert summary["methods"]["BC then PPO"]["policy_score_on_the_way"]["env_steps"] == [0, 768]  # from the BC clone
    assert summary["methods"]["BC then PPO"]["assumes"] == "act-only"
    assert (tmp_path / "runs" / "bc_ppo" / "pretrain.json").is_file()
    assert np.isfinite(summary["clean_rule_score"]) and summary["clean_rule_score_se"] >= 0
    table = (tmp_path / "pyflags-temporal-smoke.md").read_text().splitlines()
    assert len(table) == 2 + len(SMOKE_ROWS) + 2  # grouped by what the rows assume
    assert [line.split(" | ")[1] for line in table[2:6]] == ["act-only", "act-only", "queryable rule", "none"]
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
    fresh = tmp_path / "fresh"
    assert main(["reproduce", "pyflags-temporal", "--scale", "smoke", "--out", str(fresh), "--rows", "all,PPO"]) == 2
    assert "'all' stands alone" in capsys.readouterr().err
    assert not fresh.exists()  # refused before any directory was made


CURRICULUM_PRESETS = {  # each new row's preset against our default TP (temporal_cpu.yaml): exactly these keys
    "TP act-only": {"temporal.bc_target": "taken", "temporal.imitation_steps": "demo"},
    "PPO + BC": {"temporal.beta_init": 1.0},
    "DAgger": {"temporal.beta_init": 1.0, "temporal.pg_coef": 0.0},
    "TP V1 anneal": {"temporal.imitation_decay": "after_beta_1"},
    "PPO + BC anneal": {"temporal.beta_init": 1.0, "temporal.imitation_decay": "after_beta_1"},
    "TP V1 filtered BC": {"temporal.demo_loss": "filtered_bc"},
    "PPO + filtered BC": {"temporal.beta_init": 1.0, "temporal.demo_loss": "filtered_bc"},
}


def test_the_curriculum_rows_differ_from_our_default_tp_only_in_what_they_name():
    from jaxphase.reproduce.pyflags_temporal import CURRICULUM, DEFAULT_ROWS, assumes, method_config

    tp = load_config(preset("TP V1", "cpu"))
    for name, change in CURRICULUM_PRESETS.items():
        assert _diff(tp, load_config(preset(name, "cpu"))) == change, name
    bc_ppo = load_config(preset("BC then PPO", "cpu"))  # PPO's preset plus recorded demonstrations and BC
    assert _diff(load_config(preset("PPO", "cpu")), bc_ppo) == {
        "reward.demo_episodes": 64, "reward.demo_noise": 0.2, "reward.demo_jitter": 0.1, "pretrain.bc_steps": 3000,
        "pretrain.value_steps": 3000}
    assert bc_ppo.reward.demo_noise == tp.temporal.demo_noise and bc_ppo.reward.demo_jitter == tp.temporal.demo_jitter
    assert DEFAULT_ROWS["cpu"] == CURRICULUM
    queryable = {"TP V1", "TP V2", "TP V3", "PPO + BC", "DAgger", "TP V1 anneal", "PPO + BC anneal",
                 "TP V1 filtered BC", "PPO + filtered BC"}
    labels = {name: assumes(method_config(name, "cpu", 1)) for name in METHODS}
    assert {m for m, a in labels.items() if a == "queryable rule"} == queryable
    assert {m for m, a in labels.items() if a == "none"} == {"PPO", "RND"}
    assert assumes(method_config("TP V1", "paper", 1)) == "act-only"  # the appendix's TP: no rule label
    assert [m for m in CURRICULUM if labels[m] == "act-only"] == ["TP act-only", "BC then PPO", "TP V1 appendix"]
    assert labels["RP V1"] == "act-only"  # recorded demonstrations train its discriminator


def test_every_curriculum_row_trains_one_iteration_at_smoke_size_with_finite_losses():
    import jax

    from jaxphase.runs import make_trainer
    from jaxphase.reproduce.pyflags_temporal import method_config

    # BC then PPO trains in the smoke reproduction above (its pretrain path); these seven here
    for name in ("TP act-only", "PPO + BC", "DAgger", "TP V1 anneal", "PPO + BC anneal", "TP V1 filtered BC",
                 "PPO + filtered BC"):
        trainer = make_trainer(method_config(name, "smoke", seeds=1))
        _, metrics = jax.jit(trainer.iteration)(trainer.init(jax.random.PRNGKey(0)))
        assert np.isfinite(float(metrics["loss"])) and float(metrics["imitation_loss"]) != 0.0, name


def test_reward_phasing_on_pyflags_row_has_the_tables_budget_and_demonstrator_and_trains():
    """RP V1 (reward_temporal_cpu.yaml): the curriculum table's budget and protocol, recorded episodes of the
    table's demonstrator for its discriminator; one iteration at smoke size gives a finite loss and moves the
    discriminator."""
    import jax

    from jaxphase.reproduce.pyflags_temporal import method_config
    from jaxphase.runs import make_trainer

    rp, tp, ppo = (load_config(preset(m, "cpu")) for m in ("RP V1", "TP V1", "PPO"))
    assert rp.method == "reward" and rp.ppo.total_steps == tp.ppo.total_steps == ppo.ppo.total_steps
    assert rp.env == ppo.env and rp.network == tp.network and rp.run.seeds == tp.run.seeds
    assert (rp.reward.demo_noise, rp.reward.demo_jitter) == (tp.temporal.demo_noise, tp.temporal.demo_jitter)
    assert rp.reward.update_every * round(1 / rp.reward.alpha) < rp.iterations  # beta reaches 1 inside the run
    cfg = method_config("RP V1", "smoke", seeds=1)
    trainer = make_trainer(cfg)  # collects its 2 smoke demonstrations of the 0.2-noisy rule player
    state = trainer.init(jax.random.PRNGKey(0))
    new, metrics = jax.jit(trainer.iteration)(state)
    assert np.isfinite(float(metrics["loss"]))
    moved = jax.tree_util.tree_map(lambda a, b: float(np.abs(np.asarray(a) - np.asarray(b)).max()),
                                   state.schedule.disc_params, new.schedule.disc_params)
    assert max(jax.tree_util.tree_leaves(moved)) > 0.0


def _write_metrics(path, seeds_rows):
    import csv

    from jaxphase.logs import COLUMNS

    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for seed, rows in enumerate(seeds_rows):
            for i, (episodes, score) in enumerate(rows):
                w.writerow({"iteration": i + 1, "env_steps": 100 * (i + 1), "seed": seed, "episodes": episodes,
                            "episode_score": "" if episodes == 0 else score, "beta": 1.0, "loss": 0.0})


def test_training_time_columns_from_a_hand_made_metrics_csv(tmp_path):
    from jaxphase.logs import read_metrics
    from jaxphase.reproduce.pyflags_temporal import (episode_curves, median_steps, seed_standard_error, share_below,
                                                     steps_to_level, training_score)

    # seed 0: 30 episodes at -1, then no episode, then 30 at +0.5 and 40 at 0; seed 1: 50 at +0.2, 50 at -0.2
    _write_metrics(tmp_path / "metrics.csv", [[(30, -1.0), (0, 0.0), (30, 0.5), (40, 0.0)], [(50, 0.2), (50, -0.2)]])
    curves = episode_curves(read_metrics(tmp_path / "metrics.csv"))
    scores = [training_score(c) for c in curves]
    np.testing.assert_allclose(scores, [(-30 + 15) / 100, 0.0])
    np.testing.assert_allclose(seed_standard_error(scores), abs(scores[0] - scores[1]) / 2)  # two seeds: |d| / 2
    # windows of 50 episodes: seed 0's first window holds the iterations starting at episodes 0, 30, 30 (mean
    # (-30 + 15) / 60 < 0), its second the one starting at 60 (mean 0, not below 0); seed 1: +0.2 then -0.2
    np.testing.assert_allclose([share_below(c, 0.0, window=50) for c in curves], [0.6, 0.5])
    np.testing.assert_allclose([share_below(c, -0.5, window=50) for c in curves], [0.0, 0.0])
    way = {"env_steps": [0, 1000, 2000, 3000], "score_per_seed": [[-0.5, -0.1, 0.0], [0.1, -0.2, 0.0],
                                                                  [0.2, 0.3, -0.1], [0.0, 0.4, -0.3]]}
    reach = steps_to_level(way, 0.05)
    assert reach == [1000, 2000, None]
    assert median_steps(reach) == 2000.0 and median_steps([None, None, 5]) is None and median_steps([1, None]) is None


def test_targets_are_differences_against_two_standard_errors_of_the_difference():
    from jaxphase.reproduce.pyflags_temporal import targets

    row = lambda train, train_se, alone, alone_se: {"mean_training_score": train, "mean_training_score_se": train_se,
                                                    "policy_score": alone, "policy_score_se": alone_se}
    summary = {"demonstrator_score": 0.0, "clean_rule_score": 0.1, "clean_rule_score_se": 0.03,
               "methods": {"TP V1": row(0.05, 0.01, 0.19, 0.04), "PPO + BC": row(0.0, 0.01, 0.05, 0.04),
                           "TP act-only": row(-0.5, 0.1, -0.01, 0.02)}}
    t = targets(summary)
    cur = t["curriculum: TP V1's mean training score >= the demonstrator's and above PPO + BC's"]
    np.testing.assert_allclose([cur["difference"], cur["se"]], [0.05, np.sqrt(2) * 0.01])
    assert cur["met"]  # 0.05 > 2 x 0.0141
    beyond = t["beyond the rule: TP V1's policy alone above the clean rule"]
    np.testing.assert_allclose([beyond["difference"], beyond["se"]], [0.09, 0.05])
    assert not beyond["met"]  # 0.09 < 2 x 0.05
    np.testing.assert_allclose(beyond["versus PPO + BC"]["difference"], 0.14)
    assert beyond["versus PPO + BC"]["met"]  # 0.14 > 2 x sqrt(2) x 0.04
    assert t["act-only: TP act-only's policy alone within 1 s.e. of the demonstrator or above"]["met"]
    curriculum = next(iter(t))
    summary["methods"]["PPO + BC"]["mean_training_score"] = -0.1  # far above PPO + BC, but below the demonstrator
    summary["methods"]["TP V1"]["mean_training_score"] = -0.001
    assert not targets(summary)[curriculum]["met"]
    summary["methods"]["TP V1"]["policy_score_seed_se"] = 0.1  # the seeds' spread, when larger, is the s.e.
    np.testing.assert_allclose(targets(summary)["beyond the rule: TP V1's policy alone above the clean rule"]["se"],
                               np.hypot(0.1, 0.03))


def test_policy_alone_refuses_an_unknown_action_mode_and_the_noise_table_a_non_run(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    import pytest

    from jaxphase.reproduce.pyflags_temporal import policy_episode_scores

    with pytest.raises(ValueError, match="actions must be one of sampled, mean"):
        policy_episode_scores(tmp_path, load_config("configs/pyflags/temporal_cpu.yaml"), 2, actions="greedy")
    path = Path(__file__).parent.parent / "benchmarks" / "pilots" / "policy_noise.py"
    spec = importlib.util.spec_from_file_location("policy_noise", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main([str(tmp_path)]) == 2
    assert "not a run directory" in capsys.readouterr().err


def test_window_means_by_hand_and_the_disc_option_pilots_bad_input_exits_2(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parent.parent / "benchmarks" / "pilots" / "disc_option_pilots.py"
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
