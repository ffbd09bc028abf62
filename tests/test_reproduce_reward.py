"""The reward-phasing presets, `jaxphase demos`, and `jaxphase reproduce fetch-reward` at its smoke scale."""

from __future__ import annotations

import json

import imageio.v2 as imageio
import numpy as np
import pytest

from jaxphase.cli import main
from jaxphase.config import config_to_dict, load_config
from jaxphase.logs import read_metrics
from jaxphase.reproduce.fetch_reward import METHODS, methods, preset, preset_path, reproduce_fetch_reward


def _flat(tree, prefix=""):
    out = {}
    for k, v in tree.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def _diff(a, b):
    fa, fb = _flat(config_to_dict(a)), _flat(config_to_dict(b))
    return {k: fb[k] for k in fa if fa[k] != fb[k]}


@pytest.mark.parametrize("task", ["pick-and-place", "slide"])
def test_presets_hold_the_papers_values_and_differ_only_where_they_say(task):
    v1 = load_config(preset(task, "RP V1", "paper"))
    p, r = v1.ppo, v1.reward
    # Table A.2 (P&P & FS row), Table A.3, appendix A.2's late phase, the spec's 200 updates per advance.
    assert v1.network.hidden == (256, 256, 256) and v1.network.activation == "tanh"
    assert (p.gamma, p.gae_lambda, p.learning_rate, p.clip_eps, p.ent_coef, p.batch_size) == \
        (0.98, 0.95, 3e-4, 0.2, 0.005, 1024)
    assert (r.alpha, r.demo_episodes, r.disc_hidden, r.disc_learning_rate, r.discriminator) == \
        (0.015, 50, (128, 128), 3e-4, "airl")
    assert (r.update_every, r.late_beta, r.late_alpha, r.late_learning_rate, r.late_ent_coef) == \
        (200, 0.75, 0.001, 7e-5, 0.001)
    assert v1.env.reward_form == "paper" and v1.env.horizon == 50
    for scale in ("paper", "cpu"):
        base = load_config(preset(task, "RP V1", scale))
        assert _diff(base, load_config(preset(task, "RP V2", scale))) == {"reward.variant": "random"}
        ppo = load_config(preset(task, "PPO", scale))
        changed = _diff(base, ppo)
        assert changed.pop("method") == "ppo"
        assert all(k.startswith("reward.") for k in changed)  # PPO's settings are the V1 preset's
    cpu = _diff(v1, load_config(preset(task, "RP V1", "cpu")))
    assert set(cpu) == {"ppo.total_steps", "reward.alpha", "reward.update_every", "reward.late_alpha", "run.seeds",
                        "run.chunk_iterations", "run.checkpoint_every"}


def test_pyflags_reward_presets_hold_table_a2():
    cfg = load_config("configs/pyflags/reward.yaml")
    assert cfg.method == "reward" and cfg.network.hidden == (512, 512)
    assert (cfg.ppo.gamma, cfg.ppo.gae_lambda, cfg.ppo.learning_rate, cfg.ppo.clip_eps, cfg.ppo.batch_size) == \
        (0.99, 0.95, 3e-4, 0.2, 20480)
    assert cfg.reward.alpha == 0.05 and cfg.reward.demo_episodes == 50 and not cfg.reward.late_phase
    assert _diff(cfg, load_config("configs/pyflags/reward_v2.yaml")) == {"reward.variant": "random"}
    assert _diff(load_config("configs/pyflags/reward_cpu.yaml"),
                 load_config("configs/pyflags/reward_v2_cpu.yaml")) == {"reward.variant": "random"}


def test_demos_command_writes_a_file_that_training_checks(tmp_path, capsys):
    out = tmp_path / "pick.npz"
    code = main(["demos", "configs/fetch-pick-and-place/reward_cpu.yaml", "--out", str(out), "--episodes", "2"])
    assert code == 0 and out.is_file()
    assert "2 episodes, 100 transitions of fetch-pick-and-place" in capsys.readouterr().out
    # A file of another env: one line naming the mismatch, exit code 2.
    code = main(["train", "configs/fetch-slide/reward_cpu.yaml", "--out", str(tmp_path / "run"), "--quiet",
                 "--set", f"reward.demo_file={out}"])
    err = capsys.readouterr().err
    assert code == 2 and "recorded on env 'fetch-pick-and-place', but env.name is 'fetch-slide'" in err
    assert "Traceback" not in err
    assert main(["demos", "configs/fetch-slide/reward_cpu.yaml", "--out", str(tmp_path / "x.txt")]) == 2
    assert main(["demos", "configs/fetch-slide/reward_cpu.yaml", "--out", str(tmp_path / "x.npz"),
                 "--set", "reward.variant=linear"]) == 2
    assert "reward.variant='linear' is out of range" in capsys.readouterr().err


# One row per kind of stage: from the warm start (--init-from), from scratch, the chain of stages, an off-policy
# baseline; the two pretrain-only rows always. Every row's configs are built apart, without training (below).
SMOKE_ROWS = ("RP V1", "PPO", "authors' chain", "SAIL")


def test_every_row_has_a_colour_of_its_own_in_the_figure():
    """The figure tells its rows apart: no two rows, nor a row and a floor's line, share a colour (RND and the
    authors' chain once both drew in brown, 'tab:brown' being 'C5')."""
    from matplotlib.colors import to_rgb

    from jaxphase.reproduce.fetch_reward import COLOURS

    assert set(COLOURS) == set(methods("pick-and-place"))
    rgb = [to_rgb(c) for c in COLOURS.values()]
    assert len(set(rgb)) == len(rgb)
    assert not {to_rgb("k"), to_rgb("C3")} & set(rgb)  # the rule player / zero actions, random actions


@pytest.mark.parametrize("task", ["pick-and-place", "slide"])
def test_every_row_builds_its_stage_configs_at_every_scale(task):
    from jaxphase.reproduce.fetch_reward import SCALES, stage_config, warm_start_config

    assert set(METHODS) == {"RP V1", "RP V2", "PPO (warm start)", "RP V1 appendix", "PPO", "authors' chain",
                            "BC + DAgger (warm start)", "BC", "HER + demos", "SAIL", "RND"}
    for scale in SCALES:
        assert warm_start_config(task, scale, 3).pretrain.bc_steps > 0
        for m, stages in methods(task).items():
            for st in stages:
                cfg = stage_config(task, st, scale, 3)
                assert cfg.run.seeds == 3 and cfg.env.name == f"fetch-{task}", (scale, m, st.run)



@pytest.mark.parametrize("scale", ["cpu", "paper"])
def test_each_rows_assumption_is_read_from_its_stages_and_the_warm_start(scale):
    """The labels the results table shows, derived from configs (no table of names in the package): the warm
    rows inherit the warm start's DAgger (a queryable rule), the recorded-demonstration rows are act-only."""
    import dataclasses

    from jaxphase.reproduce.fetch_reward import row_assumes, stage_config, warm_start_config
    from jaxphase.reproduce.pyflags_temporal import assumes

    expected = {"RP V1": "queryable rule", "RP V2": "queryable rule", "PPO (warm start)": "queryable rule",
                "RP V1 appendix": "act-only", "PPO": "none", "authors' chain": "act-only", "HER + demos": "act-only",
                "SAIL": "act-only", "RND": "none"}
    warm = warm_start_config("pick-and-place", scale, 1)
    labels = {}
    for m, stages in methods("pick-and-place").items():
        configs = {st.run: stage_config("pick-and-place", st, scale, 1) for st in stages}
        labels[m] = row_assumes(stages, configs, warm)
    assert labels == expected
    no_dagger = dataclasses.replace(warm, pretrain=dataclasses.replace(warm.pretrain, dagger_rounds=0))
    assert (assumes(warm), assumes(no_dagger)) == ("queryable rule", "act-only")  # the two pretrain-only rows
    stages = methods("pick-and-place")["RP V1"]
    configs = {st.run: stage_config("pick-and-place", st, scale, 1) for st in stages}
    assert row_assumes(stages, configs, no_dagger) == "act-only"  # a warm start without DAgger asks no more

def test_default_rows_and_steps_give_the_cpu_budget_that_fits_90_minutes(tmp_path, capsys):
    from jaxphase.reproduce.fetch_reward import CPU_STEPS, DEFAULT_ROWS, default_steps, select_rows, stage_config

    assert tuple(select_rows("slide", None)) == DEFAULT_ROWS == (
        "RP V1", "RP V2", "PPO (warm start)", "RP V1 appendix", "PPO", "authors' chain")
    assert tuple(select_rows("slide", ("all",))) == tuple(methods("slide"))  # the baselines too, in figure order
    assert tuple(select_rows("slide", ("RND", "RP V1"))) == ("RP V1", "RND")
    assert CPU_STEPS == 307_200 and default_steps("cpu") == CPU_STEPS and default_steps("paper") is None
    rows = methods("pick-and-place")
    cfg = stage_config("pick-and-place", rows["RP V1"][0], "cpu", 2, CPU_STEPS)
    assert cfg.ppo.total_steps == 307_200 and cfg.iterations == 300 and cfg.ppo.batch_size == 1024
    assert [stage_config("pick-and-place", st, "cpu", 2, CPU_STEPS).ppo.total_steps
            for st in rows["authors' chain"]] == [102_400] * 3  # one budget split by the chain's stages
    assert stage_config("pick-and-place", rows["RND"][0], "cpu", 2, CPU_STEPS).ppo.total_steps == 307_200
    her = stage_config("pick-and-place", rows["HER + demos"][0], "cpu", 2, CPU_STEPS)
    assert her.offpolicy.total_steps == stage_config("pick-and-place", rows["HER + demos"][0], "cpu", 2).offpolicy.total_steps
    assert stage_config("pick-and-place", rows["PPO"][0], "cpu", 2).ppo.total_steps == 614_400  # the preset's own
    out = str(tmp_path / "x")
    assert main(["reproduce", "fetch-reward", "--steps", "100", "--out", out, "--quiet"]) == 2
    assert "--steps 100: allowed 3,072 or more" in capsys.readouterr().err
    assert main(["reproduce", "pyflags-temporal", "--steps", "3072", "--out", out, "--quiet"]) == 2
    assert "--steps is for fetch-reward" in capsys.readouterr().err
    assert main(["reproduce", "fetch-reward", "--rows", "RP V9", "--out", out, "--quiet"]) == 2
    assert "allowed RP V1, RP V2" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_reproduce_fetch_reward_smoke_writes_its_rows_figure_and_json(tmp_path, monkeypatch):
    import jaxphase.driver

    train, seen = jaxphase.driver.run_training, {}

    def run_training(cfg, run, **kwargs):  # what a run stopped before this row would have kept
        if run.name == "sail":
            seen["json"] = json.loads((tmp_path / "fetch-reward-pick-and-place-smoke.json").read_text())
            seen["figure"] = (tmp_path / "fetch-reward-pick-and-place-smoke.png").is_file()
        return train(cfg, run, **kwargs)

    monkeypatch.setattr(jaxphase.driver, "run_training", run_training)
    rep = reproduce_fetch_reward("pick-and-place", "smoke", seeds=2, out=tmp_path / "runs", results=tmp_path,
                                 show_progress=False, rows=SMOKE_ROWS)
    s = json.loads(rep.json.read_text())
    assert set(s["methods"]) == set(SMOKE_ROWS) | {"BC + DAgger (warm start)", "BC"} and s["rows_pending"] == []
    table = (tmp_path / "fetch-reward-pick-and-place-smoke.md").read_text().splitlines()
    assert [line.split(" | ")[0][2:] for line in table[2:-2]] == list(s["methods"])  # the Markdown table's rows
    assert list(seen["json"]["methods"]) == ["RP V1", "PPO", "authors' chain", "BC + DAgger (warm start)", "BC"] and seen["figure"]
    assert seen["json"]["rows_pending"] == ["SAIL"]
    assert {"rows_pending", "wall_s", "train_wall_s", "final_success", "final_episode_success"} <= set(s["definitions"])
    assert seen["json"]["methods"]["PPO"] == s["methods"]["PPO"]
    rows = methods("pick-and-place")
    for m, r in s["methods"].items():
        assert 0.0 <= r["final_success"] <= 1.0 and len(r["final_success_per_seed"]) == 2
        assert r["assumes"] in ("act-only", "queryable rule", "none") and 0.0 <= r["mean_training_success"] <= 1.0, m
        if m == "BC + DAgger (warm start)":  # its training success: the clone's play around the DAgger round
            assert r["pretrain"]["bc_steps"] == 20 and len(r["pretrain"]["dagger_step_success"]) == 2
            assert r["mean_training_success"] == pytest.approx(np.mean(r["pretrain"]["dagger_step_success"]))
            assert r["assumes"] == "queryable rule"
            continue
        if m == "BC":  # plain cloning of the same recordings: no DAgger round, act-only
            assert r["pretrain"]["bc_steps"] == 20 and "dagger_step_success" not in r["pretrain"]
            assert r["assumes"] == "act-only" and r["overrides"] == [["pretrain.dagger_rounds=0"]]
            continue
        curve = np.concatenate([read_metrics(tmp_path / "runs" / st.run / "metrics.csv")["step_success"]
                                for st in rows[m]])  # 2 seeds, all stages: the mean of every update's success
        assert r["mean_training_success"] == pytest.approx(np.mean(curve), abs=1e-9), m
        assert r["final_beta"] == 1.0  # smoke: beta reaches 1 within the run; PPO counts as 1
        for st in rows[m]:
            metrics = read_metrics(tmp_path / "runs" / st.run / "metrics.csv")
            assert np.all(np.isfinite(metrics["loss"]))
            if st.stem in ("her_demos", "sail"):
                assert np.isfinite(metrics["critic_loss"]).all() and metrics["episodes"][0] == 2
            elif "ppo" not in st.run and st.stem != "rnd":
                assert np.isfinite(metrics["dense_reward"]).all() and np.nanmax(metrics["disc_acc_demo"]) <= 1.0
                assert (tmp_path / "runs" / st.run / "demonstrations.npz").is_file()
    # The warm rows start from the one warm start; the chain's stages from each other, at the authors' w.
    assert [st.init_from for st in rows["RP V1"] + rows["RP V2"] + rows["PPO (warm start)"]] == ["warm-start"] * 3
    for st in rows["RP V1"]:
        note = json.loads((tmp_path / "runs" / st.run / "init_from.json").read_text())
        assert note["init_from"].endswith("warm-start") and note["checkpoint"] == 0
    chain = rows["authors' chain"]
    assert [st.overrides for st in chain] == [("reward.w_init=1.0",), ("reward.w_init=0.55",), ("reward.w_init=0.15",)]
    assert json.loads((tmp_path / "runs" / chain[2].run / "init_from.json").read_text())["init_from"].endswith(chain[1].run)
    assert 0.25 < s["demonstrator_success"] < 0.5  # the rule player: about 0.36 per step (spec)
    assert 0.0 <= s["idle_success"] < 0.1  # zero actions: only goals that start at the cube
    assert 0.0 <= s["random_success"] < 0.1  # flailing: goals that start at the cube, and lucky pushes
    assert set(s["rp_v1_beats_by_more_than_the_seed_spread"]) == {"BC + DAgger (warm start)", "PPO"}  # the others did not train
    assert s["command"].startswith("jaxphase reproduce fetch-reward --env fetch-pick-and-place")
    assert s["command"].endswith("--rows " + ",".join(SMOKE_ROWS))
    img = imageio.imread(rep.figure)
    assert img.ndim == 3 and img.shape[0] > 400
    with pytest.raises(Exception, match="already holds runs"):
        reproduce_fetch_reward("pick-and-place", "smoke", seeds=2, out=tmp_path / "runs", results=tmp_path,
                               show_progress=False)
    with pytest.raises(Exception, match="--rows 'RP V3'"):
        reproduce_fetch_reward("pick-and-place", "smoke", seeds=2, out=tmp_path / "runs2", show_progress=False,
                               rows=("RP V3",))
    with pytest.raises(Exception, match="--rows: name at least one of RP V1"):
        reproduce_fetch_reward("pick-and-place", "smoke", seeds=2, out=tmp_path / "runs2", show_progress=False,
                               rows=())


@pytest.mark.parametrize("task", ["pick-and-place", "slide"])
def test_authors_and_warm_presets_differ_from_ours_only_in_their_listed_keys(task):
    ours = load_config(preset(task, "RP V1", "cpu"))
    authors = load_config(preset_path(task, "reward_authors", "cpu"))
    w = 0.15 if task == "pick-and-place" else 0.25
    demos = 1536 if task == "pick-and-place" else 1024
    assert _diff(ours, authors) == {
        "network.shared": False, "network.init_log_std": 0.0, "ppo.num_minibatches": 1, "ppo.learning_rate": 7e-5,
        "ppo.ent_coef": 0.001, "ppo.max_grad_norm": 10.0, "ppo.normalize_observations": False,
        "reward.disc_learning_rate": 7e-5, "reward.disc_epochs": 4, "reward.demo_episodes": demos,
        "reward.w_init": w, "reward.alpha": 0.015, "reward.update_every": 40, "reward.late_alpha": 0.01}
    warm = load_config(preset_path(task, "reward_warm", "cpu"))
    changed = _diff(authors, warm)
    assert changed.pop("ppo.normalize_observations") is True
    assert set(changed) == {"pretrain.bc_steps", "pretrain.value_steps", "pretrain.log_std", "pretrain.dagger_rounds",
                            "pretrain.dagger_episodes", "pretrain.dagger_steps"}
    paper = load_config(preset_path(task, "reward_authors", "paper"))
    assert (paper.reward.update_every, paper.ppo.total_steps) == (200, 6_100_000)


def test_metrics_windows_by_hand_and_bad_input_exits_2(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parent.parent / "benchmarks" / "pilots" / "metrics_windows.py"
    spec = importlib.util.spec_from_file_location("metrics_windows", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # two seeds, 5 iterations of 100 steps; windows of 200 steps: (0, 200], (200, 400], (400, 600]
    steps = np.tile(np.arange(1, 6) * 100, 2)
    seed = np.repeat([0, 1], 5)
    v = np.array([1, 3, 5, np.nan, 7, 10, 20, 30, 40, 50], float)
    out = module.window_means({"env_steps": steps, "seed": seed, "m": v}, "m", 200)
    assert out[0] == [2.0, 5.0, 7.0] and out[1] == [15.0, 35.0, 50.0]
    assert np.isnan(module.window_means({"env_steps": steps, "seed": seed, "m": np.where(steps > 200, np.nan, v)},
                                        "m", 200)[0][1])
    assert module.main([str(tmp_path)]) == 2
    assert "not a run directory" in capsys.readouterr().err


def test_budget_prefix_tells_a_prefix_from_a_different_run_and_exits_2_on_none(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parent.parent / "benchmarks" / "pilots" / "budget_prefix.py"
    spec = importlib.util.spec_from_file_location("budget_prefix", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)

    def write(run, values):  # values[seed] per iteration
        run.mkdir(parents=True)
        lines = ["iteration,env_steps,seed,step_success"]
        lines += [f"{i + 1},{(i + 1) * 10},{s},{v}" for i in range(len(values[0])) for s, vs in enumerate(values)
                  for v in [vs[i]]]
        (run / "metrics.csv").write_text("\n".join(lines) + "\n")

    long = [[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], [0.0, 0.5, 1.0, 0.5, 0.0, 0.5]]
    write(tmp_path / "long" / "a", long)
    write(tmp_path / "long" / "b", long)
    write(tmp_path / "short" / "a", [x[:3] for x in long])
    write(tmp_path / "short" / "b", [[0.1, 0.2, 0.35], [0.0, 0.5, 1.0]])
    write(tmp_path / "short" / "c", [[0.1], [0.2]])  # not in the longer run: left out
    lines = module.compare(tmp_path / "short", tmp_path / "long", "step_success")
    assert lines == ["a: 3 iterations, identical to the longer run's first ones; final 10% of 3: 0.3000, 1.0000 "
                     "(short) / 0.3000, 1.0000 (long)",
                     "b: 3 iterations, differs; final 10% of 3: 0.3500, 1.0000 (short) / 0.3000, 1.0000 (long)"]
    assert module.main([str(tmp_path / "short"), str(tmp_path / "nowhere")]) == 2
    assert "hold no run" in capsys.readouterr().err


def test_rule_level_columns_by_hand():
    """Fetch's training-time columns (issue 38) on hand-made curves: the share of updates below the rule
    player's per-step success, and the env steps until the trailing mean over k updates first reaches it."""
    from jaxphase.reproduce.fetch_reward import rule_level_columns

    steps = np.arange(1, 7) * 100
    early = {"success": np.asarray([0.1, 0.5, 0.5, 0.5, 0.5, 0.5]), "steps": steps}  # trailing mean of 2: 0.1, 0.3, 0.5
    never = {"success": np.full(6, 0.2), "steps": steps}
    out = rule_level_columns([early, never], level=0.4, k=2)
    assert out["below_rule_share_per_seed"] == [1 / 6, 1.0]
    assert out["below_rule_share"] == (1 / 6 + 1.0) / 2
    assert out["steps_to_rule_per_seed"] == [300, None]
    assert out["steps_to_rule"] is None  # half the seeds never got there: the median is "never"
    assert rule_level_columns([early, early], 0.4, k=2)["steps_to_rule"] == 300.0
