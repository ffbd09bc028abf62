"""No import cycle in jaxphase/ (issue 39): the graph of every `import` and `from ... import` in the package,
function-local imports included (a local import hides a cycle from Python, not from this test), has no
strongly connected component of more than one module. And envs/ imports nothing of jaxphase."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _modules(package: str) -> dict[str, Path]:
    out = {}
    for path in (ROOT / package).rglob("*.py"):
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = path
    return out


def _target(name: str, modules: dict[str, Path]) -> str | None:
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph(package: str = "jaxphase") -> dict[str, set[str]]:
    """module -> the package's modules it imports anywhere in its file (a `from a import b` where b is a module
    counts as importing a.b)."""
    modules = _modules(package)
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, path in modules.items():
        here = module if path.name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = here.split(".")[: len(here.split(".")) - node.level + 1]
                    base = ".".join(parts + ([node.module] if node.module else []))
                names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for name in names:
                if name.split(".")[0] == package:
                    target = _target(name, modules)
                    if target and target != module:
                        graph[module].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan's algorithm, iterative)."""
    index, low, on_stack, stack, out, counter = {}, {}, set(), [], [], [0]

    def visit(root: str) -> None:
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter[0]
                    counter[0] += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    out.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return out


def test_the_cycle_finder_finds_a_cycle_and_only_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_sees_function_local_imports():
    graph = import_graph()
    assert "jaxphase.reward.demonstrations" in graph["jaxphase.runs"]  # imported inside run_demonstrations
    assert "jaxphase.onpolicy.train" in graph["jaxphase.runs"]


def test_jaxphase_has_no_import_cycle():
    assert cycles(import_graph()) == []


def test_envs_import_nothing_of_jaxphase():
    for path in (ROOT / "envs").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                assert not node.module.startswith("jaxphase"), path
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("jaxphase") for a in node.names), path


def test_the_ppo_primitives_sit_below_the_loop_and_the_registry():
    """jaxphase/ppo/ (losses, rollout, the plain-PPO algorithm) is what methods import: it imports neither the
    on-policy loop nor the method registry (only its own record imports the registry's type)."""
    graph = import_graph()
    above = {"jaxphase.onpolicy.train", "jaxphase.methods", "jaxphase.driver", "jaxphase.runs"}
    for module, targets in graph.items():
        if module.startswith("jaxphase.ppo"):
            assert not targets & above, (module, targets & above)
    assert "jaxphase.methods" in graph["jaxphase.onpolicy.train"]
