"""``curriculum-rl-analyze``: record rollout datasets and run the paper's analyses on them.

Subcommands (``curriculum-rl-analyze <command> --help`` for all options)::

    record    CHECKPOINT --out FILE.h5 [--preset P | --on V[,V]] [--episodes N]
    presets   CHECKPOINT|TASK                 list a task's recording presets and variants
    synergies DATASET --out DIR               Table 3: PCs for 85% / 95% explained variance
    csi       CHECKPOINT --pcs DATASET --out DIR [--on V] [--episodes N] [--k SPEC]
    muscles   DATASET --out DIR [--field F]   active muscles vs activation threshold
    tangling  DATASET --out DIR               tangling Q per layer
    umap      DATASET --out DIR               3D UMAP per layer (needs umap-learn)
    decode    DATASET --out DIR               per-layer decoding + direction from pose PCs
    report    CHECKPOINT --out DIR [--dataset DATASET | --preset P | --on V]

Every analysis writes JSON and CSV numbers and a PNG figure into its output directory and prints
a short summary; errors (missing checkpoint, missing field, unknown preset, a package of the
``analysis`` extra not installed) print one line and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

EXIT_USAGE = 2


def parse_k(spec: str | None) -> list[int] | None:
    """CSI points: ``"0,1,5"`` or an inclusive range ``"start:stop[:step]"`` (``None``: all)."""
    if spec is None:
        return None
    out: list[int] = []
    for part in spec.split(","):
        part = part.strip()
        if ":" in part:
            bits = [int(b) for b in part.split(":")]
            start, stop, step = (bits + [1])[:3] if len(bits) == 2 else bits
            out.extend(range(start, stop + 1, step))
        elif part:
            out.append(int(part))
    return out


def _say(lines: Sequence[str]) -> None:
    for line in lines:
        print(line)


def _progress(label: str) -> Any:
    marks: set[int] = set()

    def show(done: int, total: int) -> None:
        tenth = done * 10 // max(1, total)
        if tenth not in marks and (tenth > 0 or done == total):
            marks.add(tenth)
            print(f"{label}: {done}/{total} episodes", file=sys.stderr, flush=True)

    return show


def _record(args: argparse.Namespace) -> None:
    from curriculum_rl.analysis.recorder import record_rollouts

    out = Path(args.out)
    if out.exists() and not args.overwrite:
        raise FileExistsError(f"{out} exists (pass --overwrite to replace it)")
    if args.preset is None and args.on is None:
        raise ValueError("record needs --preset NAME or --on VARIANT[,VARIANT...]")
    result = record_rollouts(
        args.checkpoint,
        out,
        preset=args.preset,
        on=args.on,
        episodes=args.episodes,
        num_envs=args.num_envs,
        seed=args.seed,
        overwrite=args.overwrite,
        on_episode=_progress("record"),
    )
    from curriculum_rl.analysis.results import write_json

    write_json(out.with_suffix(".json"), result)
    _say(result.summary_lines())


def _presets(args: argparse.Namespace) -> None:
    from curriculum_rl import load_task
    from curriculum_rl.analysis.presets import describe, presets_for

    target = Path(args.target)
    if target.exists():
        from curriculum_rl.analysis.recorder import checkpoint_context

        plugin = checkpoint_context(target).plugin
    else:
        plugin = load_task(args.target)
    found = presets_for(plugin)
    print(f"task {plugin.name}: variants {', '.join(plugin.variants) or 'none'}")
    _say([f"  {line}" for line in describe(found)] or ["  no recording presets"])


def _dataset(args: argparse.Namespace) -> Any:
    from curriculum_rl.analysis.report_sections import open_dataset

    return open_dataset(args.dataset)


def _synergies(args: argparse.Namespace) -> None:
    from curriculum_rl.analysis.report_sections import run_synergies

    section = run_synergies(
        _dataset(args),
        args.out,
        condition_field=args.condition_field,
        muscle_signal=args.muscle_signal,
    )
    _say(section.lines)


def _muscles(args: argparse.Namespace) -> None:
    from curriculum_rl.analysis.report_sections import run_muscles

    section = run_muscles(
        _dataset(args),
        args.out,
        field_name=args.field,
        report_threshold=args.threshold,
        condition_field=args.condition_field,
    )
    _say(section.lines)


def _tangling(args: argparse.Namespace) -> None:
    from curriculum_rl.analysis.report_sections import run_tangling

    layers = args.layers.split(",") if args.layers else None
    _say(run_tangling(_dataset(args), args.out, layers=layers, frequency=args.frequency).lines)


def _umap(args: argparse.Namespace) -> None:
    from curriculum_rl.analysis.report_sections import run_umap

    section = run_umap(
        _dataset(args),
        args.out,
        layers=args.layers.split(",") if args.layers else None,
        condition_field=args.condition_field,
        max_rows=args.max_rows,
    )
    _say(section.lines)


def _decode(args: argparse.Namespace) -> None:
    from curriculum_rl.analysis.report_sections import AnalysisError, run_decoding, run_direction

    ds = _dataset(args)
    section = run_decoding(
        ds,
        args.out,
        layers=args.layers.split(",") if args.layers else None,
        targets=args.targets.split(",") if args.targets else None,
        condition_field=args.condition_field,
        max_rows=args.max_rows or None,
        group_by_episode=args.group_by_episode,
        standardize=args.standardize,
        shuffle=not args.unshuffled,
    )
    _say(section.lines)
    try:
        direction = run_direction(
            ds, args.out, condition_field=args.condition_field, standardize=args.standardize
        )
        _say(direction.lines)
    except AnalysisError as exc:
        print(f"direction decoding skipped: {exc}")


def _csi(args: argparse.Namespace) -> None:
    from curriculum_rl.analysis.csi_runner import run_csi
    from curriculum_rl.analysis.report_sections import open_dataset

    def progress(order: str, k: int, mean: float, sem: float) -> None:
        print(f"csi {order} k={k}: {mean:.3f} ± {sem:.3f}", file=sys.stderr, flush=True)

    section = run_csi(
        args.checkpoint,
        [open_dataset(p) for p in args.pcs],
        args.out,
        on=args.on,
        episodes=args.episodes,
        num_envs=args.num_envs,
        seed=args.seed,
        orders=args.orders.split(",") if args.orders else None,
        k_removed=parse_k(args.k),
        keep_mean=not args.around_origin,
        actions=args.actions,
        send=args.send,
        progress=progress,
    )
    _say(section.lines)


def _report(args: argparse.Namespace) -> None:
    from curriculum_rl.analysis.report import make_report

    if args.dataset is not None and (args.preset or args.on):
        raise ValueError("pass --dataset or --preset/--on, not both")
    report = make_report(
        args.checkpoint,
        args.out,
        dataset=args.dataset,
        preset=args.preset,
        on=args.on,
        episodes=args.episodes,
        num_envs=args.num_envs,
        seed=args.seed,
        csi_episodes=args.csi_episodes,
        csi_pcs=args.csi_pcs,
        csi_on=args.csi_on,
        csi_k=parse_k(args.csi_k),
        csi_actions=args.csi_actions,
        csi_send=args.csi_send,
        skip=args.skip.split(",") if args.skip else (),
        max_rows=args.max_rows or None,
        umap_rows=args.umap_rows,
        group_by_episode=args.group_by_episode,
        muscle_signal=args.muscle_signal,
        log=lambda line: print(line, file=sys.stderr, flush=True),
    )
    _say(report.summary_lines())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="curriculum-rl-analyze",
        description="Record rollout datasets of a checkpoint and analyse them (numbers + figures).",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def recording(p: argparse.ArgumentParser, default_envs: int = 16) -> None:
        p.add_argument("--num-envs", type=int, default=default_envs, help="envs in lockstep")
        p.add_argument("--seed", type=int, default=0, help="env seed (part i: seed + i)")

    def what(p: argparse.ArgumentParser) -> None:
        p.add_argument("--preset", help="a recording preset of the task (see `presets`)")
        p.add_argument("--on", help="variant(s) to record, comma-separated (or a stage / last)")
        p.add_argument("--episodes", type=int, help="episodes per variant (default: preset / 100)")

    def dataset(p: argparse.ArgumentParser) -> None:
        p.add_argument("dataset", help="a rollout dataset (.h5) written by `record`")
        p.add_argument("--out", required=True, help="output directory")

    def muscle_signal(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--muscle-signal",
            default="excitation",
            choices=["excitation", "activation"],
            help="excitation = ctrl, the reference's muscle_act (default); "
            "activation = muscle_act, MuJoCo's activation state",
        )

    def csi_clipping(p: argparse.ArgumentParser, prefix: str = "") -> None:
        p.add_argument(
            f"--{prefix}actions",
            default="clipped",
            choices=["clipped", "raw"],
            help="PCs of / projection of the actions clipped to [-1, 1] (reference) or raw",
        )
        p.add_argument(
            f"--{prefix}send",
            default="unclipped",
            choices=["unclipped", "clipped"],
            help="projected actions go to the env unclipped (reference) or clipped",
        )

    def condition(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--condition-field",
            help="per-episode field to group / decode by (default: condition, else variant)",
        )

    p = sub.add_parser("record", help="record a checkpoint's rollouts into a dataset")
    p.add_argument("checkpoint", help="checkpoint file or run directory")
    p.add_argument("--out", required=True, help="the .h5 file to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    what(p)
    recording(p)
    p.set_defaults(run=_record)

    p = sub.add_parser("presets", help="list a task's recording presets and variants")
    p.add_argument("target", help="a checkpoint, run directory or task name")
    p.set_defaults(run=_presets)

    p = sub.add_parser("synergies", help="PCs for 85%% / 95%% explained variance (Table 3)")
    dataset(p)
    condition(p)
    muscle_signal(p)
    p.set_defaults(run=_synergies)

    p = sub.add_parser("csi", help="control subspace inactivation in the simulator")
    p.add_argument("checkpoint", help="checkpoint file or run directory")
    p.add_argument(
        "--pcs", required=True, action="append", help="dataset(s) whose actions give the PCs"
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--on", help="variant(s) to evaluate on (default: the PC dataset's)")
    p.add_argument("--episodes", type=int, default=20, help="episodes per variant and point")
    p.add_argument("--k", help="components removed: '0,2,4' or inclusive 'start:stop[:step]'")
    p.add_argument("--orders", help="best_to_worst,worst_to_best (default both)")
    p.add_argument(
        "--around-origin", action="store_true", help="project through 0 (Eq. 2), not the mean"
    )
    csi_clipping(p)
    recording(p)
    p.set_defaults(run=_csi)

    p = sub.add_parser("muscles", help="active muscles vs activation threshold")
    dataset(p)
    p.add_argument(
        "--field",
        default="excitation",
        help="excitation (= ctrl, the reference's; default), activation (= muscle_act) "
        "or a field name",
    )
    p.add_argument("--threshold", type=float, default=0.05, help="reported threshold")
    condition(p)
    p.set_defaults(run=_muscles)

    p = sub.add_parser("tangling", help="tangling Q per layer")
    dataset(p)
    p.add_argument("--layers", help="comma-separated per-step fields (default: all layers)")
    p.add_argument("--frequency", type=float, help="control frequency (Hz; default from data)")
    p.set_defaults(run=_tangling)

    p = sub.add_parser("umap", help="3D UMAP of each layer's activity (needs umap-learn)")
    dataset(p)
    p.add_argument("--layers", help="comma-separated per-step fields (default: all layers)")
    p.add_argument("--max-rows", type=int, help="rows per layer (default 5000; 0: all)")
    condition(p)
    p.set_defaults(run=_umap)

    p = sub.add_parser("decode", help="per-layer decoding and direction from pose PCs")
    dataset(p)
    p.add_argument("--layers", help="comma-separated input fields (default: all layers)")
    p.add_argument("--targets", help="comma-separated per-episode targets (default: varying)")
    p.add_argument("--max-rows", type=int, default=20_000, help="row budget (0: all rows)")
    p.add_argument("--group-by-episode", action="store_true", help="hold out whole episodes")
    p.add_argument(
        "--standardize", action="store_true", help="standardise the logistic decoders' inputs"
    )
    p.add_argument(
        "--unshuffled", action="store_true", help="unshuffled stratified folds for the condition"
    )
    condition(p)
    p.set_defaults(run=_decode)

    p = sub.add_parser("report", help="record (if needed) and run every analysis")
    p.add_argument("checkpoint", help="checkpoint file or run directory")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--dataset", help="analyse this recording instead of recording one")
    what(p)
    recording(p)
    p.add_argument("--csi-episodes", type=int, default=20, help="CSI episodes per variant/point")
    p.add_argument("--csi-pcs", action="append", help="dataset(s) for the CSI basis")
    p.add_argument("--csi-on", help="variant(s) CSI evaluates on")
    p.add_argument("--csi-k", help="CSI points, as csi --k")
    csi_clipping(p, "csi-")
    p.add_argument("--skip", help="analyses to leave out, comma-separated")
    p.add_argument("--max-rows", type=int, default=20_000, help="decoders' row budget (0: all)")
    p.add_argument("--umap-rows", type=int, help="UMAP rows per layer (default 5000; 0: all)")
    p.add_argument("--group-by-episode", action="store_true", help="decoders hold out episodes")
    muscle_signal(p)
    p.set_defaults(run=_report)
    return parser


def _user_errors() -> tuple[type[BaseException], ...]:
    from curriculum_rl.registry import BrokenPluginError, TaskNotFoundError
    from curriculum_rl.train.checkpoint import CheckpointError

    return (
        ValueError,
        KeyError,
        FileExistsError,
        FileNotFoundError,
        CheckpointError,
        TaskNotFoundError,
        BrokenPluginError,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``curriculum-rl-analyze``; returns the exit status."""
    args = build_parser().parse_args(argv)
    import torch

    torch.set_num_threads(1)
    try:
        args.run(args)
    except _user_errors() as exc:
        if args.debug:
            raise
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"curriculum-rl-analyze {args.command}: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except ModuleNotFoundError as exc:  # a package of the analysis extra: one line, not a trace
        from curriculum_rl.analysis.extra import (
            MissingAnalysisDependency,
            extra_package,
            missing_message,
        )

        package = extra_package(exc)
        if package is None or args.debug:
            raise
        command = f"curriculum-rl-analyze {args.command}"
        if isinstance(exc, MissingAnalysisDependency):
            line = str(exc)  # names the module that needs it and the install command
        else:
            line = missing_message("this command", package)
        print(f"{command}: error: {line}", file=sys.stderr)
        return EXIT_USAGE
    return 0


if __name__ == "__main__":
    sys.exit(main())
