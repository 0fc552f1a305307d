"""Print a stage list as a table: what each stage changes, and how it is promoted."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import Any

from curriculum_rl.curriculum.stage import Stage, params_diff


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return str(value)


def stage_rows(stages: Sequence[Stage]) -> list[dict[str, str]]:
    """One row per stage: index, name, params changes vs the previous stage, algo, criterion."""
    rows = []
    previous = None
    for i, stage in enumerate(stages):
        diff = params_diff(previous, stage.params) if previous is not None else {}
        changes = ", ".join(f"{k}={_fmt(v)}" for k, v in diff.items())
        if previous is None:
            changes = "(task defaults below)"
        rows.append(
            {
                "#": str(i),
                "stage": stage.name,
                "changes": changes or "-",
                "algo": ", ".join(f"{k}={_fmt(v)}" for k, v in stage.algo.items()) or "-",
                "promote when": stage.criterion.describe(),
            }
        )
        previous = stage.params
    return rows


def format_stage_table(stages: Sequence[Stage], width: int = 56) -> str:
    """The stage list as a plain-text table (long cells wrap), then the first stage's params."""
    rows = stage_rows(stages)
    cols = list(rows[0])
    cells = [{c: textwrap.wrap(r[c], width) or [""] for c in cols} for r in rows]
    widths = {c: max(len(c), *(len(x) for r in cells for x in r[c])) for c in cols}
    out = ["  ".join(c.ljust(widths[c]) for c in cols).rstrip()]
    out.append("  ".join("-" * widths[c] for c in cols))
    for r in cells:
        for k in range(max(len(v) for v in r.values())):
            parts = [(r[c][k] if k < len(r[c]) else "").ljust(widths[c]) for c in cols]
            out.append("  ".join(parts).rstrip())
    first = stages[0].params
    out.append("")
    out.append(f"stage 0 params ({type(first).__name__}):")
    out += [f"  {k} = {_fmt(v)}" for k, v in params_diff(None, first).items()]
    return "\n".join(out)
