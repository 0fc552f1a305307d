"""Package layout only; all metadata lives in pyproject.toml.

`tasks/` is installed under the unique import name `curriculum_rl_tasks`, and the repository's
`conf/` as the package `curriculum_rl.conf`, so the console script finds its Hydra configs from any
working directory after a non-editable install.
"""

from setuptools import find_packages, setup

core = find_packages(include=["curriculum_rl", "curriculum_rl.*"])
tasks = [
    "curriculum_rl_tasks" + name[len("tasks") :]
    for name in find_packages(include=["tasks", "tasks.*"])
]
config = ["curriculum_rl.conf"]

setup(
    packages=core + tasks + config,
    package_dir={"curriculum_rl_tasks": "tasks", "curriculum_rl.conf": "conf"},
    package_data={
        "curriculum_rl": ["py.typed"],
        "curriculum_rl.gymnasium_task": ["conf/*/*.yaml"],
        "curriculum_rl.conf": ["*.yaml", "*/*.yaml"],
        **{name: ["*.md", "conf/*.yaml", "conf/*/*.yaml"] for name in tasks},
    },
    include_package_data=False,
)
