"""Reading rollout files back (format: :mod:`curriculum_rl.analysis.dataset`)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.extra import required_for
from curriculum_rl.analysis.rollout_format import (
    CACHE_BYTES,
    CACHE_SLOTS,
    FORMAT_NAME,
    EpisodeSelection,
    decode_key,
)

with required_for("reading and writing rollout datasets (curriculum_rl.analysis.dataset)"):
    import h5py


def _decode_attr(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


class RolloutDataset:
    """Read access to a rollout file; the file opens on first use and stays open until closed.

    Args:
        path: the ``.h5`` file written by :class:`RolloutWriter`.
        cache_bytes: HDF5 chunk cache per dataset (makes per-episode reads of one chunk cheap).
    """

    def __init__(self, path: str | os.PathLike, *, cache_bytes: int = CACHE_BYTES) -> None:
        self.path = Path(path)
        self._cache_bytes = cache_bytes
        self._file: h5py.File | None = None
        self._starts: np.ndarray | None = None
        self._lengths: np.ndarray | None = None
        self._keys: dict[str, dict[str, str]] = {}
        self._handles: dict[tuple[str, str], h5py.Dataset] = {}

    @property
    def h5(self) -> h5py.File:
        """The open :class:`h5py.File` (opened read-only on first access)."""
        if self._file is None:
            f = h5py.File(self.path, "r", rdcc_nbytes=self._cache_bytes, rdcc_nslots=CACHE_SLOTS)
            if _decode_attr(f.attrs.get("format")) != FORMAT_NAME:
                f.close()
                raise ValueError(f"{self.path} is not a {FORMAT_NAME} file")
            self._file = f
            self._starts = f["index/start"][:]
            self._lengths = f["index/length"][:]
            self._keys = {
                g: {str(ds.attrs.get("name", decode_key(k))): k for k, ds in f[g].items()}
                for g in ("steps", "episodes")
            }
        return self._file

    def _open(self) -> None:
        if self._file is None:
            _ = self.h5

    def close(self) -> None:
        """Close the file; a later access reopens it."""
        self._handles.clear()
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> RolloutDataset:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def attrs(self) -> dict[str, Any]:
        """File-level metadata; the JSON ``extra`` attribute is merged in."""
        raw = {k: _decode_attr(v) for k, v in self.h5.attrs.items()}
        extra = json.loads(raw.pop("extra", "{}") or "{}")
        return {**extra, **raw}

    @property
    def step_fields(self) -> list[str]:
        self._open()
        return sorted(self._keys["steps"])

    @property
    def episode_fields(self) -> list[str]:
        self._open()
        return sorted(self._keys["episodes"])

    @property
    def episode_lengths(self) -> np.ndarray:
        self._open()
        return self._lengths.copy()

    @property
    def episode_starts(self) -> np.ndarray:
        self._open()
        return self._starts.copy()

    @property
    def n_episodes(self) -> int:
        self._open()
        return int(self._lengths.shape[0])

    @property
    def n_steps(self) -> int:
        self._open()
        return int(self._lengths.sum())

    def __len__(self) -> int:
        return self.n_episodes

    def _dataset(self, group: str, name: str) -> h5py.Dataset:
        f = self.h5
        handle = self._handles.get((group, name))
        if handle is None:  # kept open so its chunk cache survives between per-episode reads
            try:
                handle = f[group][self._keys[group][name]]
            except KeyError:
                have = sorted(self._keys[group])
                raise KeyError(f"no {group[:-1]} field {name!r}; have {have}") from None
            self._handles[(group, name)] = handle
        return handle

    def shape(self, name: str) -> tuple[int, ...]:
        """Trailing shape of a per-step field."""
        return tuple(self._dataset("steps", name).shape[1:])

    def episode_indices(self, selection: EpisodeSelection = None) -> np.ndarray:
        """Normalise a selection (indices or boolean mask; ``None`` = all) to an index array."""
        n = self.n_episodes
        if selection is None:
            return np.arange(n)
        sel = np.asarray(selection)
        if sel.dtype == bool:
            if sel.shape != (n,):
                raise ValueError(f"episode mask has shape {sel.shape}, expected ({n},)")
            return np.flatnonzero(sel)
        sel = sel.astype(np.int64).reshape(-1)
        if sel.size and (sel.min() < -n or sel.max() >= n):
            raise IndexError(f"episode index out of range for {n} episodes")
        return np.where(sel < 0, sel + n, sel)

    def rows(self, episodes: EpisodeSelection = None) -> np.ndarray:
        """Row indices (into any per-step field) of the selected episodes, in selection order."""
        idx = self.episode_indices(episodes)
        lengths = self._lengths[idx]
        offsets = np.repeat(
            self._starts[idx] - np.concatenate([[0], np.cumsum(lengths)[:-1]]), lengths
        )
        return np.arange(int(lengths.sum()), dtype=np.int64) + offsets

    def row_episode(self, episodes: EpisodeSelection = None) -> np.ndarray:
        """Episode index of every row of the selection."""
        idx = self.episode_indices(episodes)
        return np.repeat(idx, self._lengths[idx])

    def row_step(self, episodes: EpisodeSelection = None) -> np.ndarray:
        """Step within its episode of every row of the selection."""
        idx = self.episode_indices(episodes)
        return self.rows(idx) - np.repeat(self._starts[idx], self._lengths[idx])

    def field(
        self,
        name: str,
        episodes: EpisodeSelection = None,
        *,
        columns: slice | Sequence[int] | None = None,
    ) -> np.ndarray:
        """A per-step field over the selected episodes, concatenated: ``[rows, *shape]``.

        Args:
            name: the field (e.g. ``"qpos"``, ``"reward/solved"``).
            episodes: selection (indices or mask); ``None`` = all episodes.
            columns: optional selection along the first trailing axis (e.g. ``slice(0, 23)``).
        """
        ds = self._dataset("steps", name)
        idx = self.episode_indices(episodes)
        total = self.n_steps
        if h5py.check_string_dtype(ds.dtype):
            out = ds.asstr()[:total].astype(str)[self.rows(idx)]
            return out if columns is None else out[:, columns]
        lengths = self._lengths[idx]
        out = np.empty((int(lengths.sum()), *ds.shape[1:]), ds.dtype)
        if out.shape[0] == 0:
            pass
        elif np.array_equal(idx, np.arange(self.n_episodes)):
            ds.read_direct(out, np.s_[0:total], np.s_[0:total])
        else:  # read each run of consecutive episodes straight into its place
            pos, i = 0, 0
            while i < len(idx):
                j = i
                while j + 1 < len(idx) and idx[j + 1] == idx[j] + 1:
                    j += 1
                a, b = int(self._starts[idx[i]]), int(self._starts[idx[j]] + self._lengths[idx[j]])
                ds.read_direct(out, np.s_[a:b], np.s_[pos : pos + b - a])
                pos, i = pos + b - a, j + 1
        if columns is not None:
            out = out[:, columns]
        return out

    def split(
        self,
        name: str,
        episodes: EpisodeSelection = None,
        *,
        columns: slice | Sequence[int] | None = None,
    ) -> list[np.ndarray]:
        """A per-step field as one array per selected episode."""
        idx = self.episode_indices(episodes)
        data = self.field(name, idx, columns=columns)
        return np.split(data, np.cumsum(self._lengths[idx])[:-1])

    def iter_episodes(
        self, fields: Sequence[str] | None = None, episodes: EpisodeSelection = None
    ) -> Iterator[dict[str, np.ndarray]]:
        """Yield ``{field: array [T, ...]}`` per selected episode, reading one episode at a time."""
        names = list(fields) if fields is not None else self.step_fields
        for e in self.episode_indices(episodes):
            a, b = self._starts[e], self._starts[e] + self._lengths[e]
            yield {n: self._dataset("steps", n)[a:b] for n in names}

    def episode(self, index: int, fields: Sequence[str] | None = None) -> dict[str, Any]:
        """All (or the named) per-step arrays of one episode, plus its per-episode values."""
        out: dict[str, Any] = next(self.iter_episodes(fields, [index]))
        for name in self.episode_fields:
            out.setdefault(name, self.episode_field(name, [index])[0])
        return out

    def episode_field(self, name: str, episodes: EpisodeSelection = None) -> np.ndarray:
        """A per-episode field, ``[episodes, *shape]`` (strings as a ``str`` array)."""
        ds = self._dataset("episodes", name)
        values = ds[:]
        if h5py.check_string_dtype(ds.dtype):
            values = ds.asstr()[:].astype(str)
        return values[self.episode_indices(episodes)]

    def episode_table(self, fields: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """Column table of the per-episode fields plus ``episode``, ``start`` and ``length``."""
        table = {
            "episode": np.arange(self.n_episodes),
            "start": self.episode_starts,
            "length": self.episode_lengths,
        }
        for name in fields if fields is not None else self.episode_fields:
            table[name] = self.episode_field(name)
        return table

    def broadcast(self, name: str, episodes: EpisodeSelection = None) -> np.ndarray:
        """A per-episode field repeated over each episode's steps: ``[rows, *shape]``."""
        idx = self.episode_indices(episodes)
        return np.repeat(self.episode_field(name, idx), self._lengths[idx], axis=0)

    def select(
        self,
        predicate: Callable[[dict[str, np.ndarray]], np.ndarray] | None = None,
        **conditions: Any,
    ) -> np.ndarray:
        """Indices of the episodes matching every condition.

        Each keyword names a per-episode field; its value is matched by equality, by membership if
        it is a list/tuple/set (for a scalar field; a vector field compares it as one vector),
        or, if callable, by calling it on the column (must return a boolean array).
        ``predicate`` receives the whole :meth:`episode_table`.

        Example:
            >>> ds.select(condition="cw", mass_1=lambda m: m > 0.15)  # doctest: +SKIP
        """
        mask = np.ones(self.n_episodes, dtype=bool)
        for name, want in conditions.items():
            column = self.episode_field(name)
            if callable(want):
                mask &= np.asarray(want(column), dtype=bool)
            elif column.ndim > 1:  # a vector field matches a vector on all its components
                equal = np.asarray(column == np.asarray(want))
                mask &= equal.reshape(len(column), -1).all(axis=1)
            elif isinstance(want, list | tuple | set | frozenset):
                mask &= np.isin(column, list(want))
            else:
                mask &= column == want
        if predicate is not None:
            mask &= np.asarray(predicate(self.episode_table()), dtype=bool)
        return np.flatnonzero(mask)

    def groups(self, name: str, episodes: EpisodeSelection = None) -> dict[str, np.ndarray]:
        """Episode indices per distinct value of a per-episode field (keys are ``str(value)``)."""
        idx = self.episode_indices(episodes)
        column = self.episode_field(name, idx)
        return {str(v): idx[column == v] for v in np.unique(column)}

    def __repr__(self) -> str:
        if not self.path.exists():
            return f"RolloutDataset({str(self.path)!r}, missing)"
        return (
            f"RolloutDataset({str(self.path)!r}, episodes={self.n_episodes}, "
            f"steps={self.n_steps}, fields={self.step_fields})"
        )
