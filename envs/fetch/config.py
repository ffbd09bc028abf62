"""Fetch env configuration (validated at construction, errors name the field and the allowed values)."""

from __future__ import annotations

import dataclasses
import numbers

from envs.fetch.model import TASKS

BACKENDS = ("auto", "mujoco", "mjx")
REWARD_FORMS = ("gymnasium", "paper")
MJX_PRECISIONS = ("auto", "float32", "float64")


@dataclasses.dataclass(frozen=True)
class FetchConfig:
    """task: "pick-and-place" | "slide"; backend: "auto" (MuJoCo C on CPU, MJX on an accelerator), "mujoco"
    or "mjx"; reward_form: "gymnasium" (-1/0) or "paper" (0/1); horizon: steps per episode (gymnasium: 50);
    mjx_chunk: envs per MJX chunk under vmap; threads: MuJoCo C threads (0 = one per core);
    mjx_c_equality: MJX steps with MuJoCo C's equality reference acceleration (`envs.fetch.mjx_step`, the
    default); False runs plain `mjx.step`, which drifts from C by mm (kept for comparison and benchmarks);
    mjx_devices: local JAX devices the MJX batch is split over (0 = auto: on CPU all local devices, which is
    one unless JAXPHASE_CPU_DEVICES=N splits the CPU, see `envs.fetch.xla_flags`; on an accelerator one);
    mjx_precision: the arithmetic of MJX's physics inside an env step, "float32", "float64" or "auto" (float64
    on CPU, where it costs about 10-16% of MJX's speed and Slide's success rate needs it; float32 on an accelerator);
    the state is float32 between env steps either way, as with the MuJoCo C backend (docs/fetch.md)."""

    task: str = "pick-and-place"
    backend: str = "auto"
    reward_form: str = "gymnasium"
    horizon: int = 50
    mjx_chunk: int = 64
    threads: int = 0
    mjx_c_equality: bool = True
    mjx_devices: int = 0
    mjx_precision: str = "auto"

    def __post_init__(self):
        if self.task not in TASKS:
            raise ValueError(f"fetch task={self.task!r}: allowed values are {sorted(TASKS)}")
        if self.backend not in BACKENDS:
            raise ValueError(f"fetch backend={self.backend!r}: allowed values are {list(BACKENDS)}")
        if self.reward_form not in REWARD_FORMS:
            raise ValueError(f"fetch reward_form={self.reward_form!r}: allowed values are {list(REWARD_FORMS)}")
        for name in ("horizon", "mjx_chunk"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"fetch {name}={getattr(self, name)!r}: must be an integer >= 1")
        if not isinstance(self.mjx_c_equality, bool):
            raise ValueError(f"fetch mjx_c_equality={self.mjx_c_equality!r}: allowed values are [True, False]")
        d = self.mjx_devices
        if isinstance(d, bool) or not isinstance(d, numbers.Integral) or d < 0:
            raise ValueError(f"fetch mjx_devices={d!r}: allowed values are integers >= 0 (0 = auto: every local "
                             "device on CPU, one on an accelerator)")
        if self.mjx_precision not in MJX_PRECISIONS:
            raise ValueError(f"fetch mjx_precision={self.mjx_precision!r}: allowed values are {list(MJX_PRECISIONS)}")
        if int(self.threads) < 0:
            raise ValueError(f"fetch threads={self.threads!r}: must be >= 0 (0 = one per core)")
