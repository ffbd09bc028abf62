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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="jaxphase", description="Task phasing in JAX.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    play = sub.add_parser("play", help="play one PyFlags match and print the score")
    play.add_argument("--blue", choices=["rules", "random"], default="rules",
                      help="blue's policy: the rule player (mirrored red) or uniform random actions")
    play.add_argument("--steps", type=_positive_int, default=2000, help="episode length (default 2000)")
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
                                    "configs/fetch-pick-and-place/pretrain_cpu.yaml")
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
    rep.add_argument("--env", choices=["pick-and-place", "slide"], default="pick-and-place",
                     help="fetch-reward and fetch-temporal: the Fetch task (default pick-and-place)")
    rep.add_argument("--scale", choices=["cpu", "paper", "smoke", "demo"], default="cpu",
                     help="cpu: the *_cpu.yaml presets (fetch-reward: under 90 minutes on 2 cores at --steps' "
                          "default); paper: the appendix's settings; smoke: seconds, checks the pipeline only; "
                          "demo (pyflags-temporal): TP V1 against PPO in a few minutes, what `make run` shows")
    rep.add_argument("--seeds", type=_positive_int, default=None,
                     help="seeds per method, trained as one vmap (default 4 for pyflags-temporal, 2 for fetch-reward)")
    rep.add_argument("--out", default=None, help="run directory (default runs/reproduce-<experiment>-<scale>)")
    rep.add_argument("--results", default=None, help="where the figure and JSON go (default: --out)")
    rep.add_argument("--resume", action="store_true", help="continue the methods' runs from their checkpoints")
    rep.add_argument("--eval-episodes", type=_positive_int, default=None,
                     help="pyflags-temporal: episodes per seed for the final policy (default 256; the demonstrator "
                          "gets 4x); fetch-reward: the rule player's episodes (default 512)")
    rep.add_argument("--steps", type=_positive_int, default=None,
                     help="fetch-reward only: the on-policy rows' env steps per seed (the authors' chain splits them "
                          "into its stages; HER+demos and SAIL keep their presets'); default 307200 at --scale cpu, "
                          "the presets' otherwise")
    rep.add_argument("--rows", default=None, metavar="A,B",
                     help="the rows to train, comma-separated, or all. fetch-reward: RP V1, RP V2, "
                          "'PPO (warm start)', 'RP V1 appendix', PPO, \"authors' chain\" (these six by default), "
                          "HER+demos, SAIL, RND; the warm start, 'BC + DAgger (warm start)' and BC always. "
                          "pyflags-temporal: by default at cpu scale the rows by what they assume ('TP act-only', "
                          "'BC then PPO', 'TP V1 appendix', 'TP V1', 'PPO + BC', DAgger, PPO, RND, 'TP V1 anneal', "
                          "'PPO + BC anneal', 'TP V1 filtered BC', 'PPO + filtered BC'); all adds TP V2, TP V3, "
                          "'TP V1 authors', 'TP no IS', 'TP fixed step', HER+demos, SAIL; the demonstrator and the "
                          "clean rule player always")
    rep.add_argument("--quiet", action="store_true", help="no progress output")

    demos = sub.add_parser("demos", help="collect reward phasing's demonstrations (the rule player) into an .npz")
    demos.add_argument("config", help="a preset with the env and reward.demo_* settings, e.g. "
                                      "configs/fetch-pick-and-place/reward.yaml")
    demos.add_argument("--out", required=True, help="the .npz to write (then: --set reward.demo_file=<it>)")
    demos.add_argument("--episodes", type=_positive_int, default=None, help="default: reward.demo_episodes")
    demos.add_argument("--seed", type=_seed, default=0)
    demos.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    bench = sub.add_parser("bench", help="speed benchmarks (ours and the alternative side by side)")
    bench_sub = bench.add_subparsers(dest="bench", required=True, parser_class=_Parser)
    env = bench_sub.add_parser("env", help="env steps per second: JAX simulator vs the reference env")
    env.add_argument("domain", choices=["pyflags", "fetch-pick-and-place", "fetch-slide"])
    env.add_argument("--batches", type=_positive_int, nargs="+", default=None,
                     help="batch sizes (default: 1 256 4096 16384 for pyflags, 64 256 1024 for fetch)")
    env.add_argument("--steps", type=_positive_int, default=None,
                     help="lax.scan length (default 1000 for pyflags, 20 for fetch)")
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
    env.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ppo = bench_sub.add_parser("ppo", help="PPO steps/s and return: ours vs Brax's PPO vs SB3 (if installed)")
    ppo.add_argument("--steps", type=_positive_int, default=204_800, help="training budget per trainer")
    ppo.add_argument("--sb3-steps", type=_positive_int, default=None, help="SB3's budget (default: --steps)")
    ppo.add_argument("--horizon", type=_positive_int, default=512)
    ppo.add_argument("--hidden", type=_positive_int, nargs="+", default=[64, 64])
    ppo.add_argument("--task", choices=["pyflags", "pyflags-reach", "both"], default="both",
                     help="pyflags (against the rule player), pyflags-reach (alone, where every trainer learns) or both")
    ppo.add_argument("--json", action="store_true")
    bsw = bench_sub.add_parser("sweep", help="a 16-point x 4-seed sweep against one 64-seed run of the same preset "
                                             "(env steps/s, compile apart)")
    bsw.add_argument("--config", default="configs/pyflags/temporal_cpu.yaml", help="the preset (default: the CPU "
                                                                                     "temporal preset)")
    bsw.add_argument("--points", type=_positive_int, default=16, help="grid points (default 16)")
    bsw.add_argument("--seeds", type=_positive_int, default=4, help="seeds per point (default 4; the single run "
                                                                    "gets points x seeds)")
    bsw.add_argument("--chunks", type=_positive_int, default=3, help="timed chunks of each, after a warm-up (default 3)")
    bsw.add_argument("--chunk-iterations", type=_positive_int, default=1, help="iterations per chunk (default 1)")
    bsw.add_argument("--json", action="store_true")
    from jaxphase.bench.offpolicy import steps_arg as _offpolicy_steps

    sbh = bench_sub.add_parser("sb3-her", help="SB3's DDPG + HerReplayBuffer on our FetchPickAndPlace against on "
                                               "gymnasium-robotics' FetchPickAndPlace-v4 (steps/s, side by side)")
    sbh.add_argument("--steps", type=_positive_int, default=3000, help="env steps on each env (default 3000)")
    sbh.add_argument("--json", action="store_true")
    off = bench_sub.add_parser("offpolicy", help="DDPG + HER on FetchPickAndPlace: ours vs SB3's HerReplayBuffer "
                                                 "(steps/s, success at equal steps)")
    off.add_argument("--steps", type=_offpolicy_steps, default=10_000,
                     help="env steps per trainer, a multiple of 100 (2 episodes x 50 steps), >= 200 (default 10000)")
    off.add_argument("--no-profile", dest="profile", action="store_false",
                     help="skip the time split (ours with 1 update per cycle, SB3's updates timed, matmul peaks)")
    off.add_argument("--json", action="store_true")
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

        result = play(blue=args.blue, steps=args.steps, seed=args.seed, eps=args.eps, video=args.video,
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

        try:
            result = bench_sweep(args.config, points=args.points, seeds=args.seeds, chunks=args.chunks,
                                 chunk_iterations=args.chunk_iterations, progress=None if args.json else print)
        except ConfigError as err:
            return _fail(str(err))
        print(json.dumps(result) if args.json else sweep_table(result))
        return 0
    if args.command == "bench" and args.bench == "env" and args.domain.startswith("fetch-"):
        if any(b.startswith("mjx") for b in args.backends):
            _split_cpu_for_mjx(args.cpu_devices)
        from jaxphase.bench.fetch import bench_fetch, format_table as fetch_table

        result = bench_fetch(args.domain.removeprefix("fetch-"), tuple(args.backends), tuple(args.batches or (64, 256, 1024)),
                             args.steps or 20, args.repeats or 2, args.reference_steps or 2000,
                             progress=None if args.json else print)
        print(json.dumps(result) if args.json else fetch_table(result))
        return 0
    if args.command == "bench" and args.bench == "env":
        from jaxphase.bench.env import bench_pyflags, format_table

        result = bench_pyflags(args.batches or [1, 256, 4096, 16384], args.steps or 1000, args.repeats or 3,
                               args.reference_steps or 3000, progress=None if args.json else print)
        print(json.dumps(result) if args.json else format_table(result))
        return 0
    if args.command == "bench" and args.bench == "ppo":
        from jaxphase.bench.ppo import bench_ppo, format_table as ppo_table

        tasks = ("pyflags", "pyflags-reach") if args.task == "both" else (args.task,)
        result = bench_ppo(steps=args.steps, sb3_steps=args.sb3_steps, horizon=args.horizon, hidden=tuple(args.hidden),
                           tasks=tasks, progress=None if args.json else print)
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
    raise AssertionError(args)  # argparse guarantees one of the above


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
        result = run_sweep(cfg, grid, out, seeds=args.seeds, show_progress=not args.quiet)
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


def _reproduce(args: argparse.Namespace) -> int:
    from jaxphase.config import ConfigError
    from jaxphase.driver import TrainingDiverged
    from jaxphase.reproduce.pyflags_temporal import format_summary, reproduce_pyflags_temporal

    rows = tuple(r.strip() for r in args.rows.split(",") if r.strip()) if args.rows else None
    try:
        if args.experiment == "fetch-temporal":
            from jaxphase.reproduce.fetch_temporal import format_summary, reproduce_fetch_temporal

            if rows is not None:
                raise ConfigError("--rows is for pyflags-temporal and fetch-reward; fetch-temporal trains TP V1, "
                                  "PPO + BC, TP act-only and PPO")
            rep = reproduce_fetch_temporal(args.env, args.scale, args.seeds or 2, args.out, args.results, args.resume,
                                           args.eval_episodes, show_progress=not args.quiet, steps=args.steps)
            print(format_summary(rep.summary))
            print(f"summary: {rep.json}")
            return 0
        if args.experiment == "fetch-reward":
            from jaxphase.reproduce.fetch_reward import format_summary, reproduce_fetch_reward

            if args.scale == "demo":
                raise ConfigError("--scale demo is for pyflags-temporal; fetch-reward allows cpu, paper, smoke")
            rep = reproduce_fetch_reward(args.env, args.scale, args.seeds or 2, args.out, args.results, args.resume,
                                         args.eval_episodes, show_progress=not args.quiet, rows=rows, steps=args.steps)
        else:
            if args.steps is not None:
                raise ConfigError("--steps is for fetch-reward; pyflags-temporal's budgets are its presets'")
            default_seeds = 2 if args.scale == "demo" else 4
            rep = reproduce_pyflags_temporal(args.scale, args.seeds or default_seeds, args.out, args.results, args.resume,
                                             args.eval_episodes, show_progress=not args.quiet, rows=rows)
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
