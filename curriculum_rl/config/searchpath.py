"""Hydra search-path plugin adding every installed task plugin's ``conf/`` directory."""

from __future__ import annotations

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin


class TaskConfigSearchPath(SearchPathPlugin):
    """Appends task plugins' config directories (found without importing the plugins)."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        from curriculum_rl.registry import task_config_dirs

        for directory in task_config_dirs():
            search_path.append(provider="curriculum-rl-task", path=f"file://{directory}")
