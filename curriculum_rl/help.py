"""``curriculum-rl --help`` (the tool, its modes, groups and tasks) and ``task=X --help``."""

from __future__ import annotations

import dataclasses
import inspect
from importlib import resources

from curriculum_rl.registry import BrokenPluginError, TaskPlugin, load_installed, load_task

_GROUPS = ("algo", "collector", "eval", "logger", "checkpoint")
_EXAMPLES = (
    ("train Baoding with the SDS curriculum", "curriculum-rl task=baoding curriculum=sds"),
    ("print its resolved stage table", "curriculum-rl task=baoding curriculum=sds mode=show"),
    (
        "evaluate a checkpoint on the Phase II task",
        "curriculum-rl task=baoding mode=eval evaluate.checkpoint=runs/<run dir> evaluate.on=P2",
    ),
    (
        "the Figure 1G ablation grid as one Hydra multirun",
        "curriculum-rl -m task=baoding curriculum=none,location_only,speed_only,sds seed=0,1,2",
    ),
)


def group_choices(group: str) -> list[str]:
    """The presets of a core config group (``conf/<group>/*.yaml``)."""
    folder = resources.files("curriculum_rl.conf") / group
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def _plugins() -> list[tuple[str, TaskPlugin | None, str]]:
    return [
        (name, None, str(p)) if isinstance(p, BrokenPluginError) else (name, p, "")
        for name, p in load_installed().items()
    ]


def general_help() -> str:
    """The tool, its modes, its config groups with their choices, the tasks, examples."""
    lines = [
        "curriculum-rl: train recurrent PPO policies on musculoskeletal tasks with declarative,",
        "automatically promoted, resumable curricula (Hydra config, TorchRL trainer).",
        "",
        "usage: curriculum-rl task=<task> [curriculum=<name>] [group=<choice>] [key=value ...]",
        "       curriculum-rl -m task=<task> curriculum=<a>,<b> seed=0,1    (Hydra multirun)",
        "       curriculum-rl import-sb3 MODEL [VECNORMALIZE] --task <task> --out <run dir>",
        "       curriculum-rl status <run dir>    (stage, promotion progress, timeline)",
        "       curriculum-rl --list-tasks | --help | task=<task> --help | --hydra-help",
        "",
        "modes (mode=...): train (default) | show (print the resolved stage table) | "
        "eval (evaluate a checkpoint: evaluate.checkpoint=..., evaluate.on=...)",
        "",
        "config groups:",
        "  task        " + ", ".join(name for name, _, _ in _plugins()),
        "  curriculum  default, or one of the task's (below)",
    ]
    lines += [f"  {group:<11} {', '.join(group_choices(group))}" for group in _GROUPS]
    lines += ["", "tasks and their curricula (default first):"]
    for name, plugin, broken in _plugins():
        if plugin is None:
            lines.append(f"  {name}: BROKEN ({broken})")
            continue
        others = [c for c in plugin.curricula if c != plugin.default_curriculum]
        lines.append(f"  {name:<11} {', '.join([plugin.default_curriculum, *others])}")
    lines += ["", "examples:"]
    for what, command in _EXAMPLES:
        lines += [f"  # {what}", f"  {command}"]
    lines += [
        "",
        "Every key is typed (curriculum_rl/config/schema.py) and overridable, e.g. algo.lr=5e-5;",
        "`task=<task> --help` lists a task's curricula, their parameters and its env options.",
    ]
    return "\n".join(lines)


def _fields(instance: object) -> list[str]:
    return [f"{f.name}={getattr(instance, f.name)!r}" for f in dataclasses.fields(instance)]


def task_help(name: str) -> str:
    """One task: description, curricula with their parameters, variants, metrics, env options and
    the params (knobs) its stages turn."""
    plugin = load_task(name)
    lines = [f"task {plugin.name}: {plugin.description}", "", "curricula (curriculum=<name>):"]
    for cname in plugin.curricula:
        generator = plugin.curricula[cname]
        doc = (inspect.getdoc(generator) or "").split("\n", 1)[0]
        params = [
            f"{p.name}={p.default!r}" if p.default is not inspect.Parameter.empty else p.name
            for p in inspect.signature(generator).parameters.values()
            if p.name != "base_params"  # given by the core, not by curriculum.params
        ]
        mark = " (default)" if cname == plugin.default_curriculum else ""
        lines.append(f"  {cname}{mark}: {doc}")
        if params:
            lines.append(f"      curriculum.params: {', '.join(params)}")
    if plugin.variants:
        lines += ["", f"variants (evaluate.on=...): {', '.join(plugin.variants)}"]
    metrics = ", ".join(m.name for m in plugin.metrics)
    lines += ["", f"metrics: {metrics} (primary: {plugin.primary_metric})", ""]
    lines.append("env options (task.env.<key>=..., run-wide):")
    lines += [f"  {item}" for item in _fields(plugin.default_env_config())]
    base = plugin.base_params()
    lines += ["", f"stage params ({type(base).__name__}; curriculum.stages entries):"]
    lines += [f"  {item}" for item in _fields(base)] or ["  (none declared)"]
    lines += ["", f"the resolved stages: curriculum-rl task={name} curriculum=<name> mode=show"]
    return "\n".join(lines)
