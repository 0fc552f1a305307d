"""Compose and check a command line's run configs before Hydra starts (and creates anything).

Hydra reports a bad value or an unknown group choice as a multi-line dump of its config search
path, after it has created the run's output directory. :func:`precheck` composes every job the
command line asks for (each combination of a ``-m`` sweep) with Hydra's compose API, turns
Hydra's and OmegaConf's errors into one :class:`~curriculum_rl.config.errors.ConfigError` line,
and runs :func:`~curriculum_rl.config.validate.validate_config` on each config.

Hydra has no public API for reading the overrides out of its command line or for splitting a
sweep into its jobs; this module is the one place that uses its private ones (its argument
parser and its basic sweeper's splitter).
"""

from __future__ import annotations

import re
from typing import Any

from curriculum_rl.config.errors import ConfigError
from curriculum_rl.config.validate import validate_config


def command_line_overrides(argv: list[str]) -> list[str]:
    """The overrides among Hydra's command-line arguments (flags such as ``--cfg job`` removed)."""
    from hydra._internal.utils import get_args_parser

    args, _ = get_args_parser().parse_known_args(argv)
    return list(args.overrides)


def compose_run_config(overrides: list[str]) -> Any:
    """The run config Hydra builds for these overrides (``hydra.*`` ones are Hydra's own)."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from curriculum_rl.config.overrides import open_subtrees
    from curriculum_rl.config.registration import register_configs

    register_configs()
    own = [o for o in overrides if not o.lstrip("+~").startswith("hydra")]
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    try:
        with initialize_config_module("curriculum_rl.conf", version_base=None):
            return compose("config", overrides=open_subtrees(own))
    except Exception as exc:  # Hydra and OmegaConf raise many types; all are the user's to fix
        raise ConfigError(_task_curriculum_hint(own) or one_line(exc)) from None


def _task_curriculum_hint(overrides: list[str]) -> str | None:
    """For ``curriculum=<unknown>``: the task's own curricula (Hydra lists every task's)."""
    from curriculum_rl.registry import load_task
    from curriculum_rl.run_objects import curriculum_name

    given = dict(o.split("=", 1) for o in overrides if "=" in o)
    task, name = given.get("task"), given.get("curriculum")
    if not task or not name:
        return None
    try:
        curriculum_name(load_task(task), name)
    except ConfigError as exc:
        return str(exc)
    except Exception:
        return None
    return None


def sweep_jobs(overrides: list[str]) -> list[list[str]]:
    """The override lists of every job of a ``-m`` sweep (the basic sweeper's cross product)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
        return [list(job) for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]
    except Exception as exc:
        raise ConfigError(one_line(exc)) from None


def precheck(overrides: list[str], multirun: bool = False) -> list[Any]:
    """Compose and validate every job's config; returns them (raises :class:`ConfigError`)."""
    jobs = sweep_jobs(overrides) if multirun else [overrides]
    configs = []
    for job in jobs:
        cfg = compose_run_config(job)
        try:
            validate_config(cfg)
            _check_task(cfg)
        except ConfigError as exc:
            where = f" (in the sweep job {' '.join(job)})" if multirun and len(jobs) > 1 else ""
            raise ConfigError(f"{exc}{where}") from None
        configs.append(cfg)
    return configs


def _check_task(cfg: Any) -> None:
    """Resolve the task's env config and build its curriculum, so that their errors come before
    anything is created. A resumed run uses its saved config, which is checked on resume."""
    if cfg.get("resume") or cfg.get("mode") != "train":
        return
    from curriculum_rl.registry import load_task
    from curriculum_rl.run_objects import build_curriculum, resolve_env_config

    try:
        plugin = load_task(cfg.task.name)
    except LookupError as exc:
        raise ConfigError(str(exc)) from None
    env_config = resolve_env_config(plugin, cfg.task.get("env"))
    build_curriculum(plugin, cfg.curriculum, env_config)


_OPTIONS = re.compile(r"Available options in '([^']+)':\s*((?:\n\t[^\n]+)+)")


def one_line(exc: BaseException) -> str:
    """Hydra's / OmegaConf's message of ``exc`` (and its cause) as one line: what was wrong,
    the key and, for a group, its valid choices; the config search path left out."""
    text = str(exc)
    options = _OPTIONS.search(text)
    head = text.split("\n", 1)[0].strip()
    if options:
        choices = ", ".join(line.strip() for line in options.group(2).strip().splitlines())
        return f"{head}; choices for {options.group(1)}: {choices}"
    cause = exc.__cause__ or exc.__context__
    if cause is not None and str(cause).strip():
        detail = str(cause).strip().split("\n", 1)[0]
        key = re.search(r"full_key: (\S+)", str(cause))
        where = f" (key {key.group(1)})" if key and key.group(1) not in head else ""
        return f"{head}: {detail}{where}"
    return head
