"""Method records: what the rest of jaxphase knows of a method, so that nothing outside the method's own
package compares `config.method` with a name.

Each method package registers one `MethodRecord` (`jaxphase/<package>/record.py`); a method of your own
registers its record in a module that the config names under `plugins:` (docs/extending.md). The config, the
driver, the sweep, `--init-from` and the reproductions read the record's fields.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any, Callable, Mapping

TRAINERS = ("on_policy", "off_policy")
# the packages of the built-in methods, each with a record.py that registers its records
BUILTIN = ("jaxphase.ppo.record", "jaxphase.temporal.record", "jaxphase.reward.record",
           "jaxphase.offpolicy.record", "jaxphase.rnd.record")


@dataclasses.dataclass(frozen=True)
class MethodRecord:
    """One method of `jaxphase train`.

    name: the value of `config.method` (one spelling: ppo, temporal, reward, rnd, her_demos, sail).
    display: how tables, figures and logs print the method ("TP", "HER + demos"); default: the name.
    build: on_policy: (cfg, raw_env, policy_fn, spec, demonstrations, demonstrator) -> jaxphase.algorithm.Algorithm,
      what the method adds to PPO's loop; off_policy: (cfg) -> the off-policy trainer.
    trainer: "on_policy" (PPO's loop, jaxphase.onpolicy.train) or "off_policy" (jaxphase.offpolicy.train).
    section: the config section the method reads (None: only the trainer's).
    needs_demonstrator: it plays or labels with the env's rule demonstrator (the config refuses an env without one).
    saves_demonstrations: it trains against recorded demonstrations, stored with the run (demonstrations.npz).
    phased: it has a phase beta (logged as `beta`, plotted beside the headline and kept in the summary).
    reports_demonstrator: the driver measures the demonstrator on the training protocol (the line to pass).
    intrinsic_value: its network has a second value head (RND's intrinsic return).
    carried_schedule: fields of its schedule state that `--init-from` carries from a run of the same method.
    sweepable: keys of its section that `jaxphase sweep` may vary inside one program (beside PPO's).
    log_metrics: metrics of its own that metrics.csv gets as columns (ours are jaxphase.logs.COLUMNS already).
    check: (cfg) -> None, the method's own config checks (raise jaxphase.config.ConfigError).
    check_init_from: (source cfg, this cfg) -> None or what differs, when `--init-from` carries its schedule.
    assumes: (cfg) -> "act-only" | "queryable rule" | "none": what a config of it needs of the demonstrator.
    options: constants its own builder reads (e.g. the off-policy loop's TD3 switch).
    """

    name: str
    build: Callable
    display: str = ""
    trainer: str = "on_policy"
    section: str | None = None
    needs_demonstrator: bool = False
    saves_demonstrations: bool = False
    phased: bool = False
    reports_demonstrator: bool = False
    intrinsic_value: bool = False
    carried_schedule: tuple[str, ...] = ()
    sweepable: tuple[str, ...] = ()
    log_metrics: tuple[str, ...] = ()
    check: Callable[[Any], None] | None = None
    check_init_from: Callable[[Any, Any], str | None] | None = None
    assumes: Callable[[Any], str] | None = None
    options: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.trainer not in TRAINERS:
            raise ValueError(f"MethodRecord({self.name!r}).trainer={self.trainer!r}: allowed values are {list(TRAINERS)}")
        if not self.name or not isinstance(self.name, str):
            raise ValueError(f"MethodRecord.name={self.name!r}: expected a non-empty string")
        if not self.display:
            object.__setattr__(self, "display", self.name)


_RECORDS: dict[str, MethodRecord] = {}
_loaded = False


def register(record: MethodRecord) -> MethodRecord:
    """Add a method (a second record of the same name replaces the first: a re-imported plugin)."""
    if not isinstance(record, MethodRecord):
        raise TypeError(f"register() takes a jaxphase.method_record.MethodRecord, got {type(record).__name__}")
    _RECORDS[record.name] = record
    return record


def _load_builtins() -> None:
    global _loaded
    if not _loaded:
        _loaded = True
        for module in BUILTIN:
            importlib.import_module(module)


def records() -> tuple[MethodRecord, ...]:
    _load_builtins()
    return tuple(_RECORDS.values())


def names() -> tuple[str, ...]:
    return tuple(r.name for r in records())


def get(name: str) -> MethodRecord:
    """The record of `name` (KeyError naming the registered methods)."""
    _load_builtins()
    if name not in _RECORDS:
        raise KeyError(f"method={name!r}: not a registered method; allowed: {', '.join(_RECORDS)}")
    return _RECORDS[name]


def display(name: str) -> str:
    """The name tables, figures and logs print for method `name` (its record's `display`)."""
    return get(name).display


def is_off_policy(name: str) -> bool:
    return get(name).trainer == "off_policy"
