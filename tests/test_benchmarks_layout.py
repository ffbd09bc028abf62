"""benchmarks/ organised (issue 40): no private imports from the package, every pilot in the index, no loose
script the index does not name, and the measurement subcommands' help and input errors, in-process and fast
(nothing here trains, steps an env or compiles a program)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from jaxphase.cli import main

ROOT = Path(__file__).resolve().parent.parent
PILOTS = ROOT / "benchmarks" / "pilots"
INDEX = PILOTS / "README.md"
MEASUREMENTS = ("startup", "devices", "mjx-trace", "demo-memory", "demonstrator")
OURS = ("jaxphase", "envs")


def _is_private(name: str) -> bool:
    """`_name`, not a dunder (`__version__`, `__init__`)."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _private_imports(source: str, package: str) -> list[str]:
    """`module.name` for each private name the module `source` (in `package`) imports from our packages,
    relative imports included."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                module = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] not in OURS:
                continue
            private = any(_is_private(p) for p in module.split("."))
            found += [f"{module}.{a.name}" for a in node.names if _is_private(a.name) or private]
        elif isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] in OURS
                      and any(_is_private(p) for p in a.name.split("."))]
    return found


def test_nothing_imports_a_private_name_of_the_package():
    files = sorted((ROOT / "benchmarks").rglob("*.py")) + sorted((ROOT / "jaxphase").rglob("*.py"))
    assert files
    bad = {}
    for f in files:
        names = _private_imports(f.read_text(), ".".join(f.relative_to(ROOT).parent.parts))
        if names:
            bad[str(f.relative_to(ROOT))] = names
    assert not bad, f"private names imported (make them public or move them): {bad}"


def test_the_private_import_check_sees_each_form():
    source = ("from jaxphase.bench.fetch import _actions, jax_rollout\nfrom .env import _action_table\n"
              "from . import _x\nimport envs._private\nfrom envs.fetch import rules\nfrom numpy import _core\n"
              "from jaxphase import __version__\n")
    assert _private_imports(source, "jaxphase.bench") == ["jaxphase.bench.fetch._actions",
                                                         "jaxphase.bench.env._action_table", "jaxphase.bench._x",
                                                         "envs._private"]


def _index_rows() -> list[str]:
    return [line for line in INDEX.read_text().splitlines() if line.startswith("| [")]


def test_every_pilot_is_in_the_index_and_every_indexed_pilot_exists():
    listed = {m.group(1) for row in _index_rows() if (m := re.match(r"\| \[([\w.]+\.py)\]\(\1\)", row))}
    on_disk = {p.name for p in PILOTS.glob("*.py")}
    assert on_disk, "benchmarks/pilots/ holds no script"
    assert on_disk - listed == set(), f"pilots missing from benchmarks/pilots/README.md: {sorted(on_disk - listed)}"
    assert listed - on_disk == set(), f"indexed pilots that do not exist: {sorted(listed - on_disk)}"
    for row in _index_rows():
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert len(cells) >= 5 and all(cells[:5]), f"an index row lacks a cell: {row}"
        name = re.match(r"\[([\w.]+)\]", cells[0]).group(1)
        assert f"benchmarks/pilots/{name}" in row, f"{name}: its command is not `python benchmarks/pilots/{name}`"
        assert re.match(r"(answered|superseded|tool)\b", cells[-1]), f"{name}: status {cells[-1]!r}"


def test_benchmarks_holds_no_loose_script_the_index_does_not_name():
    text = INDEX.read_text()
    loose = [p.name for p in (ROOT / "benchmarks").glob("*.py") if f"python benchmarks/{p.name}" not in text]
    assert loose == [], (f"scripts loose in benchmarks/: {loose}; a pilot goes to benchmarks/pilots/ (and its index), "
                         "a measurement a user may want becomes a `jaxphase bench` subcommand")


@pytest.mark.parametrize("name", MEASUREMENTS)
def test_each_measurement_subcommand_has_help_in_process(name, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["bench", name, "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: jaxphase bench {name}") and "--json" in out
    assert f"jaxphase bench {name}" in (INDEX.read_text() + (ROOT / "docs" / "benchmarks.md").read_text())


@pytest.mark.parametrize("argv, names", [
    (["bench", "demonstrator", "configs/pyflags/temporal_cpu.yaml", "--episodes", "1"], "--episodes"),
    (["bench", "devices", "--batching", "pmap"], "--batching"),
    (["bench", "devices", "--devices", "0"], "--devices"),
    (["bench", "startup", "--seeds", "0"], "--seeds"),
    (["bench", "mjx-trace", "slide"], "domain"),
    (["bench", "mjx-trace", "--cpu-devices", "0"], "--cpu-devices"),
    (["bench", "mjx-trace", "--precision", "float16"], "--precision"),
    (["bench", "demo-memory", "--seeds", "4", "x"], "--seeds"),
])
def test_a_bad_flag_is_one_line_naming_it_and_exit_2(argv, names, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and names in err


def test_a_bad_preset_is_refused_before_any_measurement(capsys):
    assert main(["bench", "startup", "configs/no/such.yaml"]) == 2
    assert "no/such.yaml" in capsys.readouterr().err
    assert main(["bench", "demo-memory", "configs/pyflags/temporal_cpu.yaml"]) == 2
    assert "method=temporal" in capsys.readouterr().err


def test_mjx_trace_and_scale_out_tables_from_their_children(monkeypatch):
    """The parents' side, with each child's JSON made up: rounds alternate the variants, medians and ratios."""
    from jaxphase.bench import mjx_trace, scale_out

    calls = []

    def fake_child(module, kwargs, env=None, timeout_s=900):
        calls.append((module, kwargs, env))
        if module == "jaxphase.bench.mjx_trace":
            slow = {"twice": 3.0, "once": 2.0, "shipped": 1.0}[kwargs["variant"]]
            return {"variant": kwargs["variant"], "trace_s": slow, "compile_s": 1.0, "steps_per_s": 100.0 / slow,
                    "checksum": 0.5, "devices": 2}
        return {"seeds": kwargs["seeds"], "init": kwargs["init"], "batching": kwargs["batching"],
                "devices": kwargs["devices"], "mesh": [kwargs["devices"], 1], "chunk_iterations": 2,
                "init_compile_s": 1.0, "init_run_s": 0.1, "chunk_compile_s": 2.0, "first_chunk_s": 1.0,
                "steady_chunk_s": 1.0 / kwargs["devices"], "startup_s": 3.1 + kwargs["seeds"] / 64,
                "sps": 1000.0 * kwargs["devices"], "seed_iterations_per_s": 1.0}

    monkeypatch.setattr(mjx_trace, "run_child", fake_child)
    monkeypatch.setattr(scale_out, "run_child", fake_child)
    result = mjx_trace.bench_mjx_trace("slide", 4, 2, repeats=2, cpu_devices=2, progress=None)
    assert [k["variant"] for _, k, _ in calls] == ["twice", "once", "shipped"] * 2
    assert calls[0][2] == {"JAXPHASE_CPU_DEVICES": "2"}
    table = mjx_trace.format_table(result)
    assert "shipped against twice: tracing x3.00 faster, trace + compile 4.0 -> 2.0 s (x2.00)" in table
    calls.clear()
    result = mjx_trace.bench_mjx_trace("slide", 4, 2, repeats=1, cpu_devices=2, progress=None, precision="float64")
    assert {k["precision"] for _, k, _ in calls} == {"float64"} and "MJX (float64 physics)" in mjx_trace.format_table(result)

    calls.clear()
    result = scale_out.bench_devices("configs/pyflags/temporal_cpu.yaml", devices=(1, 2), seeds=4,
                                     batchings=("vmap", "map"), progress=None)
    assert [(k["batching"], k["devices"]) for _, k, _ in calls] == [("vmap", 1), ("vmap", 2), ("map", 1), ("map", 2)]
    assert calls[1][2]["XLA_FLAGS"].endswith("--xla_force_host_platform_device_count=2")
    assert "--xla_force_host_platform_device_count" not in calls[0][2]["XLA_FLAGS"]
    assert "2 device(s): map / vmap env steps/s = 1.00x" in scale_out.format_devices(result)
    result = scale_out.bench_startup(seeds=(4, 64), inits=("vmap",), progress=None)
    assert "vmap: startup 64 seeds / 4 seeds = 1.30x" in scale_out.format_startup(result)
