"""A run's life cycle around the loop: stopping gracefully on a signal, recording how a run
that does not end normally ended, the progress bar."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from curriculum_rl.train.checkpoint import Counters, list_checkpoints
from curriculum_rl.train.collection import EnvWorkerError
from curriculum_rl.train.ppo import TrainingDivergedError
from curriculum_rl.train.run_dir import RunDir

_STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGUSR2") if hasattr(signal, name)
)


class Stopped(Exception):
    """Raised out of the loop after a requested stop has been checkpointed."""


class GracefulStop:
    """SIGINT/SIGTERM/SIGUSR2 (Ctrl-C, a SLURM preemption, submitit's warning before the time
    limit) finish the iteration, then stop with a checkpoint and hand the signal to the handler
    installed before (submitit's requeue); a second SIGINT stops at once. Only installed in the
    main thread."""

    def __init__(self) -> None:
        self.requested: str | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = signal.Signals(signum).name
        print(
            f"\n{self.requested}: stopping with a checkpoint after this rollout "
            "(press Ctrl-C again to stop now)",
            file=sys.stderr,
        )

    def chain(self) -> None:
        """Call the handler that was installed before ours for the requested signal (e.g. a
        cluster launcher's requeue handler), once the checkpoint is written."""
        sig = signal.Signals[self.requested] if self.requested else None
        previous = self._previous.get(sig) if sig is not None else None
        if callable(previous) and previous is not signal.default_int_handler:
            previous(int(sig), None)

    def __enter__(self) -> GracefulStop:
        if threading.current_thread() is threading.main_thread():
            for sig in _STOP_SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


@contextmanager
def recorded_ending(run: RunDir, counters: Counters) -> Iterator[None]:
    """Record how a run that does not end normally ended: a requested stop (already
    checkpointed, :class:`Stopped`) leaves as ``KeyboardInterrupt``; a second interrupt logs
    ``interrupted`` with the last checkpoint; a fault (non-finite values, a dead env worker)
    logs ``fault`` and is raised again naming the frames and the last good checkpoint."""
    try:
        yield
    except Stopped:
        raise KeyboardInterrupt from None
    except KeyboardInterrupt:  # a second interrupt: stop at once, keep what was saved
        last = list_checkpoints(run.checkpoints)
        run.event("interrupted", frames=counters.frames, checkpoint=str(last[-1]) if last else None)
        raise
    except (TrainingDivergedError, EnvWorkerError) as exc:
        run.event("fault", error=type(exc).__name__, message=str(exc), frames=counters.frames)
        last = list_checkpoints(run.checkpoints)
        hint = f"; the last good checkpoint is {last[-1]}" if last else ""
        raise type(exc)(f"{exc} (at {counters.frames} frames){hint}") from exc


def progress_bar(cfg: Any, initial: int) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=int(cfg.total_frames),
        initial=initial,
        unit="frames",
        unit_scale=True,
        disable=not cfg.logger.progress,
        dynamic_ncols=True,
        smoothing=0.1,
    )
