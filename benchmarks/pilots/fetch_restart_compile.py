"""What does a restart of a Fetch MuJoCo C training run spend compiling, with the physics as an XLA FFI call
(the default since envs/host_ffi.py) against `jax.pure_callback` (`MujocoPhysics(call="callback")`)?

For each call, two fresh processes over one empty persistent-cache directory each build the trainer of
`--config` (default: PPO at smoke size on pick-and-place, MuJoCo C) and lower and compile one training
iteration; the first process compiles, the second should load the program from the cache with the FFI call
and compile it again with the callback. Prints each process's lower and compile seconds and the ratio of the
second process's compile to the first's, both calls side by side.

    python benchmarks/pilots/fetch_restart_compile.py [--config fetch-pick-and-place/ppo_smoke.yaml]

Numbers: docs/benchmarks.md, "The MuJoCo C programs cached (2026-12-25, third session)".
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CALLS = ("ffi", "callback")


def run_once(config: str, call: str) -> None:
    import jax

    from envs.fetch import physics
    from jaxphase import load_config, make_trainer

    init = physics.MujocoPhysics.__init__

    def with_call(self, *args, **kwargs):
        kwargs.setdefault("call", call)
        init(self, *args, **kwargs)

    physics.MujocoPhysics.__init__ = with_call
    cfg = load_config(config)
    trainer = make_trainer(cfg)
    state = trainer.init(jax.random.PRNGKey(0))
    step = jax.jit(trainer.iteration)
    start = time.perf_counter()
    lowered = step.lower(state)
    lowered_at = time.perf_counter()
    compiled = lowered.compile()
    compiled_at = time.perf_counter()
    _, metrics = compiled(state)
    print(json.dumps({"lower_s": lowered_at - start, "compile_s": compiled_at - lowered_at,
                      "loss": float(metrics["loss"])}))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="fetch-pick-and-place/ppo_smoke.yaml")
    args = parser.parse_args()
    results = {}
    for call in CALLS:
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "JAX_COMPILATION_CACHE_DIR": cache, "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}
            runs = []
            for _ in range(2):
                done = subprocess.run([sys.executable, __file__, "--once", args.config, call], env=env,
                                      capture_output=True, text=True)
                if done.returncode:
                    print(done.stderr[-3000:], file=sys.stderr)
                    return done.returncode
                runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
        results[call] = runs
        first, second = runs
        print(f"{call:8s}: first process lower {first['lower_s']:.2f} s, compile {first['compile_s']:.2f} s; "
              f"second process lower {second['lower_s']:.2f} s, compile {second['compile_s']:.2f} s "
              f"(second / first compile {second['compile_s'] / first['compile_s']:.2f}); "
              f"loss {first['loss']:.6g} / {second['loss']:.6g}")
    same = {r["loss"] for runs in results.values() for r in runs}
    print(f"the same first-iteration loss in all four processes: {len(same) == 1}")
    print(f"restart compile, callback / ffi: {results['callback'][1]['compile_s'] / results['ffi'][1]['compile_s']:.1f}x")
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["--once"]:
        run_once(sys.argv[2], sys.argv[3])
    else:
        sys.exit(main())
