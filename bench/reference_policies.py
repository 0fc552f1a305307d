"""The authors' own trained policies as the yardstick: ours vs MyoSuite, side by side.

Each given sb3-contrib ``RecurrentPPO`` checkpoint (a folder with ``policy.pth`` + its
``VecNormalize`` pickle ``env.pkl``, as the reference stored its steps, or a ``model.zip`` with
``--vecnormalize``) is evaluated deterministically on the task variants it was trained for
(``trained``: the step's own ``config.json`` env kwargs, see
``curriculum_rl_tasks.baoding.reference_config``; or any plugin variant such as ``P1``, or a stage
of ``sds``), with the same episode count and seed:

* in this project's Baoding env, through ``curriculum-rl import-sb3``'s conversion (the imported
  checkpoint is what ``mode=eval`` would load);
* where ``--myosuite-python`` names a Python with ``myosuite==3.0.0`` (MyoSuite needs
  gymnasium < 1.3, so it lives in a venv of its own), in MyoSuite 3.0's Baoding env with the
  reference's custom-env semantics emulated (``bench/myosuite_baoding_eval.py``).

Prints one row per (policy, variant, env) and the ratio of our solved fraction to MyoSuite's and
the difference of mean episode lengths.

Usage::

    python bench/reference_policies.py                                  # step 01, ours only
    python bench/reference_policies.py --myosuite-python /path/msenv/bin/python
    python bench/reference_policies.py MODEL_DIR ... --variants trained,P1 --episodes 50
    python bench/reference_policies.py --env rsi=above_hand             # an env option changed
    python bench/reference_policies.py --variants "trained+rsi_probability=0+overlap_probability=1"
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
DEFAULT_POLICY = REPO.parent / "shared" / "reference" / "sds-step01-policy"
MYOSUITE_SCRIPT = REPO / "bench" / "myosuite_baoding_eval.py"


def cpu_name() -> str:
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def variant_params(spec: str, model_dir: Path) -> Any:
    """Params of a variant ``NAME[+field=value...]``: ``trained`` (the step's ``config.json``),
    a plugin variant or an ``sds`` stage name, with the named params fields replaced."""
    import ast
    import dataclasses

    name, *changes = spec.split("+")
    params = _named_params(name, model_dir)
    for change in changes:
        key, _, value = change.partition("=")
        params = dataclasses.replace(params, **{key: ast.literal_eval(value)})
    return params


def _named_params(name: str, model_dir: Path) -> Any:
    from curriculum_rl_tasks.baoding import curricula
    from curriculum_rl_tasks.baoding.plugin import PLUGIN
    from curriculum_rl_tasks.baoding.reference_config import params_from_reference_config

    if name == "trained":
        config = model_dir / "config.json" if model_dir.is_dir() else None
        if config is None or not config.is_file():
            raise SystemExit(f"{model_dir} has no config.json; name a variant or sds stage")
        return params_from_reference_config(json.loads(config.read_text()))
    if name in PLUGIN.variants:
        return PLUGIN.variants[name]
    stages = {s.name: s.params for s in curricula.sds()}
    if name in stages:
        return stages[name]
    raise SystemExit(
        f"unknown variant {name!r}: trained, {', '.join(PLUGIN.variants)} or an sds stage"
    )


def vecnormalize_of(model: Path, given: str | None) -> Path:
    if given:
        return Path(given)
    for name in ("env.pkl", "vecnormalize.pkl"):
        if model.is_dir() and (model / name).is_file():
            return model / name
    raise SystemExit(f"no VecNormalize pickle beside {model}; pass --vecnormalize")


def evaluate_ours(
    model: Path, vecnorm: Path, params: Any, episodes: int, seed: int, env_overrides: list[str]
) -> dict[str, Any]:
    from curriculum_rl.interop.sb3 import import_sb3
    from curriculum_rl.train.checkpoint import load_checkpoint_context
    from curriculum_rl.train.evaluation import run_episodes

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        overrides = tuple(f"task.env.{o}" for o in env_overrides)
        result = import_sb3(model, vecnorm, Path(tmp) / "run", "baoding", "sds", 0, overrides)
        ctx = load_checkpoint_context(result.checkpoint)
    env = ctx.make_env(10, params, seed)
    start = time.perf_counter()
    try:
        env.set_params(params)
        stats = run_episodes(env, ctx.actor, episodes, seed, exact=True)
    finally:
        env.close()
    return summarise(stats["episode_length"], stats["solved_fraction"], time.perf_counter() - start)


def summarise(lengths: np.ndarray, solved: np.ndarray, seconds: float) -> dict[str, Any]:
    lengths, solved = np.asarray(lengths, float), np.asarray(solved, float)
    return {
        "episodes": len(lengths),
        "mean_episode_length": float(lengths.mean()),
        "episode_length_sem": float(lengths.std(ddof=1) / np.sqrt(len(lengths))),
        "solved_fraction": float(solved.mean()),
        "solved_fraction_sem": float(solved.std(ddof=1) / np.sqrt(len(solved))),
        "seconds": seconds,
    }


def evaluate_myosuite(
    python: str, model: Path, vecnorm: Path, params: Any, episodes: int, seed: int
) -> dict[str, Any]:
    from curriculum_rl.interop.sb3 import read_vecnormalize

    stats = read_vecnormalize(vecnorm)
    with tempfile.TemporaryDirectory() as tmp:
        tmp_dir = Path(tmp)
        policy = _policy_file(model, tmp_dir)
        norm = tmp_dir / "obs_norm.npz"
        np.savez(
            norm,
            obs_mean=stats.obs_mean.numpy(),
            obs_var=stats.obs_var.numpy(),
            clip_obs=stats.clip_obs,
            epsilon=stats.epsilon,
        )
        out = tmp_dir / "result.json"
        command = [python, str(MYOSUITE_SCRIPT), "--policy", str(policy), "--normalizer"]
        command += [str(norm), "--params", json.dumps(params_json(params))]
        command += ["--episodes", str(episodes), "--seed", str(seed), "--out", str(out)]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"MyoSuite side failed:\n{done.stderr[-3000:]}")
        result = json.loads(out.read_text())
    summary = summarise(result["episode_lengths"], result["solved_fractions"], result["seconds"])
    summary["env"] = result.get("env", "myosuite")
    return summary


def _policy_file(model: Path, tmp: Path) -> Path:
    if model.is_dir():
        return model / "policy.pth"
    if zipfile.is_zipfile(model) and model.suffix == ".zip":
        with zipfile.ZipFile(model) as archive:
            target = tmp / "policy.pth"
            target.write_bytes(archive.read("policy.pth"))
            return target
    return model


def params_json(p: Any) -> dict[str, Any]:
    """The MyoSuite side's ``--params`` (JSON has no infinity: a static period is "inf")."""
    period = p.period
    if isinstance(period, float) and period == float("inf"):
        period = "inf"
    return {
        "period": list(period) if isinstance(period, tuple) else period,
        "task": p.task,
        "rsi_probability": p.rsi_probability,
        "init_angle_limit": p.init_angle_limit,
        "overlap_probability": p.overlap_probability,
        "x_radius": list(p.x_radius),
        "y_radius": list(p.y_radius),
        "ball_mass": list(p.ball_mass),
        "ball_radius": list(p.ball_radius),
        "ball_friction_delta": list(p.ball_friction_delta),
        "finger_noise": p.finger_noise,
        "drop_threshold": p.drop_threshold,
        "success_radius": p.success_radius,
        "weights": {
            "pos_dist_1": p.weight_pos_dist_1,
            "pos_dist_2": p.weight_pos_dist_2,
            "alive": p.weight_alive,
            "solved": p.weight_solved,
            "act_reg": p.weight_act_reg,
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("models", nargs="*", default=[str(DEFAULT_POLICY)])
    parser.add_argument("--vecnormalize", help="VecNormalize pickle (default: env.pkl beside)")
    parser.add_argument("--variants", default="trained", help="comma-separated variants")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--myosuite-python", help="a Python with myosuite==3.0.0")
    parser.add_argument("--env", action="append", default=[], help="our task.env option k=v")
    parser.add_argument("--json", help="also write the rows to this JSON file")
    args = parser.parse_args()

    print(f"CPU: {cpu_name()}; {args.episodes} deterministic episodes per row, seed {args.seed}")
    if args.env:
        print(f"our env options: {', '.join(args.env)}")
    variants = args.variants.split(",")
    width = max(10, *(len(v) for v in variants))
    header = (
        f"{'policy':<18} {'variant':<{width}} {'env':<9} {'length':>14} {'solved fraction':>17}"
    )
    print(header)
    rows = []
    for model_arg in args.models:
        model = Path(model_arg)
        vecnorm = vecnormalize_of(model, args.vecnormalize)
        for variant in variants:
            params = variant_params(variant, model)
            results = {
                "ours": evaluate_ours(model, vecnorm, params, args.episodes, args.seed, args.env)
            }
            if args.myosuite_python:
                results["myosuite"] = evaluate_myosuite(
                    args.myosuite_python, model, vecnorm, params, args.episodes, args.seed
                )
            for env_name, r in results.items():
                length = f"{r['mean_episode_length']:.1f} ± {r['episode_length_sem']:.1f}"
                solved = f"{r['solved_fraction']:.3f} ± {r['solved_fraction_sem']:.3f}"
                name = model.name or str(model)
                print(f"{name[:18]:<18} {variant:<{width}} {env_name:<9} {length:>14} {solved:>17}")
                rows.append({"policy": str(model), "variant": variant, "env": env_name, **r})
            if "myosuite" in results:
                ours, theirs = results["ours"], results["myosuite"]
                ratio = ours["solved_fraction"] / max(theirs["solved_fraction"], 1e-12)
                diff = ours["mean_episode_length"] - theirs["mean_episode_length"]
                print(
                    f"  ours / MyoSuite solved fraction {ratio:.3f}; length difference {diff:+.1f}"
                )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
