"""The run config's groups that come from the task plugins, stored in Hydra's ConfigStore.

The core's own groups (``algo``, ``collector``, ``eval``, ``logger``, ``checkpoint``, ``hydra``)
are YAML presets in ``curriculum_rl/conf``; everything a task contributes is Python data on its
:class:`~curriculum_rl.registry.TaskPlugin`, and :func:`register_configs` turns it into config
nodes before anything composes a config (the CLI, :mod:`curriculum_rl.config.precheck`, tests):

* ``config_schema``: the typed schema, :class:`~curriculum_rl.config.schema.Config`;
* ``task/<task>`` (package ``_global_``): ``task.name`` (the plugin's name) and the plugin's
  :attr:`~curriculum_rl.registry.TaskPlugin.run_config` (``task.env`` defaults and the task's
  ``algo``/``eval``/... settings);
* ``curriculum/<name>`` for ``default``, ``none`` and every curriculum of every task: each holds
  only ``name``, so tasks offering curricula of one name share one node harmlessly;
* ``task_curriculum/<task>_<curriculum>`` (package ``_global_``, picked by the root config's
  ``optional task_curriculum: ${task}_${curriculum}``): ``curriculum.params``, the defaults of
  that task's stage generator, read from its signature
  (:func:`~curriculum_rl.run_objects.generator_defaults`), so a composed (and a run's saved)
  config lists the parameters its curriculum ran with. ``curriculum=default`` has none: its
  params stay empty, so ``curriculum.name=<other>`` on top of it takes the other's defaults.

Every installed task is registered, which imports every plugin. A plugin that fails to load
gets a ``task`` node holding only its name: choosing it composes, and loading it then fails with
its :class:`~curriculum_rl.registry.BrokenPluginError` (entry point and cause), as it should.
"""

from __future__ import annotations

from typing import Any

from curriculum_rl.config.job_dirname import register_resolver
from curriculum_rl.config.schema import Config
from curriculum_rl.registry import TaskPlugin, load_installed
from curriculum_rl.run_objects import config_value, generator_defaults

# The groups this module fills; emptied first, so the store holds exactly the installed tasks.
_PLUGIN_GROUPS = ("task", "curriculum", "task_curriculum")
# Curriculum choices of every task: the task's default one and the no-curriculum ablation.
_CORE_CURRICULA = ("default", "none")


def register_configs() -> None:
    """Store the schema and every installed task's configs in Hydra's ConfigStore (idempotent:
    tasks installed or removed since the last call are added or dropped)."""
    from hydra.core.config_store import ConfigStore

    register_resolver()  # the multirun job folder's name (conf/config.yaml)
    store = ConfigStore.instance()
    for group in _PLUGIN_GROUPS:
        store.repo.pop(group, None)
    store.store(name="config_schema", node=Config)
    for name in _CORE_CURRICULA:
        store.store(group="curriculum", name=name, node={"name": name})
    for name, plugin in load_installed().items():
        if not isinstance(plugin, TaskPlugin):  # broken: its error comes when it is loaded
            store.store(group="task", name=name, node={"task": {"name": name}}, package="_global_")
            continue
        for group, option, node in plugin_nodes(plugin):
            package = None if group == "curriculum" else "_global_"
            store.store(group=group, name=option, node=node, package=package)


def plugin_nodes(plugin: TaskPlugin) -> list[tuple[str, str, dict[str, Any]]]:
    """``(group, option, node)`` of every config node ``plugin`` contributes."""
    run_config = config_value(plugin.run_config)
    task = {"name": plugin.name, **dict(run_config.pop("task", None) or {})}
    nodes = [("task", plugin.name, {"task": task, **run_config})]
    for name, generator in plugin.curricula.items():
        nodes.append(("curriculum", name, {"name": name}))
        params = generator_defaults(generator)
        if params:
            nodes.append(
                ("task_curriculum", f"{plugin.name}_{name}", {"curriculum": {"params": params}})
            )
    return nodes
