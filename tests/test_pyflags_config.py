"""PyFlags configuration: validation messages name the field, and maps of the original schema load."""

from __future__ import annotations

import json

import pytest

from envs.pyflags import PyFlags, PyFlagsConfig, load_map
from envs.pyflags.reference import ReferencePyFlags


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"horizon": 0}, "horizon"),
        ({"reload_steps": -1}, "reload_steps"),
        ({"respawn_min": 0}, "respawn_min"),
        ({"respawn_min": 50, "respawn_max": 10}, "respawn_max"),
        ({"bullet_slots": 0}, "bullet_slots"),
        ({"opponent_noise": 1.5}, "opponent_noise"),
    ],
)
def test_invalid_config_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"PyFlagsConfig.{field}=.*allowed"):
        PyFlagsConfig(**kwargs)


def test_shipped_map_is_the_original():
    m = load_map()
    assert (m.width, m.height) == (800.0, 800.0)
    assert m.obstacle_centres.tolist() == [[300, 300], [500, 300], [300, 500], [500, 500]]
    assert m.base_centres.tolist() == [[60, 60], [740, 740]] and m.obstacle_half.tolist() == [25.0] * 4


def test_a_map_file_of_the_same_schema_loads(tmp_path):
    raw = json.loads(json.dumps({
        "width": 800, "height": 800,
        "obstacles": [{"x": 400, "y": 400, "size": 80}],
        "players": [
            {"color": "blue", "base": {"x": 100, "y": 700, "size": 100}, "tanks": [{"position": {"x": 0, "y": 0}}]},
            {"color": "red", "base": {"x": 700, "y": 100, "size": 100}, "tanks": [{"position": {"x": 0, "y": 0}}]},
            {"color": "green", "base": {"x": 400, "y": 700, "size": 100}, "tanks": []},
        ],
    }))
    path = tmp_path / "map.json"
    path.write_text(json.dumps(raw))
    cfg = PyFlagsConfig(map_file=str(path))
    env, ref = PyFlags(cfg), ReferencePyFlags(cfg)
    assert env.observation_size == ref.observation_space.shape[0] == 4 * (26 + 2)
    assert load_map(str(path)).base_centres.tolist() == [[100, 700], [700, 100]]


def test_bad_map_files_are_reported(tmp_path):
    with pytest.raises(ValueError, match="is not a file"):
        load_map(str(tmp_path / "missing.json"))
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps({"width": 800, "height": 800, "players": []}))
    with pytest.raises(ValueError, match="schema"):
        load_map(str(broken))
