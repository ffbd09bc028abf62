"""Fuzzed input to `jaxphase train` (issue 41, item 6): drawn `--set` overrides and drawn YAML files go through the
real CLI path, `jaxphase.cli.main(["train", CONFIG, "--set", ..., "--out", TMP, "--quiet"])`, in-process.

Each example either validates and trains, or exits 2 with one line on stderr that names the field (a config key,
a section, `--set`, or the file when the file itself is not a config); it never ends in a traceback or another
exit code. Hypothesis runs derandomised and without its example database, so every run draws the same examples
and writes nothing into the repository.

Which examples train, and how (456 examples in all):
- `test_drawn_overrides` (260 drawn examples, then the 18 explicit FOUND_OVERRIDES) and `test_drawn_yaml_files`
  (160 drawn, then the 10 explicit FOUND_FILES) run everything up to the training call: argument parsing, the
  preset and its `base:` chain, `--set` parsing and every config check. The training call,
  `jaxphase.driver.run_training`, is replaced by a counted stub (`_TrainingStub`), so these do NOT train: the
  stub checks what training needs of a config that passed (every float finite and within float32's range, every
  integer 32-bit (`total_steps` up to 2**62), the config read back from the run's config.yaml unchanged) and
  returns a result at once. Each test also asserts that both outcomes occur often (validated and refused).
- `test_edge_values_train_one_real_iteration` (2 examples) trains one real iteration each, on the tiny PPO config
  (pyflags-reach, network.hidden [4], 2 envs x 4 steps, total_steps one iteration, one chunk), with valid values
  at the edges of their ranges (the second on pyflags with 2 seeds).
- `test_problems_found_when_the_run_starts` (5 examples) calls the real training: configs whose problem shows
  only when the run builds its env or reads its files (a map file that is not a map, an entry point that does not
  import or is no env, a demonstrations file that is not one). Each exits 2 with one line before anything compiles.
- `test_your_envs_keyword_lists_reach_it_as_written` (1 example, no CLI) checks one of the bugs found.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import re
import typing
from pathlib import Path
from typing import Any, Callable

import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from jaxphase import cli
from jaxphase.config import TrainConfig, config_from_dict, config_to_dict

ROOT = Path(__file__).resolve().parents[1]
FLOAT32_MAX = 3.4028234663852886e38
METHODS = ("ppo", "temporal", "reward", "rnd", "her_demos", "sail")  # the built-in ones (a fixed draw order)
PRESETS = ("configs/pyflags/ppo_cpu.yaml", "configs/pyflags/temporal_cpu.yaml", "configs/pyflags/reward_cpu.yaml",
           "configs/pyflags/rnd_cpu.yaml", "configs/pyflags/her_demos_cpu.yaml", "configs/pyflags/sail_cpu.yaml",
           "configs/fetch-pick-and-place/reward_cpu.yaml", "configs/pyflags-reach/ppo.yaml",
           "pyflags/temporal_cpu.yaml")
# The tiny config: one iteration of 2 envs x 4 steps; what the YAML fuzz mutates and the real examples train.
TINY: dict[str, Any] = {
    "method": "ppo",
    "env": {"name": "pyflags-reach", "horizon": 16},
    "network": {"hidden": [4], "activation": "tanh", "shared": True},
    "ppo": {"total_steps": 8, "num_envs": 2, "unroll_length": 4, "num_minibatches": 1, "update_epochs": 1},
    "run": {"seed": 0, "seeds": 1, "chunk_iterations": 1, "checkpoint_every": 1},
}
FUZZ = settings(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])


def _catalogue() -> dict[str, tuple[Any, Any]]:
    """Every config key ("ppo.gamma", "method") -> (its type hint, its Rule or None)."""
    keys: dict[str, tuple[Any, Any]] = {}
    top = typing.get_type_hints(TrainConfig)
    for f in dataclasses.fields(TrainConfig):
        hint = top[f.name]
        if dataclasses.is_dataclass(hint):
            hints = typing.get_type_hints(hint)
            for g in dataclasses.fields(hint):
                keys[f"{f.name}.{g.name}"] = (hints[g.name], hint.RULES.get(g.name))
        else:
            keys[f.name] = (hint, TrainConfig.RULES.get(f.name))
    return keys


FIELDS = _catalogue()
KEYS = tuple(sorted(FIELDS))
SECTIONS = tuple(sorted({k.split(".", 1)[0] for k in KEYS if "." in k}))
TOP_NAMES = SECTIONS + ("method", "plugins", "base", "config")
# a section or top-level key named as such: "ppo:", "ppo.x", "method=", "base="
SECTION_WORD = re.compile(r"(?<![\w.])(?:%s)[.:=]" % "|".join(map(re.escape, TOP_NAMES)))
# whole-file problems: the message names the file (it starts the line) and says what is wrong with it
FILE_LEVEL = re.compile(r"^: (not valid YAML|expected a mapping of keys|not a text file|base\b)")

FLOAT_EDGES = (0.0, -0.0, 1.0, -1.0, 0.5, 1e-12, 1e-300, 5e-324, 1e38, 3.5e38, 1e300, 1.7976931348623157e308,
               math.nan, math.inf, -math.inf)
INT_EDGES = (0, 1, -1, 2, 7, 2**31 - 1, 2**31, -2**31, -2**31 - 1, 2**53, 2**62, 2**63, 2**64, 10**30, 10**400)
# --set texts that YAML reads in surprising ways (or refuses); none runs code: yaml.safe_load builds no objects
JUNK_TEXT = ("", " ", "nan", "NaN", ".nan", ".inf", "-.inf", "+.inf", "inf", "-inf", "1e400", "-1e400", "1e-400",
             "0x1F", "0o17", "017", "1_000", "1:30", "~", "null", "None", "yes", "no", "on", "off", "True", "[]", "{}",
             "[[]]", "[1, 2", "{a: 1", "*a", "&a [*a]", "&a {x: *a}", "2020-01-01", "2020-01-01 10:00:00",
             "!!binary aGVsbG8=", "!!python/name:os.system", "!!python/object/apply:os.getpid []", "'", '"',
             '"a\\0b"', "a\nb", "\t", "- 1\n- 2", "{1: 2, a: 3}", "{null: 1}", "[1, [2, [3, [4]]]]", "=", "==",
             "a=b", "ppo.gamma=0.5", "\u00e9", "\U0001F600", "__mapping__", "[__mapping__, [a, 1]]", "[[1, 2, 3]]",
             "[1, 2]", "[[[1], 2]]", "{[1]: 2}", "? [1]\n: 2", "-1", "-0", "1.", ".5", "1e5", "4.0", "[4.0]", "[0]",
             "[-1]", "[4, 1e400]", "[2147483648]", "[99999999999999999999]")
# plugin module names that import nothing new (fuzzing `plugins` must not run a module's code)
PLUGIN_ITEMS = ("", " ", ".relative", "..", "no_such_module_fuzz", "no_such_module_fuzz.sub", "1abc", "a b",
                "a\nb", "jaxphase.no_such_module", "tests/plugin_method.py", "jaxphase.config", 1, None, [1], {"a": 1})

SCALARS = st.one_of(st.none(), st.booleans(), st.integers(), st.sampled_from(INT_EDGES),
                    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(FLOAT_EDGES), st.text(max_size=12))
JUNK = st.recursive(SCALARS, lambda kids: st.one_of(
    st.lists(kids, max_size=4),
    st.dictionaries(st.one_of(st.text(max_size=8), st.integers(-3, 3), st.none(), st.booleans()), kids, max_size=4)),
    max_leaves=10)


def _render(value: Any) -> str:
    """`value` as the flow-style YAML text that `--set key=TEXT` reads back."""
    text = yaml.safe_dump(value, default_flow_style=True, allow_unicode=True, width=math.inf, sort_keys=False)
    return text.removesuffix("\n...\n").strip()


def _valid_value(key: str) -> st.SearchStrategy:
    """Values of the key's type, mostly inside (and some just outside) its range, so that many configs pass."""
    hint, rule = FIELDS[key]
    if key == "method":
        return st.sampled_from(METHODS)
    if key == "plugins":
        return st.one_of(st.just([]), st.lists(st.sampled_from(PLUGIN_ITEMS), max_size=3),
                         st.sampled_from(PLUGIN_ITEMS))
    if rule is not None and rule.choices is not None:
        return st.sampled_from(rule.choices())
    if hint is bool:
        return st.booleans()
    if hint is int:
        return st.one_of(st.integers(-3, 64), st.sampled_from((1, 2, 4, 8, 2**31 - 1)))
    if hint is float:
        return st.one_of(st.floats(-2.0, 2.0), st.sampled_from((0.0, 0.001, 0.1, 0.5, 0.99, 1.0, 1e6)))
    if hint is str:
        return st.sampled_from(("default", "", "x", "no/such/file.json", "no_such_module_fuzz:make"))
    if typing.get_origin(hint) is tuple:
        return st.lists(st.integers(-1, 8), max_size=3)
    return st.none()  # env.kwargs


def _override_text(data: st.DataObject) -> tuple[str, str]:
    """A drawn `--set` text and the key it names."""
    kind = data.draw(st.sampled_from(("field",) * 6 + ("typo", "deeper", "section", "text", "no-equals")), "kind")
    key = data.draw(st.sampled_from(KEYS), "key")
    if kind == "typo":
        i = data.draw(st.integers(0, len(key) - 1))
        key = data.draw(st.sampled_from((key[:i] + key[i + 1:], key[:i] + "x" + key[i:], key.upper(),
                                         key.replace(".", "_"), key.replace(".", ".."), "." + key, key + ".")))
    elif kind == "deeper":
        key = key + "." + data.draw(st.sampled_from(("x", "0", "kwargs", "name", "")))
    elif kind == "section":
        key = data.draw(st.sampled_from(SECTIONS + ("env.kwargs", "env.kwargs.a", "base", "plugins.x")))
    elif kind == "text":
        key = data.draw(st.text(max_size=16).filter(lambda k: k.split("=", 1)[0] != "plugins"), "text key")
    if kind == "no-equals":
        return key, key
    if key in FIELDS and key != "plugins" and data.draw(st.booleans(), "valid-typed"):
        value = _render(data.draw(_valid_value(key), "value"))
    elif key == "plugins":
        value = _render(data.draw(_valid_value(key), "plugins"))
    else:
        value = data.draw(st.one_of(st.sampled_from(JUNK_TEXT), JUNK.map(_render), st.text(max_size=12)), "junk")
    return key, f"{key}={value}"


class _TrainingStub:
    """Stands in for `jaxphase.driver.run_training` in the bulk: counts the configs that passed validation and
    checks what training needs of each, without training."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, cfg: TrainConfig, out: Any, **kwargs: Any) -> Any:
        from jaxphase.driver import RunResult

        self.calls += 1
        _check_trainable(cfg)
        return RunResult(Path(out), 1, cfg.steps_per_iteration, 0.0, 0.0, 0.0, Path(out) / "learning_curve.png", 0.0,
                         {"episode_return": [0.0] * cfg.run.seeds})


def _check_trainable(cfg: TrainConfig) -> None:
    """Every number of a validated config is one the jitted trainer takes, and the config survives the run's
    config.yaml (what --resume and `jaxphase eval` read back)."""
    for section in dataclasses.fields(cfg):
        value = getattr(cfg, section.name)
        leaves = ([(f"{section.name}.{f.name}", getattr(value, f.name)) for f in dataclasses.fields(value)]
                  if dataclasses.is_dataclass(value) else [(section.name, value)])
        for key, leaf in leaves:
            if key == "env.kwargs":  # your own env's keyword arguments: that env's business
                continue
            for x in leaf if isinstance(leaf, tuple) else (leaf,):
                if isinstance(x, float):
                    assert math.isfinite(x) and abs(x) <= FLOAT32_MAX, (key, x)
                elif isinstance(x, int) and not isinstance(x, bool):
                    limit = 2**62 if key.endswith("total_steps") else 2**31
                    assert -limit <= x < limit, (key, x)
    stored = yaml.safe_dump(config_to_dict(cfg), sort_keys=False)
    again = config_from_dict(yaml.safe_load(stored))
    assert yaml.safe_dump(config_to_dict(again), sort_keys=False) == stored


def _call(config: str, overrides: list[str], out: Path, joined: bool = True) -> tuple[int, str]:
    """`jaxphase train CONFIG --set ... --out OUT --quiet` in-process: (exit code, stderr)."""
    sets = [a for o in overrides for a in ((f"--set={o}",) if joined else ("--set", o))]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = cli.main(["train", config, *sets, "--out", str(out), "--quiet"])
        except SystemExit as exc:  # argparse's refusals
            code = exc.code
    return code, err.getvalue()


def _names_a_field(line: str, keys: list[str], config: str) -> bool:
    """The line names a config key, a section, `--set`, or (a whole-file problem) the file and what is wrong."""
    rest = line.split(config, 1)[1] if config in line else line
    return (any(len(k) >= 3 and (k in rest or repr(k) in rest) for k in keys)
            or any(k in rest for k in KEYS) or SECTION_WORD.search(rest) is not None or "--set" in rest
            or "unknown key " in rest or (config in line and FILE_LEVEL.search(rest) is not None))


def _check_outcome(code: int, err: str, trained: int, keys: list[str], config: str) -> str:
    """One example's verdict: "validated" (exit 0, the stub called once) or "refused" (exit 2, one named line)."""
    assert "Traceback" not in err, err
    if code == 0:
        assert trained == 1, err
        return "validated"
    assert code == 2, (code, err)
    assert trained == 0, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("jaxphase"), err
    assert _names_a_field(lines[0], keys, config), err
    return "refused"


@pytest.fixture
def stub(monkeypatch: pytest.MonkeyPatch) -> _TrainingStub:
    import jaxphase.driver

    fake = _TrainingStub()
    monkeypatch.setattr(jaxphase.driver, "run_training", fake)
    return fake


def _tiny_yaml(folder: Path) -> Path:
    """The tiny config as folder/tiny.yaml."""
    path = folder / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


# Explicit cases, each a traceback or a wrong outcome before the fixes in jaxphase/config.py; "drawn": the drawn
# examples found it, "read": found reading the code the strategies aim at (and confirmed through the CLI)
FOUND_OVERRIDES = [
    ["\x1e=1"],  # drawn: an unknown key with a record separator (str.splitlines breaks there): two lines
    ["ppo.gam\nma=1"],  # read: the same with a newline
    ["ppo.gamma=1" + "0" * 400],  # drawn: an integer too large for a float: float() raised OverflowError
    ["ppo.ent_coef=.inf"],  # drawn: inf passed `>= 0`; training then stopped on a non-finite loss (exit 1)
    ["ppo.vf_coef=1e39"],  # read: finite in Python, inf in float32: exit 1 as well
    ["temporal.threshold=.nan"],  # read: a float without a rule took NaN
    ["env.horizon=2147483648"],  # read: past int32: OverflowError from the jitted step, a traceback
    ["network.hidden=[2147483648]"],  # read: past int32: XLA aborted the whole process
    ["ppo.num_envs=99999999999999999999"],  # read: past int32
    ["temporal.window=2147483648"],  # read: past int32
    ["ppo={1: 2, a: 3}"],  # read: keys of mixed types: sorting the unknown keys raised TypeError
    ["plugins=['']"],  # read: importlib raised ValueError (empty module name)
    ["plugins=[.relative]"],  # read: importlib raised TypeError (a relative import without a package)
    ["env.entry_point=m:f", "env.kwargs=[1, 2]"],  # read: the pairs form without pairs: TypeError
    ["env.entry_point=m:f", "env.kwargs=[[[1], 2]]"],  # read: an unhashable keyword: TypeError
    ["env.entry_point=m:f", "env.kwargs={1: 2, a: 3}"],  # read: keywords of mixed types: sorting raised TypeError
    ["env.entry_point=m:f", "env.x=&a [*a]"],  # read: a keyword argument that contains itself: RecursionError
    ["ppo.gamma=" + "[" * 3000],  # read: nested too deeply for YAML's parser: RecursionError
]


def test_drawn_overrides(stub: _TrainingStub, tmp_path: Path) -> None:
    tiny = str(_tiny_yaml(tmp_path))
    out = tmp_path / "out"
    seen: dict[str, int] = {"validated": 0, "refused": 0}

    @settings(FUZZ, max_examples=260)
    @given(data=st.data())
    def run(data: st.DataObject) -> None:
        config = data.draw(st.sampled_from(PRESETS + (tiny,)), "config")
        drawn = [_override_text(data) for _ in range(data.draw(st.integers(0, 4), "count"))]
        joined = data.draw(st.booleans(), "--set=TEXT")
        before = stub.calls
        code, err = _call(config, [t for _, t in drawn], out, joined)
        seen[_check_outcome(code, err, stub.calls - before, [k for k, _ in drawn], config)] += 1

    run()
    for overrides in FOUND_OVERRIDES:
        before = stub.calls
        code, err = _call(tiny, overrides, out)
        keys = [o.split("=", 1)[0] for o in overrides]
        assert _check_outcome(code, err, stub.calls - before, keys, tiny) == "refused", (overrides, err)
    assert seen["validated"] >= 20 and seen["refused"] >= 100, seen  # both outcomes are exercised
    assert sum(seen.values()) >= 260


def _document(data: st.DataObject) -> tuple[str, bytes]:
    """A drawn config file: the tiny config with sections dropped, added or replaced by junk, or no config."""
    kind = data.draw(st.sampled_from(("mutated",) * 8 + ("junk", "text", "bytes")), "document")
    if kind == "junk":
        return kind, yaml.safe_dump(data.draw(JUNK, "junk document"), allow_unicode=True, sort_keys=False).encode()
    if kind == "text":
        alphabet = st.characters(blacklist_categories=("Cs",))
        return kind, data.draw(st.text(alphabet, max_size=60), "text").encode()
    if kind == "bytes":
        return kind, data.draw(st.binary(max_size=40), "bytes")
    raw: dict[Any, Any] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in TINY.items()}
    ops = data.draw(st.lists(st.sampled_from(("drop_section", "drop_key", "extra_top", "extra_key", "section_junk",
                                              "key_junk", "key_valid", "section_from_defaults", "base")),
                             min_size=1, max_size=4), "ops")
    for op in ops:
        sections = [s for s in raw if isinstance(raw[s], dict)]
        if op == "drop_section" and raw:
            raw.pop(data.draw(st.sampled_from(sorted(raw, key=str))))
        elif op == "drop_key" and sections:
            s = data.draw(st.sampled_from(sections))
            if raw[s]:
                raw[s].pop(data.draw(st.sampled_from(sorted(raw[s], key=str))))
        elif op == "extra_top":
            name = data.draw(st.one_of(st.text(max_size=10), st.sampled_from(("algo", "ppo2", "Env", "runs")),
                                       st.integers(-2, 2), st.none(), st.booleans()).filter(lambda k: k != "plugins"))
            raw[name] = data.draw(JUNK)
        elif op == "extra_key" and sections:
            s = data.draw(st.sampled_from(sections))
            raw[s][data.draw(st.one_of(st.text(max_size=10), st.integers(-2, 2), st.none()))] = data.draw(JUNK)
        elif op == "section_junk":
            raw[data.draw(st.sampled_from(SECTIONS))] = data.draw(st.one_of(JUNK, st.just([]), st.just(None)))
        elif op == "key_junk" and [s for s in sections if s in SECTIONS]:
            s = data.draw(st.sampled_from([s for s in sections if s in SECTIONS]))
            key = data.draw(st.sampled_from(sorted(k.split(".", 1)[1] for k in KEYS if k.startswith(s + "."))))
            raw[s][key] = data.draw(JUNK)
        elif op == "key_valid":
            key = data.draw(st.sampled_from(KEYS))
            section, _, name = key.partition(".")
            value = data.draw(_valid_value(key))
            if name and isinstance(raw.setdefault(section, {}), dict):
                raw[section][name] = value
            elif not name:
                raw[section] = value
        elif op == "section_from_defaults":  # a whole section written out, as config.yaml has it
            s = data.draw(st.sampled_from(SECTIONS))
            raw[s] = config_to_dict(getattr(TrainConfig(), s))
        elif op == "base":
            raw["base"] = data.draw(st.one_of(
                st.sampled_from(("", "tiny.yaml", "cfg.yaml", "no_such.yaml", ".", "/")),
                st.just(str(ROOT / "configs" / "pyflags-reach" / "ppo.yaml")),
                st.just(str(ROOT / "configs" / "pyflags" / "temporal_cpu.yaml")), JUNK))
    return kind, yaml.safe_dump(raw, allow_unicode=True, sort_keys=False).encode()


FOUND_FILES = [
    b"\xff\xfe not text",  # drawn: not UTF-8: reading the file raised UnicodeDecodeError
    b"base: \"no\\fsuch.yaml\"\n",  # drawn (a longer random run): a base path with a form feed: two lines
    b"ppo: {1: 2, a: 3}\n",  # read: keys of mixed types in a section: TypeError
    b"1: 2\nalgo: 3\n",  # read: ... and at the top
    b"ppo: &a {x: *a}\n",  # read: a section that contains itself: RecursionError
    b"env: {entry_point: 'm:f', 1: 2, a: 3}\n",  # read: your own env's keywords of mixed types: TypeError
    b'ppo: {"\\n": 1}\n',  # read: a key with a newline: two lines
    b"[" * 3000,  # read: nested too deeply for YAML's parser: RecursionError
    b"[]\n",  # read: a document that is no mapping but falsy (also 0, false) trained the default config
    b"0\n",
]


def test_your_envs_keyword_lists_reach_it_as_written() -> None:
    """read: a list keyword argument whose first item was the string "__mapping__" (the frozen form of a mapping
    then) reached your env as a mapping; lists and mappings stay apart, also through config.yaml."""
    cfg = config_from_dict({"env": {"entry_point": "m:f", "x": ["__mapping__", ["a", 1]], "y": {"b": [2]}}})
    assert cfg.env.kwargs_dict == {"x": ["__mapping__", ["a", 1]], "y": {"b": [2]}}
    again = config_from_dict(yaml.safe_load(yaml.safe_dump(config_to_dict(cfg))))
    assert again == cfg and hash(again) == hash(cfg)
    mapping = config_from_dict({"env": {"entry_point": "m:f", "y": {"b": [2]}}})
    pairs = config_from_dict({"env": {"entry_point": "m:f", "y": [["b", [2]]]}})
    assert mapping != pairs
    assert mapping.env.kwargs_dict == {"y": {"b": [2]}} and pairs.env.kwargs_dict == {"y": [["b", [2]]]}


def test_drawn_yaml_files(stub: _TrainingStub, tmp_path: Path) -> None:
    path = tmp_path / "cfg.yaml"
    out = tmp_path / "out"
    seen: dict[str, int] = {"validated": 0, "refused": 0}

    @settings(FUZZ, max_examples=160)
    @given(data=st.data())
    def run(data: st.DataObject) -> None:
        _, content = _document(data)
        path.write_bytes(content)
        drawn = [_override_text(data) for _ in range(data.draw(st.integers(0, 2), "count"))]
        before = stub.calls
        code, err = _call(str(path), [t for _, t in drawn], out)
        seen[_check_outcome(code, err, stub.calls - before, [k for k, _ in drawn], str(path))] += 1

    run()
    for content in FOUND_FILES:
        path.write_bytes(content)
        before = stub.calls
        code, err = _call(str(path), [], out)
        assert _check_outcome(code, err, stub.calls - before, [], str(path)) == "refused", (content, err)
    assert seen["validated"] >= 10 and seen["refused"] >= 60, seen
    assert sum(seen.values()) >= 160


EDGES = {  # two real runs: each compiles its own program (about 25-35 s on 2 cores)
    "low, on pyflags-reach": [
        "ppo.gamma=0", "ppo.gae_lambda=1", "ppo.ent_coef=0", "ppo.vf_coef=0", "ppo.clip_eps=1e-6",
        "ppo.learning_rate=1e-12", "ppo.max_grad_norm=1e-12", "network.init_log_std=-5", "run.seed=2147483647",
        "env.horizon=1", "ppo.total_steps=15"],  # 15 // 8: still one iteration
    "high, on pyflags with 2 seeds": [
        "ppo.gamma=1", "ppo.gae_lambda=0", "ppo.ent_coef=1e6", "ppo.vf_coef=1e6", "ppo.clip_eps=0.999999",
        "ppo.learning_rate=0.999999", "ppo.max_grad_norm=3.4e38", "network.init_log_std=2", "ppo.num_minibatches=8",
        "network.activation=relu", "network.shared=false", "ppo.normalize_advantage=false",
        "ppo.normalize_observations=false", "env.name=pyflags", "env.opponent_noise=1", "env.reload_steps=0",
        "env.respawn_min=1", "env.respawn_max=1", "env.horizon=3", "env.action_space=unit", "run.seeds=2",
        "run.keep_checkpoints=1", "temporal.threshold=-3.4e38", "env.kwargs={}"],
}


@pytest.mark.parametrize("edge", sorted(EDGES))
def test_edge_values_train_one_real_iteration(edge: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    code = cli.main(["train", str(_tiny_yaml(tmp_path)), *[f"--set={o}" for o in EDGES[edge]], "--out", str(out),
                     "--quiet"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "trained 8 env steps" in captured.out and (out / "metrics.csv").is_file()


def _map_not_json(folder: Path) -> list[str]:
    (folder / "map.txt").write_text("obstacles: none\n")
    return [f"env.map_file={folder / 'map.txt'}"]


def _map_wrong_schema(folder: Path) -> list[str]:
    (folder / "map.json").write_text('{"width": "wide", "height": 1, "obstacles": [], "players": [{}, {}]}')
    return [f"env.map_file={folder / 'map.json'}"]


def _demos_not_npz(folder: Path) -> list[str]:
    (folder / "demos.npz").write_text("not a zip")
    return ["method=reward", "env.name=pyflags", f"reward.demo_file={folder / 'demos.npz'}"]


STARTS: dict[str, tuple[Callable[[Path], list[str]], str]] = {
    "map file not JSON": (_map_not_json, "env.map_file"),
    "map of another schema": (_map_wrong_schema, "env.map_file"),
    "entry point that does not import": (lambda p: ["env.entry_point=no_such_module_fuzz:make"], "env.entry_point"),
    "entry point that is no env": (lambda p: ["env.entry_point=jaxphase.config:ConfigError"], "Brax-API"),
    "demonstrations file that is not one": (_demos_not_npz, "not a demonstrations file"),
}


@pytest.mark.parametrize("case", sorted(STARTS))
def test_problems_found_when_the_run_starts(case: str, tmp_path: Path) -> None:
    make, needle = STARTS[case]
    code, err = _call(str(_tiny_yaml(tmp_path)), make(tmp_path), tmp_path / "run")
    assert code == 2 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err
