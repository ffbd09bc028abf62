"""The `jaxphase` command line: play, train, sweep, eval, reproduce and bench (speed measurements)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit code 2 (no usage dump, never a traceback)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _int_in(low: int, high: int | None = None):
    """An argparse type: an integer in [low, high) (no upper bound when high is None)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid integer {text!r}") from None
        if value < low or (high is not None and value >= high):
            bound = f">= {low}" if high is None else f"in [{low}, {high})"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {value}")
        return value

    return parse


_positive_int = _int_in(1)
_non_negative_int = _int_in(0)
_seed = _int_in(0, 2**32)


def _video_path(text: str) -> str:
    if not text.lower().endswith((".mp4", ".gif")):
        raise argparse.ArgumentTypeError(f"{text!r}: the file name must end in .mp4 or .gif")
    return text


def _probability(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {value}")
    return value


def _deprecation(what: str, instead: str) -> None:
    """The one line on stderr that an old spelling prints (it keeps working for one release)."""
    print(f"jaxphase: warning: {what} is deprecated (gone in the next release); use {instead}", file=sys.stderr)


class _DeprecatedFlag(argparse.Action):
    """An old flag name kept for one release: stores into the new flag's dest, with a deprecation line."""

    def __init__(self, option_strings, dest, instead: str, **kwargs):
        self.instead = instead
        kwargs.setdefault("default", argparse.SUPPRESS)
        kwargs.setdefault("help", argparse.SUPPRESS)
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        _deprecation(option_string, self.instead)
        setattr(namespace, self.dest, values)


def _renamed(flag: str, old: dict[str, str]):
    """An argparse type: the value as given, or the new name of an old one (with a deprecation line); argparse's
    `choices` then checks it."""

    def parse(text: str) -> str:
        if text in old:
            _deprecation(f"{flag} {text}", f"{flag} {old[text]}")
            return old[text]
        return text

    return parse


FETCH_ENVS = ("fetch-pick-and-place", "fetch-slide")
OLD_FETCH_NAMES = {"pick-and-place": "fetch-pick-and-place", "slide": "fetch-slide"}  # deprecated spellings
# reproduce: the flags each experiment takes beyond --seeds, --out, --results, --force, --resume, --eval-episodes
# and --quiet, and its scales; any other given flag is an error naming the experiments that take it
REPRODUCE_FLAGS = {"pyflags-temporal": ("--rows",), "fetch-reward": ("--env", "--steps", "--rows"),
                   "fetch-temporal": ("--env", "--steps")}
REPRODUCE_SCALES = {"pyflags-temporal": ("cpu", "paper", "smoke", "demo"), "fetch-reward": ("cpu", "paper", "smoke"),
                    "fetch-temporal": ("cpu", "smoke")}
BENCH_SWEEP_PRESET = "configs/pyflags/temporal_cpu.yaml"  # `bench sweep` without a config


def build_parser() -> argparse.ArgumentParser:
    from jaxphase import __version__

    parser = _Parser(prog="jaxphase", description="Task phasing in JAX.")
    parser.add_argument("--version", action="version", version=f"jaxphase {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    play = sub.add_parser("play", help="play one PyFlags match and print the score")
    play.add_argument("--blue", choices=["rules", "random"], default="rules",
                      help="blue's policy: the rule player (mirrored red) or uniform random actions")
    play.add_argument("--horizon", type=_positive_int, default=2000, help="the match's length in env steps "
                                                                          "(default 2000)")
    play.add_argument("--steps", dest="horizon", type=_positive_int, action=_DeprecatedFlag, instead="--horizon")
    play.add_argument("--seed", type=_seed, default=0)
    play.add_argument("--eps", type=_probability, default=0.0,
                      help="demonstrator noise of the blue rule player (default 0: deterministic)")
    play.add_argument("--video", type=_video_path, default=None, help="write the match to this .mp4 or .gif")
    play.add_argument("--frame-skip", type=_positive_int, default=4, help="steps per video frame (default 4)")

    train = sub.add_parser("train", help="train with a YAML preset from configs/")
    train.add_argument("config", help="a preset, e.g. configs/pyflags/ppo.yaml")
    train.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                       help="override a config key, e.g. --set ppo.learning_rate=1e-4 (repeatable)")
    train.add_argument("--seeds", type=_positive_int, default=None, help="independent seeds trained as one vmap")
    train.add_argument("--out", default=None, help="run directory (default runs/<preset name>)")
    train.add_argument("--resume", action="store_true", help="continue from the newest valid checkpoint in --out")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.add_argument("--devices", type=_non_negative_int, default=None, metavar="N",
                       help="JAX devices to split the seeds (then each seed's envs) over; 0 = all (default: "
                            "run.devices). On a CPU, N > 1 first splits it into N host devices")
    train.add_argument("--init-from", default=None, metavar="RUN_DIR",
                       help="start from another run's newest train state (parameters, optimiser, observation "
                            "statistics, discriminator) with this config's schedule, e.g. a `jaxphase pretrain` "
                            "warm start or an earlier stage of a chain")

    pre = sub.add_parser("pretrain", help="warm start on the demonstrations (behaviour cloning + value "
                                          "pretraining) into a run directory for `train --init-from`")
    pre.add_argument("config", help="a preset with a pretrain: block or --set pretrain.bc_steps=..., e.g. "
                                    "configs/fetch-pick-and-place/reward_warm_cpu.yaml")
    pre.add_argument("--out", required=True, help="the run directory to write")
    pre.add_argument("--seeds", type=_positive_int, default=None, help="independent warm starts (one per seed)")
    pre.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    pre.add_argument("--quiet", action="store_true", help="no progress output")

    sw = sub.add_parser("sweep", help="train a grid of hyperparameters x seeds as one program (nested vmap): "
                                      "one CSV and one figure")
    sw.add_argument("config", help="a preset, e.g. configs/pyflags/temporal_cpu.yaml (method ppo, temporal, reward or rnd)")
    sw.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="a swept key and its values, e.g. --grid ppo.learning_rate=1e-4,3e-4 (repeatable: the grid "
                         "is the product); float keys read inside jit only (docs/scale-out.md lists them)")
    sw.add_argument("--seeds", type=_positive_int, default=None, help="seeds per point (default: run.seeds)")
    sw.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a config key for every point (repeatable)")
    sw.add_argument("--out", default=None, help="directory for config.yaml, sweep.csv, sweep.png, sweep.json "
                                                "(default runs/sweep-<preset name>)")
    sw.add_argument("--resume", action="store_true", help="continue the sweep in --out from its newest checkpoint "
                                                          "(the same config, --set, --seeds and --grid)")
    sw.add_argument("--quiet", action="store_true", help="no progress output")

    ev = sub.add_parser("eval", help="play episodes with a trained policy and print the score")
    ev.add_argument("run", help="a run directory written by `jaxphase train`")
    ev.add_argument("--episodes", type=_positive_int, default=8)
    ev.add_argument("--seed", type=_seed, default=0)
    ev.add_argument("--video", type=_video_path, default=None, help="record the first episode")
    ev.add_argument("--sample", action="store_true",
                    help="sample the actions as in training (default: the policy's most likely action)")

    rep = sub.add_parser("reproduce", help="train the paper's comparisons and write their figure and JSON summary")
    rep.add_argument("experiment", choices=["pyflags-temporal", "fetch-reward", "fetch-temporal"],
                     help="pyflags-temporal: what the curriculum adds, rows by what they assume of the demonstrator "
                          "(--rows all: also Figures A.2, A.3's variants and ablations); "
                          "fetch-reward: Figures A.4 / A.5 (reward phasing V1, V2 vs PPO on the sparse reward); "
                          "fetch-temporal: TP V1 on Fetch from scratch against PPO (the paper left it empty)")
    rep.add_argument("--env", type=_renamed("--env", OLD_FETCH_NAMES), choices=FETCH_ENVS, default=None,
                     help="fetch-reward and fetch-temporal: the Fetch env (default fetch-pick-and-place)")
    rep.add_argument("--scale", choices=["cpu", "paper", "smoke", "demo"], default="cpu",
                     help="cpu (default): the *_cpu.yaml presets (fetch-reward: under 90 minutes on 2 cores at "
                          "--steps' default); paper (pyflags-temporal, fetch-reward): the appendix's settings; smoke: "
                          "seconds, checks the pipeline only; demo (pyflags-temporal): TP V1 against PPO in a few "
                          "minutes, what `make run` shows")
    rep.add_argument("--seeds", type=_positive_int, default=None,
                     help="seeds per method, trained as one vmap (default 4 for pyflags-temporal, 2 at its demo "
                          "scale and for the Fetch experiments)")
    rep.add_argument("--out", default=None, help="run directory (default runs/reproduce-<experiment>[-<task>]-<scale>)")
    rep.add_argument("--results", default=None,
                     help="where the figure, JSON and table go (default: --out, under runs/); name docs/results to "
                          "update the committed results (with --force: a committed file is never overwritten "
                          "without it)")
    rep.add_argument("--force", action="store_true", help="overwrite result files committed to git")
    rep.add_argument("--resume", action="store_true", help="continue the methods' runs from their checkpoints")
    rep.add_argument("--eval-episodes", type=_positive_int, default=None,
                     help="pyflags-temporal: episodes per seed for the final policy (default 256; the demonstrator "
                          "gets 4x); fetch-reward: the rule player's episodes (default 512); fetch-temporal: episodes "
                          "per seed for the policy alone (default 256; the demonstrators get 16x)")
    rep.add_argument("--steps", type=_positive_int, default=None,
                     help="fetch-reward and fetch-temporal: the on-policy rows' env steps per seed (fetch-reward: "
                          "the authors' chain splits them into its stages, HER + demos and SAIL keep their presets'; "
                          "default 307200 at --scale cpu, the presets' otherwise)")
    rep.add_argument("--rows", default=None, metavar="A,B",
                     help="pyflags-temporal and fetch-reward: the rows to train, comma-separated, or all. "
                          "fetch-reward: RP V1, RP V2, "
                          "'PPO (warm start)', 'RP V1 appendix', PPO, \"authors' chain\" (these six by default), "
                          "'HER + demos', SAIL, RND; the warm start, 'BC + DAgger (warm start)' and BC always. "
                          "pyflags-temporal: by default at cpu scale the rows by what they assume ('TP act-only', "
                          "'BC then PPO', 'TP V1 appendix', 'TP V1', 'PPO + BC', DAgger, PPO, RND, 'TP V1 anneal', "
                          "'PPO + BC anneal', 'TP V1 filtered BC', 'PPO + filtered BC'); all adds TP V2, TP V3, "
                          "'TP V1 authors', 'TP no IS', 'TP fixed step', 'HER + demos', SAIL; the demonstrator and the "
                          "clean rule player always")
    rep.add_argument("--quiet", action="store_true", help="no progress output")

    demos = sub.add_parser("demos", help="collect reward phasing's demonstrations (the rule player) into an .npz")
    demos.add_argument("config", help="a preset with the env and reward.demo_* settings, e.g. "
                                      "configs/fetch-pick-and-place/reward.yaml")
    demos.add_argument("--out", required=True, help="the .npz to write (then: --set reward.demo_file=<it>)")
    demos.add_argument("--episodes", type=_positive_int, default=None, help="default: reward.demo_episodes")
    demos.add_argument("--seed", type=_seed, default=0)
    demos.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    bench = sub.add_parser("bench", help="measurements: speed, startup, memory, the demonstrator's score (ours and "
                                         "the alternative side by side; docs/benchmarks.md)")
    bench_sub = bench.add_subparsers(dest="bench", required=True, parser_class=_Parser)
    env = bench_sub.add_parser("env", help="env steps per second: JAX simulator vs the reference env")
    env.add_argument("domain", choices=["pyflags", "fetch-pick-and-place", "fetch-slide"])
    env.add_argument("--batches", type=_positive_int, nargs="+", default=None,
                     help="batch sizes (default: 1 256 4096 16384 for pyflags, 64 256 1024 for fetch)")
    env.add_argument("--scan-steps", type=_positive_int, default=None,
                     help="steps each env of a batch takes per timed call, the lax.scan length (default 1000 for "
                          "pyflags, 20 for fetch)")
    env.add_argument("--steps", dest="scan_steps", type=_positive_int, action=_DeprecatedFlag, instead="--scan-steps")
    env.add_argument("--repeats", type=_positive_int, default=None,
                     help="timed runs per batch after a warm-up; the median is kept (default 3, fetch 2)")
    env.add_argument("--reference-steps", type=_positive_int, default=None,
                     help="steps of the reference env (default 3000 for pyflags, 2000 for fetch)")
    env.add_argument("--backends", nargs="+", choices=["mujoco", "mjx", "mjx-1dev", "mjx-plain", "mjx-f32"],
                     default=["mujoco", "mjx", "mjx-1dev"],
                     help="fetch only: physics backends to measure (mjx: the batch split over all local JAX "
                          "devices, on CPU the --cpu-devices; mjx-1dev: on one device; mjx-plain: plain "
                          "mjx.step, without MuJoCo C's equality term; mjx-f32: mjx with the physics in "
                          "float32, where mjx on CPU steps it in float64)")
    env.add_argument("--cpu-devices", type=_positive_int, default=None,
                     help="fetch MJX on CPU: JAX devices the CPU is split into (default: JAXPHASE_CPU_DEVICES, "
                          "else one per core; 1 = unsplit)")
    env.add_argument("--profile", action="store_true",
                     help="pyflags only: also time env.step built up part by part (physics, collisions, rules, "
                          "observation) at the largest --batches size")
    env.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ppo = bench_sub.add_parser("ppo", help="PPO steps/s and return: ours vs Brax's PPO vs SB3 (if installed)")
    ppo.add_argument("--steps", type=_positive_int, default=204_800,
                     help="env steps per seed (one seed) for each trainer (default 204800)")
    ppo.add_argument("--sb3-steps", type=_positive_int, default=None, help="SB3's budget (default: --steps)")
    ppo.add_argument("--rounds", type=_positive_int, default=1,
                     help="ours and Brax trained this many times in turns; ours / Brax is the median of the paired "
                          "ratios (default 1)")
    ppo.add_argument("--horizon", type=_positive_int, default=512, help="episode length in env steps (default 512)")
    ppo.add_argument("--hidden", type=_positive_int, nargs="+", default=[64, 64])
    ppo.add_argument("--env", choices=["pyflags", "pyflags-reach", "both"], default="both",
                     help="pyflags (against the rule player), pyflags-reach (alone, where every trainer learns) or both")
    ppo.add_argument("--task", dest="env", choices=["pyflags", "pyflags-reach", "both"], action=_DeprecatedFlag,
                     instead="--env")
    ppo.add_argument("--profile", action="store_true",
                     help="only our PPO: one iteration split into phases (env step, policy forward, critic + GAE, "
                          "normalisation, SGD), each timed alone, with GFLOP/s against the measured matmul peak")
    ppo.add_argument("--repeats", type=_positive_int, default=20, help="--profile: timed runs per phase (median; "
                                                                        "default 20)")
    ppo.add_argument("--json", action="store_true")
    bsw = bench_sub.add_parser("sweep", help="a 16-point x 4-seed sweep against one 64-seed run of the same preset "
                                             "(env steps/s, compile apart)")
    bsw.add_argument("config", nargs="?", default=None, help=f"the preset (default {BENCH_SWEEP_PRESET})")
    bsw.add_argument("--config", dest="config_flag", action=_DeprecatedFlag, instead="the positional config")
    bsw.add_argument("--points", type=_positive_int, default=16, help="grid points (default 16)")
    bsw.add_argument("--seeds", type=_positive_int, default=4, help="seeds per point (default 4; the single run "
                                                                    "gets points x seeds)")
    bsw.add_argument("--chunks", type=_positive_int, default=3, help="timed chunks of each, after a warm-up (default 3)")
    bsw.add_argument("--chunk-iterations", type=_positive_int, default=1, help="iterations per chunk (default 1)")
    bsw.add_argument("--json", action="store_true")
    from jaxphase.bench.offpolicy import steps_arg as _offpolicy_steps

    sbh = bench_sub.add_parser("sb3-her", help="SB3's DDPG + HerReplayBuffer on our FetchPickAndPlace against on "
                                               "gymnasium-robotics' FetchPickAndPlace-v4 (steps/s, side by side)")
    sbh.add_argument("--steps", type=_positive_int, default=3000,
                     help="env steps per seed (one seed) on each env (default 3000)")
    sbh.add_argument("--json", action="store_true")
    off = bench_sub.add_parser("offpolicy", help="DDPG + HER on FetchPickAndPlace: ours vs SB3's HerReplayBuffer "
                                                 "(steps/s, success at equal steps)")
    off.add_argument("--steps", type=_offpolicy_steps, default=10_000,
                     help="env steps per seed (one seed) for each trainer, a multiple of 100 (2 episodes x 50 "
                          "steps), >= 200 (default 10000)")
    off.add_argument("--no-profile", dest="profile", action="store_false",
                     help="skip the time split (ours with 1 update per cycle, SB3's updates timed, matmul peaks)")
    off.add_argument("--json", action="store_true")
    from jaxphase.bench.demo_memory import PRESET as _demo_memory_preset
    from jaxphase.bench.scale_out import BATCHINGS, INITS, PRESET as _scale_out_preset

    bst = bench_sub.add_parser("startup", help="the driver's startup (compiles, first chunk) against seed count, "
                                               "each in a fresh process")
    bdv = bench_sub.add_parser("devices", help="the driver's env steps/s against host-device count, each in a fresh "
                                               "process")
    for p in (bst, bdv):
        p.add_argument("config", nargs="?", default=_scale_out_preset, help=f"the preset (default {_scale_out_preset})")
        p.add_argument("--chunk-iterations", type=_positive_int, default=2, help="iterations per chunk (default 2)")
        p.add_argument("--chunks", type=_positive_int, default=3, help="chunks run, the first with its compile "
                                                                      "(default 3)")
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
        p.add_argument("--json", action="store_true")
    bst.add_argument("--seeds", type=_positive_int, nargs="+", default=[4, 64], help="seed counts (default 4 64)")
    bst.add_argument("--init", nargs="+", choices=INITS, default=list(INITS),
                     help="how the seeds are initialised: map (sequential lax.map), vmap (default: both)")
    bdv.add_argument("--devices", type=_positive_int, nargs="+", default=[1, 2, 4],
                     help="host-device counts (default 1 2 4)")
    bdv.add_argument("--seeds", type=_positive_int, default=64, help="seeds (default 64)")
    bdv.add_argument("--init", choices=INITS, default="vmap", help="seed initialisation (default vmap)")
    bdv.add_argument("--batching", nargs="+", choices=BATCHINGS, default=["vmap"],
                     help="run.seed_batching layouts to measure (default vmap)")
    bmt = bench_sub.add_parser("mjx-trace", help="Fetch MJX step program: trace, compile and steps/s, shipped vs the "
                                                 "two older tracings, each in a fresh process")
    bmt.add_argument("domain", nargs="?", choices=["fetch-slide", "fetch-pick-and-place"], default="fetch-slide")
    bmt.add_argument("--batch", type=_positive_int, default=64, help="envs stepped together (default 64)")
    bmt.add_argument("--scan-steps", type=_positive_int, default=10, help="lax.scan length of the rollout (default 10)")
    bmt.add_argument("--repeats", type=_positive_int, default=2, help="rounds of the three variants (default 2)")
    bmt.add_argument("--cpu-devices", type=_positive_int, default=None,
                     help="JAX devices the CPU is split into (default: JAXPHASE_CPU_DEVICES, else one per core)")
    bmt.add_argument("--precision", choices=["float32", "float64"], default="float32",
                     help="MJX physics precision (default float32; float64 is the CPU default of the env)")
    bmt.add_argument("--json", action="store_true")
    bdm = bench_sub.add_parser("demo-memory", help="reward phasing's demonstrations in memory: shared across seeds "
                                                   "vs a copy per seed (XLA's memory analysis)")
    bdm.add_argument("config", nargs="?", default=_demo_memory_preset,
                     help=f"a reward-phasing preset (default {_demo_memory_preset})")
    bdm.add_argument("--seeds", type=_positive_int, nargs="+", default=[1, 2, 4], help="seed counts (default 1 2 4)")
    bdm.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    bdm.add_argument("--json", action="store_true")
    bdo = bench_sub.add_parser("demonstrator", help="a preset's noisy demonstrator vs the clean rule: episode score on "
                                                    "its protocol (what sets temporal.threshold)")
    bdo.add_argument("configs", nargs="+", metavar="config", help="presets")
    bdo.add_argument("--episodes", type=_int_in(2), default=512, help="episodes per player (default 512)")
    bdo.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    bdo.add_argument("--json", action="store_true")
    return parser


def _split_cpu_for_mjx(requested: int | None) -> None:
    """One JAX device per core for the MJX bench (`--cpu-devices`, else JAXPHASE_CPU_DEVICES, else the cores
    this process may use), set before `envs.fetch` starts JAX; a note on stderr when it cannot be applied."""
    import os

    if requested is not None or "JAXPHASE_CPU_DEVICES" not in os.environ:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        os.environ["JAXPHASE_CPU_DEVICES"] = str(requested or cores)
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            import envs.fetch  # noqa: F401  (applies JAXPHASE_CPU_DEVICES if JAX has not started)
        except ValueError as e:  # a bad JAXPHASE_CPU_DEVICES
            print(f"jaxphase bench env: error: {e}", file=sys.stderr)
            sys.exit(2)
        from envs.fetch import xla_flags

        applied = xla_flags.request_cpu_devices(int(os.environ["JAXPHASE_CPU_DEVICES"]), "--cpu-devices")
    if not applied or any("JAXPHASE_CPU_DEVICES" in str(w.message) for w in caught):
        print(f"note: could not split the CPU into {os.environ['JAXPHASE_CPU_DEVICES']} JAX devices (XLA_FLAGS "
              "sets another count, or JAX started already); MJX runs on the devices there are", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "play":
        from jaxphase.play import play

        result = play(blue=args.blue, steps=args.horizon, seed=args.seed, eps=args.eps, video=args.video,
                      frame_skip=args.frame_skip)
        print(result.summary())
        return 0
    if args.command == "train":
        return _train(args)
    if args.command == "eval":
        return _eval(args)
    if args.command == "reproduce":
        return _reproduce(args)
    if args.command == "demos":
        return _demos(args)
    if args.command == "pretrain":
        return _pretrain(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "bench" and args.bench == "sweep":
        from jaxphase.bench.sweep import bench_sweep, format_table as sweep_table
        from jaxphase.config import ConfigError

        if args.config is not None and getattr(args, "config_flag", None) is not None:
            return _fail("bench sweep: the preset given twice (positional config and --config, its deprecated "
                         "alias): give it once, as the positional config")
        config = args.config or getattr(args, "config_flag", None) or BENCH_SWEEP_PRESET
        try:
            result = bench_sweep(config, points=args.points, seeds=args.seeds, chunks=args.chunks,
                                 chunk_iterations=args.chunk_iterations, progress=None if args.json else print)
        except ConfigError as err:
            return _fail(str(err))
        print(json.dumps(result) if args.json else sweep_table(result))
        return 0
    if args.command == "bench" and args.bench == "ppo" and args.profile and args.rounds != 1:
        return _fail("bench ppo: --rounds applies to the trainers' comparison, not to --profile")
    if args.command == "bench" and args.bench == "env" and args.domain.startswith("fetch-") and args.profile:
        return _fail(f"bench env {args.domain}: --profile applies to pyflags only")
    if args.command == "bench" and args.bench == "env" and args.domain.startswith("fetch-"):
        if any(b.startswith("mjx") for b in args.backends):
            _split_cpu_for_mjx(args.cpu_devices)
        from jaxphase.bench.fetch import bench_fetch, format_table as fetch_table

        result = bench_fetch(args.domain.removeprefix("fetch-"), tuple(args.backends), tuple(args.batches or (64, 256, 1024)),
                             args.scan_steps or 20, args.repeats or 2, args.reference_steps or 2000,
                             progress=None if args.json else print)
        print(json.dumps(result) if args.json else fetch_table(result))
        return 0
    if args.command == "bench" and args.bench == "env":
        from jaxphase.bench.env import bench_pyflags, format_profile, format_table, profile_pyflags

        batches = args.batches or [1, 256, 4096, 16384]
        result = bench_pyflags(batches, args.scan_steps or 1000, args.repeats or 3,
                               args.reference_steps or 3000, progress=None if args.json else print)
        if args.profile:
            result["profile"] = profile_pyflags(max(batches), args.scan_steps or 1000, args.repeats or 3,
                                                progress=None if args.json else print)
        text = format_table(result) + ("\n" + format_profile(result["profile"]) if args.profile else "")
        print(json.dumps(result) if args.json else text)
        return 0
    if args.command == "bench" and args.bench == "ppo":
        from jaxphase.bench.ppo import bench_ppo, format_table as ppo_table

        envs = ("pyflags", "pyflags-reach") if args.env == "both" else (args.env,)
        if args.profile:
            from jaxphase.bench.ppo_profile import format_profile, profile_iteration

            say = (lambda _m: None) if args.json else print
            profiles = [profile_iteration(name, horizon=args.horizon, hidden=tuple(args.hidden), repeats=args.repeats,
                                          say=say) for name in envs]
            print(json.dumps({"profiles": profiles}) if args.json else "\n".join(map(format_profile, profiles)))
            return 0
        result = bench_ppo(steps=args.steps, sb3_steps=args.sb3_steps, horizon=args.horizon, hidden=tuple(args.hidden),
                           envs=envs, progress=None if args.json else print, rounds=args.rounds)
        print(json.dumps(result) if args.json else ppo_table(result))
        return 0
    if args.command == "bench" and args.bench == "sb3-her":
        from jaxphase.bench.sb3_her import bench_sb3_her, format_table as sb3_her_table

        result = bench_sb3_her(steps=args.steps, progress=None if args.json else print)
        print(json.dumps(result) if args.json else sb3_her_table(result))
        return 0
    if args.command == "bench" and args.bench == "offpolicy":
        from jaxphase.bench.offpolicy import bench_offpolicy, format_table as offpolicy_table

        result = bench_offpolicy(steps=args.steps, profile=args.profile, progress=None if args.json else print)
        print(json.dumps(result) if args.json else offpolicy_table(result))
        return 0
    if args.command == "bench" and args.bench in ("startup", "devices", "mjx-trace", "demo-memory", "demonstrator"):
        return _bench_measurement(args)
    raise AssertionError(args)  # argparse guarantees one of the above


def _bench_measurement(args: argparse.Namespace) -> int:
    """`jaxphase bench startup|devices|mjx-trace|demo-memory|demonstrator`: run it, print its table or JSON."""
    from jaxphase.bench.child import ChildError
    from jaxphase.config import ConfigError, load_config

    say = None if args.json else print
    try:
        if args.bench in ("startup", "devices"):
            from jaxphase.bench import scale_out

            load_config(args.config, args.overrides)  # a bad preset or --set fails here, not in every child
            if args.bench == "startup":
                result = scale_out.bench_startup(args.config, args.overrides, args.seeds, args.init,
                                                 args.chunk_iterations, args.chunks, progress=say)
                table = scale_out.format_startup(result)
            else:
                result = scale_out.bench_devices(args.config, args.overrides, args.devices, args.seeds, args.init,
                                                 args.batching, args.chunk_iterations, args.chunks, progress=say)
                table = scale_out.format_devices(result)
        elif args.bench == "mjx-trace":
            import os

            from jaxphase.bench import mjx_trace

            cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
            env_devices = os.environ.get("JAXPHASE_CPU_DEVICES", str(cores))
            if args.cpu_devices is None and not env_devices.isdigit():
                return _fail(f"JAXPHASE_CPU_DEVICES={env_devices!r}: not a device count (or pass --cpu-devices)")
            devices = args.cpu_devices or int(env_devices)
            result = mjx_trace.bench_mjx_trace(args.domain.removeprefix("fetch-"), args.batch, args.scan_steps,
                                               args.repeats, devices, progress=say, precision=args.precision)
            table = mjx_trace.format_table(result)
        elif args.bench == "demo-memory":
            from jaxphase.bench import demo_memory

            result = demo_memory.bench_demo_memory(args.config, args.overrides, args.seeds, progress=say)
            table = demo_memory.format_table(result)
        else:
            from jaxphase.bench import demonstrator

            result = demonstrator.bench_demonstrator(args.configs, args.episodes, args.overrides, progress=say)
            table = demonstrator.format_table(result)
    except ConfigError as err:
        return _fail(str(err))
    except ChildError as err:
        return _fail(str(err), 1)
    print(json.dumps(result) if args.json else table)
    return 0


def _split_cpu_for_trainer(devices: int) -> None:
    """`train --devices N` on a CPU: split it into N host devices if JAX has not started (XLA_FLAGS; a
    count already there wins). Harmless on an accelerator, whose devices are used instead."""
    from envs.fetch import xla_flags

    if not xla_flags.request_cpu_devices(devices, "--devices"):
        print(f"note: could not split the CPU into {devices} JAX devices (XLA_FLAGS sets another count, or JAX "
              f"has started)", file=sys.stderr)


def _fail(message: str, code: int = 2) -> int:
    print(f"jaxphase: error: {message}", file=sys.stderr)
    return code


def _train(args: argparse.Namespace) -> int:
    from pathlib import Path

    from jaxphase.config import ConfigError, load_config

    overrides = list(args.overrides)
    if args.seeds is not None:
        overrides.append(f"run.seeds={args.seeds}")
    if args.devices is not None:
        overrides.append(f"run.devices={args.devices}")
    try:
        cfg = load_config(args.config, overrides)
        if args.devices:
            _split_cpu_for_trainer(args.devices)
        from jaxphase import multihost

        multihost.initialize()  # before any JAX computation
    except ConfigError as err:
        return _fail(str(err))
    out = Path(args.out or Path("runs") / Path(args.config).with_suffix("").as_posix().replace("configs/", "").replace("/", "-"))
    from jaxphase.driver import TrainingDiverged, run_training

    try:
        result = run_training(cfg, out, resume=args.resume, show_progress=not args.quiet, init_from=args.init_from)
    except ConfigError as err:
        return _fail(str(err))
    except TrainingDiverged as err:
        return _fail(str(err), code=1)
    if result is None:  # a process other than 0 of a multi-process run: process 0 reports
        import jax

        print(f"process {jax.process_index()} of {jax.process_count()}: done; process 0 wrote {out}")
        return 0
    print(f"trained {result.env_steps:,} env steps x {cfg.run.seeds} seed(s) in {out}: "
          f"final return {result.final_return:.3f}, game score {result.final_score:.3f}, "
          f"success {result.final_success:.3f} (mean over seeds)")
    if result.demonstrator_score is not None:
        print(f"  demonstrator on the same protocol: game score {result.demonstrator_score:+.3f}")
    if cfg.run.seeds > 1:
        import numpy as np

        for name, values in result.per_seed.items():
            v = np.asarray(values)
            print(f"  {name.replace('episode_', '')} per seed: {', '.join(f'{x:.3f}' for x in v)} "
                  f"(std {np.nanstd(v):.3f}, min {np.nanmin(v):.3f}, max {np.nanmax(v):.3f})")
    print(f"learning curve: {result.plot}")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from pathlib import Path

    from jaxphase.config import ConfigError, load_config
    from jaxphase.sweep import format_points, parse_grid, run_sweep

    try:
        grid = parse_grid(args.grid)
        cfg = load_config(args.config, args.overrides)
        out = Path(args.out or Path("runs") / ("sweep-" + Path(args.config).stem))
        result = run_sweep(cfg, grid, out, seeds=args.seeds, show_progress=not args.quiet, resume=args.resume)
    except ConfigError as err:
        return _fail(str(err))
    print(f"swept {len(result.points)} point(s) x {args.seeds or cfg.run.seeds} seed(s) in {out} "
          f"({result.sps:,.0f} env steps/s over the grid, compile {result.compile_s:.0f} s); final figures, mean "
          f"over seeds:")
    print(format_points(result, list(grid)))
    if result.diverged:
        where = ", ".join(f"point {d['point']} seed {d['seed']}" for d in result.diverged)
        print(f"  diverged (loss not finite): {where}")
    print(f"csv: {result.csv}\nfigure: {result.plot}")
    return 0


def _pretrain(args: argparse.Namespace) -> int:
    from jaxphase.config import ConfigError, load_config
    from jaxphase.driver import run_pretrain

    overrides = list(args.overrides) + ([f"run.seeds={args.seeds}"] if args.seeds is not None else [])
    try:
        cfg = load_config(args.config, overrides)
        summary = run_pretrain(cfg, args.out, show_progress=not args.quiet)
    except ConfigError as err:
        return _fail(str(err))
    print(f"{args.out}: warm start of {cfg.run.seeds} seed(s) on {summary['demo_episodes']} demonstration episodes; "
          f"held-out action MSE {summary['heldout_action_mse_before']:.4f} -> {summary['heldout_action_mse_after']:.4f}"
          f"; next: jaxphase train CONFIG --init-from {args.out}")
    return 0


def _demos(args: argparse.Namespace) -> int:
    import jax

    from jaxphase.config import ConfigError, load_config
    from jaxphase.envs_registry import make_env
    from jaxphase.reward.demonstrations import collect, save

    if not args.out.endswith(".npz"):
        return _fail(f"--out {args.out!r}: the file name must end in .npz")
    try:
        cfg = load_config(args.config, args.overrides)
    except ConfigError as err:
        return _fail(str(err))
    env, spec = make_env(cfg.env)
    episodes = args.episodes or cfg.reward.demo_episodes
    try:
        d = collect(env, spec, cfg.env.name, episodes, env.horizon, jax.random.PRNGKey(args.seed),
                    cfg.reward.demo_noise, cfg.reward.demo_jitter)
    except ConfigError as err:
        return _fail(str(err))
    path = save(d, args.out)
    print(f"{path}: {episodes} episodes, {d.size:,} transitions of {cfg.env.name} (demo_noise {cfg.reward.demo_noise}); "
          f"per-step success {d.success.mean():.3f}, mean reward {d.reward.mean():.3f}")
    return 0


def _reproduce_flag_errors(args: argparse.Namespace) -> str | None:
    """Why the flags given do not fit the experiment (one line naming the flag and where it applies), or None."""
    experiment = args.experiment
    given = {"--env": args.env, "--steps": args.steps, "--rows": args.rows}
    for flag, value in given.items():
        if value is not None and flag not in REPRODUCE_FLAGS[experiment]:
            takers = [e for e, flags in REPRODUCE_FLAGS.items() if flag in flags]
            return f"{flag} is for {' and '.join(takers)}, not {experiment}"
    if args.scale not in REPRODUCE_SCALES[experiment]:
        return f"--scale {args.scale}: {experiment} allows {', '.join(REPRODUCE_SCALES[experiment])}"
    return None


def _reproduce_rows(text: str | None) -> tuple[str, ...] | None:
    """--rows as row names; a row name of an earlier release is renamed, with a deprecation line."""
    from jaxphase.reproduce.pyflags_temporal import DEPRECATED_ROWS

    if not text:
        return None
    rows = []
    for r in (r.strip() for r in text.split(",")):
        if r in DEPRECATED_ROWS:
            _deprecation(f"--rows {r!r}", repr(DEPRECATED_ROWS[r]))
            r = DEPRECATED_ROWS[r]
        if r:
            rows.append(r)
    return tuple(rows)


def _reproduce(args: argparse.Namespace) -> int:
    problem = _reproduce_flag_errors(args)
    if problem:
        return _fail(problem)
    from jaxphase.config import ConfigError
    from jaxphase.driver import TrainingDiverged
    from jaxphase.reproduce.pyflags_temporal import format_summary, reproduce_pyflags_temporal

    rows = _reproduce_rows(args.rows)
    env = args.env or FETCH_ENVS[0]
    common = dict(resume=args.resume, show_progress=not args.quiet, force=args.force)
    try:
        if args.experiment == "fetch-temporal":
            from jaxphase.reproduce.fetch_temporal import format_summary, reproduce_fetch_temporal

            rep = reproduce_fetch_temporal(env, args.scale, args.seeds or 2, args.out, args.results,
                                           eval_episodes=args.eval_episodes, steps=args.steps, **common)
            print(format_summary(rep.summary))
            print(f"summary: {rep.json}")
            return 0
        if args.experiment == "fetch-reward":
            from jaxphase.reproduce.fetch_reward import format_summary, reproduce_fetch_reward

            rep = reproduce_fetch_reward(env, args.scale, args.seeds or 2, args.out, args.results,
                                         demo_episodes=args.eval_episodes, rows=rows, steps=args.steps, **common)
        else:
            default_seeds = 2 if args.scale == "demo" else 4
            rep = reproduce_pyflags_temporal(args.scale, args.seeds or default_seeds, args.out, args.results,
                                             eval_episodes=args.eval_episodes, rows=rows, **common)
    except ConfigError as err:
        return _fail(str(err))
    except TrainingDiverged as err:
        return _fail(str(err), code=1)
    print(format_summary(rep.summary))
    print(f"figure: {rep.figure}\nsummary: {rep.json}")
    return 0


def _eval(args: argparse.Namespace) -> int:
    from jaxphase.evaluate import EvalError, evaluate

    try:
        result = evaluate(args.run, episodes=args.episodes, seed=args.seed, video=args.video, sample=args.sample)
    except EvalError as err:
        return _fail(str(err))
    print(f"{args.run}: {result}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
