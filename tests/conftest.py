"""Suite-wide setup that must happen before any test imports JAX.

Compile time is most of this suite's time on 2 cores (smoke-size programs run for milliseconds and compile for
seconds: 95% of the in-process time of test_temporal_phasing + test_reward_phasing, JAXPHASE_TEST_COMPILE_REPORT
below), so tests compile with LLVM at -O0 and without its expensive passes. Measured on 2026-12-25, the whole
suite on this 2-core machine (`make test`'s command, a fresh compilation cache): 1,779 s with the expensive passes
off alone, 1,120 s with -O0 as well; the execution-heavy tests barely moved (the 800k-step PPO test 48 s -> 51 s).

-O0 rounds some float32 results differently from the optimised program users run.
Properties of the optimised program itself (two different programs equal bit for bit) are marked
`@pytest.mark.full_opt`: such a test runs in a child pytest process that compiles as users do. So does the
800k-step PPO test, whose time is JAX execution (alone: 51 s in place, 44 s as a full_opt child). The
execution-heavy MJX batch child (fetch_support) drops the flags as well. The golden-metrics runs (tests/golden)
set these flags themselves, the ones their fixtures were written with.
`JAXPHASE_TEST_FULL_OPT=1` runs the whole suite at full optimisation.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

# the last: XLA:CPU's own compile-time preset (it skips HLO passes that buy run time with compile time): the backend
# compile of a float64 MJX program 1.3-1.7x faster, the PyFlags and PPO programs' unchanged
# (benchmarks/pilots/fast_compile_preset.py; docs/benchmarks.md, "XLA:CPU's FAST_COMPILE preset in the suite")
FAST_COMPILE_FLAGS = ("--xla_llvm_disable_expensive_passes=true", "--xla_backend_optimization_level=0",
                      "--xla_cpu_opt_preset=FAST_COMPILE")
FULL_OPT = os.environ.get("JAXPHASE_TEST_FULL_OPT") == "1"

if not FULL_OPT:
    _flags = os.environ.get("XLA_FLAGS", "").split()
    os.environ["XLA_FLAGS"] = " ".join(_flags + [f for f in FAST_COMPILE_FLAGS if f not in _flags])


def plain_env(environ: dict) -> dict:
    """`environ` for a child pytest run of its own: no xdist worker's variables."""
    return {k: v for k, v in environ.items() if not k.startswith("PYTEST_XDIST")}


def full_opt_env(environ: dict) -> dict:
    """`environ` for a child that compiles as users do: a plain run, the suite's fast-compile flags removed."""
    env = {**plain_env(environ), "JAXPHASE_TEST_FULL_OPT": "1"}
    flags = [f for f in env.pop("XLA_FLAGS", "").split() if f not in FAST_COMPILE_FLAGS]
    if flags:
        env["XLA_FLAGS"] = " ".join(flags)
    return env


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem):
    """A `full_opt` test, in a fast-compile suite, runs as one child pytest of its own node id."""
    if FULL_OPT or pyfuncitem.get_closest_marker("full_opt") is None:
        return None
    root = str(pyfuncitem.config.rootpath)
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           pyfuncitem.nodeid], cwd=root, env=full_opt_env(dict(os.environ)), capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, f"{pyfuncitem.nodeid} at full optimisation:\n{done.stdout[-4000:]}{done.stderr[-2000:]}"
    return True


# `JAXPHASE_TEST_COMPILE_REPORT=DIR`: each worker writes DIR/<worker>.tsv, one line a test: its wall seconds, its
# seconds spent tracing, lowering and compiling JAX programs in this process (child processes are not counted),
# its node id, then the CPU seconds of this process and of the child processes it waited for, to tell a
# compile-bound test from an execution-bound one, and where the suite's CPU goes, when trading size for time;
# last, how many programs it compiled and how many it loaded from JAX's persistent cache instead (in this
# process; both 0 where the cache is off), to tell which programs tests share.
_REPORT_DIR = os.environ.get("JAXPHASE_TEST_COMPILE_REPORT")
if _REPORT_DIR:
    import time

    _compile_s: dict[str, float] = {}
    _current = ["<collection>"]

    def _listen(event: str, duration: float, **_) -> None:
        if event.startswith("/jax/core/compile/"):
            _compile_s[_current[0]] = _compile_s.get(_current[0], 0.0) + duration

    _cache: dict[str, list[int]] = {}  # node -> [programs compiled, programs loaded from the persistent cache]

    def _count(event: str, **_) -> None:
        which = {"/jax/compilation_cache/cache_misses": 0, "/jax/compilation_cache/cache_hits": 1}.get(event)
        if which is not None:
            _cache.setdefault(_current[0], [0, 0])[which] += 1

    import jax.monitoring

    jax.monitoring.register_event_duration_secs_listener(_listen)
    jax.monitoring.register_event_listener(_count)
    _wall_s: dict[str, float] = {}

    import resource

    _cpu_s: dict[str, tuple[float, float]] = {}

    def _cpu(who: int) -> float:
        r = resource.getrusage(who)
        return r.ru_utime + r.ru_stime

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(item, nextitem):
        _current[0] = item.nodeid
        start, own, children = time.perf_counter(), _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN)
        yield
        _wall_s[item.nodeid] = time.perf_counter() - start
        _cpu_s[item.nodeid] = (_cpu(resource.RUSAGE_SELF) - own, _cpu(resource.RUSAGE_CHILDREN) - children)

    def pytest_sessionfinish(session):
        worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
        os.makedirs(_REPORT_DIR, exist_ok=True)
        with open(os.path.join(_REPORT_DIR, f"{worker}.tsv"), "w") as f:
            for node, wall in sorted(_wall_s.items(), key=lambda kv: -kv[1]):
                own, children = _cpu_s.get(node, (0.0, 0.0))
                compiled, loaded = _cache.get(node, (0, 0))
                f.write(f"{wall:.2f}\t{_compile_s.get(node, 0.0):.2f}\t{node}\t{own:.2f}\t{children:.2f}\t"
                        f"{compiled}\t{loaded}\n")
