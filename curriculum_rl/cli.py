"""The ``curriculum-rl`` command.

::

    curriculum-rl task=baoding curriculum=sds              # train
    curriculum-rl task=baoding curriculum=sds mode=show    # print the resolved stage table
    curriculum-rl task=baoding mode=eval evaluate.checkpoint=<run dir> evaluate.on=P2
    curriculum-rl -m task=baoding curriculum=none,location_only,speed_only,sds seed=0,1,2
    curriculum-rl --list-tasks                             # installed tasks and their curricula
    curriculum-rl import-sb3 model.zip vecnormalize.pkl --task baoding --out runs/imported
    curriculum-rl status runs/<run dir>                    # stage, promotion progress, timeline

Overrides are checked against the typed schema before Hydra starts, so a misspelt key fails
at once with the valid keys; config-group choices are checked by Hydra (it lists the options);
task, curriculum and checkpoint errors are reported as one clear line, not a traceback.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import Any

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.job_dirname import register_resolver
from curriculum_rl.config.overrides import check_override_keys, open_subtrees
from curriculum_rl.registry import BrokenPluginError, TaskNotFoundError, load_installed, load_task

# Errors that are the user's to fix: one line, no traceback, exit code 2.
_USER_ERRORS = (ConfigError, TaskNotFoundError, BrokenPluginError)


def print_tasks() -> None:
    """Print the installed tasks with their curricula."""
    for name, plugin in load_installed().items():
        if isinstance(plugin, BrokenPluginError):
            print(f"{name}: BROKEN — {plugin}")
            continue
        print(f"{name}: {plugin.description}")
        print(
            f"  curricula: {', '.join(plugin.curriculum_names)} "
            f"(default: {plugin.default_curriculum})"
        )
        metrics = ", ".join(m.name for m in plugin.metrics)
        print(f"  metrics: {metrics} (primary: {plugin.primary_metric})")
        if plugin.variants:
            print(f"  variants: {', '.join(plugin.variants)}")


def _run(cfg: Any, run_dir: Path | None = None) -> Any:
    """Carry out ``cfg.mode``; ``run_dir`` defaults to Hydra's output directory."""
    mode = cfg.mode
    if mode == "show":
        return show(cfg)
    if run_dir is None:
        from hydra.core.hydra_config import HydraConfig

        run_dir = Path(cfg.run_dir or HydraConfig.get().runtime.output_dir)
    if mode == "train":
        from hydra.core.hydra_config import HydraConfig

        run_dir = _own_run_dir(cfg) or run_dir
        overrides = list(HydraConfig.get().overrides.task)
        cfg = _resumed(cfg, Path(run_dir), overrides)
        if cfg.get("init_from"):
            # init_from takes the network sizes from its checkpoint; only here is it known
            # which of them the command line set (a conflict is an error, not an override).
            from hydra.core.override_parser.overrides_parser import OverridesParser

            from curriculum_rl.train.learner import check_init_from

            given = OverridesParser.create().parse_overrides(overrides)
            check_init_from(cfg, Path(run_dir), {o.key_or_group for o in given})
        return train_command(cfg, Path(run_dir))
    if mode == "eval":
        return evaluate_command(cfg, Path(run_dir))
    raise ConfigError(f"mode={mode!r}; choices: train, show, eval")


def _resumed(cfg: Any, run_dir: Path, overrides: list[str]) -> Any:
    """A resumed run's config: the one saved in its checkpoint with this command line's
    overrides on top (printed); ``cfg`` itself for a new run."""
    from curriculum_rl.config.resume import describe_changes, resumed_config
    from curriculum_rl.train.checkpoint import load_checkpoint, load_newest_readable
    from curriculum_rl.train.learner import resolve_resume

    source = resolve_resume(cfg, run_dir)
    if not source:
        return cfg
    if cfg.resume == "auto":
        path, state, _ = load_newest_readable(run_dir / "checkpoints")
    else:
        path, state = load_checkpoint(source)
    merged, changes = resumed_config(cfg, state.config, overrides)
    changed = f" with {describe_changes(changes)}" if changes else ", unchanged"
    logging.getLogger(__name__).info("resume: the config saved in %s%s", path, changed)
    return merged


# ----------------------------------------------------------------- the modes
def show(cfg: Any) -> str:
    """Print (and return) the resolved stage table of ``task`` × ``curriculum``."""
    from curriculum_rl.curriculum.table import format_stage_table
    from curriculum_rl.run_objects import build_curriculum, resolve_env_config

    plugin = load_task(cfg.task.name)
    env_config = resolve_env_config(plugin, cfg.task.get("env"))
    curriculum = build_curriculum(plugin, cfg.curriculum, env_config)
    name = plugin.default_curriculum if cfg.curriculum.name == "default" else cfg.curriculum.name
    header = (
        f"task {plugin.name} · curriculum {name} · {len(curriculum.stages)} stages · "
        f"after the last stage: {curriculum.after_last}"
    )
    text = f"{header}\n\n{format_stage_table(curriculum.stages)}"
    print(text)
    return text


def train_command(cfg: Any, run_dir: Path) -> Any:
    """Train, then print where the run ended."""
    from curriculum_rl.train.trainer import train

    result = train(cfg, run_dir)
    print(
        f"run {result.run_dir}: {result.frames} frames, stage {result.stage} "
        f"({result.stage_name}), curriculum finished: {result.curriculum_finished}"
    )
    return result


def evaluate_command(cfg: Any, run_dir: Path) -> dict[str, float]:
    """Evaluate a checkpoint on a variant; print mean ± SEM overall and per condition."""
    import json

    import torch

    from curriculum_rl.train.checkpoint import load_checkpoint_context
    from curriculum_rl.train.evaluation import EvalResult, run_episodes
    from curriculum_rl.video import record_video

    e = cfg.evaluate
    target = e.checkpoint or cfg.get("resume")
    if not target:
        raise ConfigError("mode=eval needs evaluate.checkpoint=<checkpoint file or run directory>")
    ctx = load_checkpoint_context(target)
    path, actor, plugin, env_config = ctx.path, ctx.actor, ctx.plugin, ctx.env_config
    if ctx.task != cfg.task.name:
        raise ConfigError(
            f"checkpoint {path} was trained on task {ctx.task!r}, not {cfg.task.name!r}"
        )
    label, params = ctx.variant(str(e.on))
    env = ctx.make_env(int(e.num_envs), params, int(e.seed))
    torch.set_num_threads(1)
    try:
        env.set_params(params)
        stats = run_episodes(env, actor, int(e.episodes), int(e.seed))
    finally:
        env.close()
    result = EvalResult(stats, plugin.condition_names)
    summary = result.summary("")
    out_dir = Path(e.out_dir) if e.out_dir else path.parent.parent / "eval" / label
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").write_text(
        json.dumps(
            {
                "checkpoint": str(path),
                "on": label,
                "episodes": len(stats["episode_length"]),
                "metrics": summary,
            },
            indent=2,
        )
    )
    _write_episodes_csv(out_dir / "episodes.csv", stats)
    print(_format_summary(plugin, label, path, summary, len(stats["episode_length"])))
    if e.video:
        video = record_video(
            plugin, actor, params, env_config, int(e.seed), out_dir / "episode.mp4"
        )
        print(f"video: {video}")
    print(f"results: {out_dir}")
    return summary


def _write_episodes_csv(path: Path, stats: dict[str, Any]) -> None:
    import numpy as np

    keys = list(stats)
    rows = np.stack([stats[k] for k in keys], axis=1)
    header = ",".join(["episode", *keys])
    lines = [header] + [
        ",".join([str(i), *(f"{v:.6g}" for v in row)]) for i, row in enumerate(rows)
    ]
    path.write_text("\n".join(lines) + "\n")


def _format_summary(plugin: Any, label: str, path: Path, summary: dict[str, float], n: int) -> str:
    lines = [f"{plugin.name} on {label}: {n} episodes, checkpoint {path}"]
    names = [m.name for m in plugin.metrics] + ["episode_length", "episode_return"]
    for name in names:
        if name in summary:
            lines.append(
                f"  {name:<18} {summary[name]:.4f} "
                f"± {summary.get(name + '_sem', float('nan')):.4f} (SEM)"
            )
    for cname in plugin.condition_names:
        key = f"{cname}/{plugin.primary_metric}"
        if key in summary:
            lines.append(
                f"  {cname:<6} {plugin.primary_metric} {summary[key]:.4f} "
                f"({int(summary[cname + '/episodes'])} episodes)"
            )
    return "\n".join(lines)


def import_sb3_main(argv: list[str]) -> None:
    """``curriculum-rl import-sb3``: an sb3-contrib RecurrentPPO model as a run directory."""
    import argparse

    from curriculum_rl.interop.sb3 import Sb3ImportError, import_sb3

    parser = argparse.ArgumentParser(
        prog="curriculum-rl import-sb3",
        description="Turn an sb3-contrib RecurrentPPO checkpoint (model.zip, its unzipped folder "
        "or policy.pth) and its VecNormalize pickle into a curriculum-rl run directory that "
        "mode=eval, curriculum-rl-analyze, resume= and init_from= accept.",
    )
    parser.add_argument("model", help="model .zip, unzipped model folder, or policy.pth")
    parser.add_argument("vecnormalize", nargs="?", help="the run's VecNormalize pickle")
    parser.add_argument("--task", required=True, help="the task the policy acts in")
    parser.add_argument("--curriculum", default="default", help="curriculum of the checkpoint")
    parser.add_argument("--stage", default="0", help="stage (name or index) it sits at")
    parser.add_argument("--out", required=True, help="run directory to write")
    parser.add_argument("overrides", nargs="*", default=[], help="config overrides key=value")
    args = parser.parse_args(argv)
    try:
        result = import_sb3(
            args.model,
            args.vecnormalize,
            args.out,
            args.task,
            args.curriculum,
            args.stage,
            tuple(args.overrides),
        )
    except (Sb3ImportError, *_USER_ERRORS) as exc:
        print(f"curriculum-rl import-sb3: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    a = result.arch
    steps = result.hyperparameters.get("num_timesteps")
    trained = f", trained {steps:,} steps" if steps else ""
    if not result.hyperparameters:
        print("note: no sb3 'data' beside the weights; their MLP activation is assumed ReLU")
    print(
        f"imported {args.model} (LSTM {a.lstm_hidden} x{a.lstm_layers}, MLP {list(a.mlp_hidden)}, "
        f"{a.obs_dim} -> {a.action_dim}{trained}) into {result.checkpoint}\n"
        f"  evaluate: curriculum-rl task={args.task} mode=eval "
        f"evaluate.checkpoint={result.run_dir}\n"
        f"  train on: curriculum-rl task={args.task} init_from={result.run_dir}"
    )


def _guarded(run: Any) -> Any:
    """Run ``run()``, turning the user's errors into one line and an exit code."""
    from curriculum_rl.train.checkpoint import CheckpointError
    from curriculum_rl.train.collection import EnvWorkerError
    from curriculum_rl.train.ppo import TrainingDivergedError

    try:
        return run()
    except (*_USER_ERRORS, CheckpointError) as exc:
        print(f"curriculum-rl: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    except (TrainingDivergedError, EnvWorkerError) as exc:
        print(f"curriculum-rl: training stopped: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    except KeyboardInterrupt:
        print(
            "curriculum-rl: interrupted; continue with resume=<run dir> "
            "(the run directory's events.jsonl names the checkpoint)",
            file=sys.stderr,
        )
        raise SystemExit(130) from None


def _print_help(argv: list[str]) -> None:
    from curriculum_rl.help import general_help, task_help

    task = next((a.split("=", 1)[1] for a in argv if a.startswith("task=")), None)
    print(task_help(task) if task else general_help())


def _print_status(args: list[str]) -> None:
    from curriculum_rl.status import run_status

    if len(args) != 1 or args[0].startswith("-"):
        raise ConfigError("usage: curriculum-rl status <run dir>")
    print(run_status(args[0]))


def _own_run_dir(cfg: Any) -> Path | None:
    """The run's own directory where the command line fixes it: ``run_dir=``, or the run
    directory that ``resume=`` continues (a resumed run stays where it came from)."""
    if cfg.run_dir:
        return Path(str(cfg.run_dir))
    if cfg.resume and cfg.resume != "auto":
        from curriculum_rl.train.checkpoint import run_dir_of

        return run_dir_of(cfg.resume)
    return None


def _run_dir_override(cfg: Any) -> list[str]:
    """Pin Hydra's output directory to the run's own, so Hydra creates no other folder."""
    target = _own_run_dir(cfg)
    return [f"hydra.run.dir='{target.expanduser().resolve()}'"] if target else []


# Third-party loggers that Hydra's INFO-level job logging would otherwise print at start-up
# (PyOpenGL announces "No OpenGL_accelerate module loaded" on import).
_QUIET_LOGGERS = ("OpenGL",)

# A multirun worker (joblib, submitit) resolves its job folder's name before the job runs; it
# imports this module to unpickle the job, which registers the name's resolver there too.
register_resolver()


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point."""
    try:
        _main(argv)
    except BrokenPipeError:  # e.g. `curriculum-rl --help | head`: the reader has gone
        # Python would report the failed flush of stdout at exit as well: point it elsewhere.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        raise SystemExit(141) from None  # 128 + SIGPIPE, as a shell tool ends


def _main(argv: list[str] | None) -> None:
    for name in _QUIET_LOGGERS:
        logging.getLogger(name).setLevel(logging.WARNING)
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["import-sb3"]:
        import_sb3_main(argv[1:])
        return
    if argv[:1] == ["status"]:
        _guarded(lambda: _print_status(argv[1:]))
        return
    if "--list-tasks" in argv:
        print_tasks()
        return
    if "--help" in argv or "-h" in argv:
        _guarded(lambda: _print_help(argv))
        return
    argv = ["--help" if a == "--hydra-help" else a for a in argv]
    multirun = "-m" in argv or "--multirun" in argv
    hydra_flags = any(a.startswith("-") and a not in ("-m", "--multirun") for a in argv)

    from curriculum_rl.config.precheck import command_line_overrides, precheck

    def compose_all() -> list[Any]:
        overrides = command_line_overrides(argv)
        check_override_keys(overrides)
        return [] if hydra_flags else precheck(overrides, multirun)

    configs = _guarded(compose_all)
    if configs and not multirun:
        cfg = configs[0]
        if cfg.mode in ("show", "eval"):  # no run of its own: nothing for Hydra to create
            _guarded(lambda: _run(cfg, run_dir=Path.cwd()))
            return
        argv = [*argv, *_guarded(lambda: _run_dir_override(cfg))]

    import hydra

    from curriculum_rl.config.registration import register_configs

    register_configs()  # the tasks' configs, before Hydra composes any

    @hydra.main(version_base=None, config_path="pkg://curriculum_rl.conf", config_name="config")
    def _entry(cfg: Any) -> Any:
        return _guarded(lambda: _run(cfg))

    sys.argv = [sys.argv[0], *open_subtrees(argv)]
    _entry()


if __name__ == "__main__":
    main()
