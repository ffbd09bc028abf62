"""One measurement in a fresh Python process: no compile cache shared with the parent, and XLA flags (a forced
host-device count, `JAXPHASE_CPU_DEVICES`) set before JAX starts there.

The parent calls `run_child(module, kwargs, env)`: it runs `python -m <module> '<kwargs as JSON>'`, whose
`__main__` block is `child_main(measure)`; the child prints `measure(**kwargs)` as its last stdout line, one
JSON object, and the parent returns it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import Callable, Mapping


class ChildError(RuntimeError):
    """A measurement's process failed or timed out; the message is one line."""


def run_child(module: str, kwargs: dict, env: Mapping[str, str] | None = None, timeout_s: float = 900) -> dict:
    """`measure(**kwargs)` of `module`, run in a fresh process with `env` added to this one's environment."""
    full = {**os.environ, **(env or {})}
    cmd = [sys.executable, "-m", module, json.dumps(kwargs)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, env=full, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise ChildError(f"{module} {kwargs}: timed out after {timeout_s:.0f} s") from None
    if done.returncode:
        tail = [line for line in done.stderr.strip().splitlines() if line.strip()]
        raise ChildError(f"{module} {kwargs}: exit {done.returncode}: {tail[-1] if tail else 'no stderr'}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def child_main(measure: Callable[..., dict]) -> None:
    """The child's side: `measure(**json.loads(sys.argv[1]))` printed as one JSON line."""
    print(json.dumps(measure(**json.loads(sys.argv[1]))), flush=True)
