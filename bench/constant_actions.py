"""What a curriculum's stages give without a policy: constant and random actions, per stage.

A stage that a constant action already solves (a relaxed hand: action -1 on every muscle)
teaches nothing, and a policy that starts far from that action first has to unlearn its start
before the stage can promote. This prints, for every stage of a task's curriculum, the task's
episode statistics under fixed action rules, stepping the task's own env directly (its default
env config, ``--episodes`` episodes per rule and stage):

* ``a=-1`` (zero excitation under the MyoHand's muscle map), ``a=0``, ``a=<v>`` from
  ``--constants``;
* ``random``: uniform in ``[-1, 1]`` every step.

Usage::

    python bench/constant_actions.py --task hand_pose --curriculum init_distance \\
        --param final=paper --episodes 32
"""

from __future__ import annotations

import argparse

import numpy as np


def parse_value(text: str) -> object:
    """A ``--param`` value as YAML reads it: ``3``, ``0.5``, ``true``, ``[0.1, 0.2]``, ``paper``."""
    import yaml

    return yaml.safe_load(text)


def run_rule(env: object, rule: str, episodes: int, rng: np.random.Generator) -> dict[str, float]:
    """Mean episode statistics of ``episodes`` episodes under one action rule."""
    n, size = env.num_envs, env.action_size
    stats: dict[str, list[float]] = {}
    done_count = 0
    env.reset()
    while done_count < episodes:
        if rule == "random":
            action = rng.uniform(-1.0, 1.0, (n, size))
        else:
            action = np.full((n, size), float(rule))
        result = env.step(action)
        done = np.asarray(result.terminated) | np.asarray(result.truncated)
        if done.any():
            for key, values in result.episode.items():
                stats.setdefault(key, []).extend(np.asarray(values)[done].tolist())
            done_count += int(done.sum())
            env.reset(done)
    return {key: float(np.mean(values[:episodes])) for key, values in stats.items()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", required=True)
    parser.add_argument("--curriculum", default=None, help="default: the task's default")
    parser.add_argument(
        "--param", action="append", default=[], help="curriculum parameter KEY=VALUE (repeat)"
    )
    parser.add_argument("--constants", default="-1,0", help="constant actions, comma-separated")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    import torch

    from curriculum_rl.registry import load_task
    from curriculum_rl.run_objects import build_curriculum

    torch.set_num_threads(1)
    plugin = load_task(args.task)
    name = args.curriculum or plugin.default_curriculum
    params = {}
    for item in args.param:
        key, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--param takes KEY=VALUE, got {item!r}")
        params[key] = parse_value(value)
    stages = build_curriculum(plugin, {"name": name, "params": params}).stages
    rules = [c.strip() for c in args.constants.split(",") if c.strip()] + ["random"]
    metrics = [m.name for m in plugin.metrics]
    given = " " + " ".join(args.param) if args.param else ""
    print(f"task {args.task}, curriculum {name}{given}: {args.episodes} episodes per row")
    print(f"{'stage':<20} {'actions':<8} " + " ".join(f"{m:>16}" for m in metrics))
    for stage in stages:
        env = plugin.env_type(args.num_envs, stage.params, plugin.env_config_type(), args.seed)
        try:
            for rule in rules:
                rng = np.random.default_rng(args.seed)
                row = run_rule(env, rule, args.episodes, rng)
                label = rule if rule == "random" else f"a={rule}"
                values = " ".join(f"{row.get(m, float('nan')):>16.3f}" for m in metrics)
                print(f"{stage.name:<20} {label:<8} {values}", flush=True)
        finally:
            env.close()


if __name__ == "__main__":
    main()
