"""The temporal-phasing presets and `jaxphase reproduce pyflags-temporal` (at its seconds-long smoke scale)."""

from __future__ import annotations

import json

import imageio.v2 as imageio
import numpy as np

from jaxphase.config import config_to_dict, load_config
from jaxphase.reproduce import METHODS, preset, reproduce_pyflags_temporal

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
    for suffix, interval in (("", 1000), ("_cpu", 200)):
        v1 = load_config(f"configs/pyflags/temporal{suffix}.yaml")
        for stem, change in VARIANTS.items():
            expect = dict(change)
            variant = load_config(f"configs/pyflags/{stem}{suffix}.yaml")
            if stem == "temporal_fixed_step":
                assert variant.temporal.fixed_interval == interval
                if v1.temporal.fixed_interval != interval:
                    expect["temporal.fixed_interval"] = interval
            if stem == "temporal_v2" and v1.temporal.block_steps == 4:
                expect.pop("temporal.block_steps")
            assert _diff(v1, variant) == expect, stem + suffix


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
    assert cpu.env == load_config(preset("TP V1", "cpu")).env


def test_reproduce_smoke_writes_a_figure_and_a_summary(tmp_path):
    rep = reproduce_pyflags_temporal("smoke", seeds=2, out=tmp_path / "runs", results=tmp_path, show_progress=False)
    summary = json.loads(rep.json.read_text())
    assert set(summary["methods"]) == set(METHODS)
    for name, r in summary["methods"].items():
        assert np.isfinite(r["final_score"]) and np.isfinite(r["policy_score"])
        assert 0.0 <= r["final_beta"] <= 1.0 and len(r["final_beta_per_seed"]) == 2
    assert summary["methods"]["PPO"]["final_beta"] == 1.0
    assert summary["methods"]["TP V1"]["final_beta"] > 0.0  # smoke games all end 0-0: every window passes
    assert summary["methods"]["TP fixed step"]["final_beta"] > 0.0
    assert np.isfinite(summary["demonstrator_score"])
    image = np.asarray(imageio.imread(rep.figure))
    assert image.ndim == 3 and image[..., :3].std() > 10  # a drawn figure, not a blank canvas
    assert (tmp_path / "runs" / "temporal" / "metrics.csv").is_file()  # each method keeps its run directory
