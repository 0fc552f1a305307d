"""Streaming writer of rollout files (format: :mod:`curriculum_rl.analysis.dataset`)."""

from __future__ import annotations

import datetime as _dt
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_rl.analysis.extra import required_for
from curriculum_rl.analysis.results import jsonable
from curriculum_rl.analysis.rollout_format import (
    CACHE_SLOTS,
    FORMAT_NAME,
    FORMAT_VERSION,
    WRITE_CACHE_BYTES,
    FieldSpec,
    as_array,
    decode_key,
    encode_key,
    h5_dtype,
    spec_from,
    storage_dtype,
)

with required_for("reading and writing rollout datasets (curriculum_rl.analysis.dataset)"):
    import h5py


def _check_value(kind: str, name: str, arr: np.ndarray, shape: tuple, spec: FieldSpec) -> None:
    if shape != spec.shape:
        raise ValueError(f"{kind} field {name!r}: shape {shape} != schema shape {spec.shape}")
    if (arr.dtype.kind == "O") != (spec.dtype.kind == "O") or not np.can_cast(
        arr.dtype, spec.dtype, casting="same_kind"
    ):
        raise TypeError(f"{kind} field {name!r}: dtype {arr.dtype} does not fit {spec.dtype}")


class RolloutWriter:
    """Streams episodes into a rollout HDF5 file (see the module docstring for the layout).

    Field names, shapes and dtypes are taken from ``step_schema`` / ``episode_schema`` when given,
    otherwise from the first appended episode; every later episode must provide exactly the same
    fields with the same trailing shapes. Each :meth:`append_episode` resizes the on-disk datasets
    and writes into them; the writer keeps no reference to the arrays it was given.

    Args:
        path: the ``.h5`` file to create (or extend, with ``append=True``).
        task, checkpoint, variant, seed: file-level metadata.
        attrs: further JSON-serialisable metadata, stored in the root attribute ``extra``.
        step_schema, episode_schema: optional ``{name: (shape, dtype)}`` declared up front.
        compression: ``"auto"`` (default: LZF for integer, boolean and string fields, none for
            floats, which compress by only ~9% at 3-5x the read time; see the benchmark),
            ``"lzf"``, ``"gzip"`` (all fields, with byte shuffle) or ``None``.
        compression_opts: gzip level (0-9).
        float_dtype: storage dtype of floating per-step fields; ``None`` keeps the input dtype.
        chunk_bytes: target size of one chunk of a per-step field.
        append: reopen an existing file and continue after its last complete episode.
        overwrite: replace an existing file instead of refusing.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        task: str = "",
        checkpoint: str = "",
        variant: str = "",
        seed: int | None = None,
        attrs: Mapping[str, Any] | None = None,
        step_schema: Mapping[str, tuple[Sequence[int], Any]] | None = None,
        episode_schema: Mapping[str, tuple[Sequence[int], Any]] | None = None,
        compression: str | None = "auto",
        compression_opts: int | None = None,
        float_dtype: Any = np.float32,
        chunk_bytes: int = 512 << 10,
        append: bool = False,
        overwrite: bool = False,
    ) -> None:
        self.path = Path(path)
        self._float_dtype = None if float_dtype is None else np.dtype(float_dtype)
        if compression not in ("auto", "lzf", "gzip", None):
            raise ValueError(
                f"compression must be 'auto', 'lzf', 'gzip' or None, not {compression!r}"
            )
        self._compression = compression
        self._compression_opts = compression_opts
        self._chunk_bytes = int(chunk_bytes)
        self._step_specs: dict[str, FieldSpec] | None = None
        self._episode_specs: dict[str, FieldSpec] | None = None
        self._handles: dict[tuple[str, str], h5py.Dataset] = {}
        if append and self.path.exists():
            self._file = h5py.File(
                self.path, "a", rdcc_nbytes=WRITE_CACHE_BYTES, rdcc_nslots=CACHE_SLOTS
            )
            self._resume()
            return
        if self.path.exists() and not overwrite:
            raise FileExistsError(f"{self.path} exists (pass overwrite=True or append=True)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = h5py.File(
            self.path, "w", rdcc_nbytes=WRITE_CACHE_BYTES, rdcc_nslots=CACHE_SLOTS
        )
        root = self._file.attrs
        root["format"] = FORMAT_NAME
        root["format_version"] = FORMAT_VERSION
        root["task"] = task
        root["checkpoint"] = str(checkpoint)
        root["variant"] = variant
        root["seed"] = -1 if seed is None else int(seed)
        root["created_at"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        root["extra"] = json.dumps(jsonable(dict(attrs or {})))
        for name in ("index", "steps", "episodes"):
            self._file.create_group(name)
        for name in ("start", "length"):
            self._file["index"].create_dataset(
                name, (0,), np.int64, maxshape=(None,), chunks=(4096,)
            )
        self.n_episodes = 0
        self.n_steps = 0
        if step_schema is not None:
            self._create_steps(
                {k: FieldSpec(tuple(s), self._step_dtype(d)) for k, (s, d) in step_schema.items()}
            )
        if episode_schema is not None:
            self._create_episodes(
                {k: FieldSpec(tuple(s), storage_dtype(d)) for k, (s, d) in episode_schema.items()}
            )

    def _handle(self, group: str, name: str) -> h5py.Dataset:
        # Handles stay open: closing a dataset flushes its chunk cache, so re-opening it per
        # episode would recompress the partially filled last chunk on every append.
        key = (group, name)
        if key not in self._handles:
            self._handles[key] = self._file[group][encode_key(name)]
        return self._handles[key]

    def _step_dtype(self, dtype: Any) -> np.dtype:
        dt = storage_dtype(dtype)
        return self._float_dtype if dt.kind == "f" and self._float_dtype is not None else dt

    def _resume(self) -> None:
        idx = self._file["index"]
        self.n_episodes = int(idx["length"].shape[0])
        lengths = idx["length"][:]
        self.n_steps = int(idx["start"][-1] + lengths[-1]) if self.n_episodes else 0
        specs: dict[str, dict[str, FieldSpec]] = {"steps": {}, "episodes": {}}
        for group in ("steps", "episodes"):
            for key, ds in self._file[group].items():
                rows = self.n_steps if group == "steps" else self.n_episodes
                if ds.shape[0] != rows:  # left over from an interrupted append
                    ds.resize(rows, axis=0)
                dtype = np.dtype(object) if h5py.check_string_dtype(ds.dtype) else ds.dtype
                specs[group][decode_key(key)] = FieldSpec(ds.shape[1:], dtype)
        self._step_specs = specs["steps"] or None
        self._episode_specs = specs["episodes"] or None

    def _create_steps(self, specs: dict[str, FieldSpec]) -> None:
        group = self._file["steps"]
        for name, spec in specs.items():
            row_bytes = max(1, int(np.prod(spec.shape, dtype=np.int64)) * spec.dtype.itemsize)
            rows = int(np.clip(self._chunk_bytes // row_bytes, 64, 65536))
            compression = self._compression
            if compression == "auto":
                compression = None if spec.dtype.kind == "f" else "lzf"
            ds = group.create_dataset(
                encode_key(name),
                shape=(0, *spec.shape),
                maxshape=(None, *spec.shape),
                dtype=h5_dtype(spec),
                chunks=(rows, *spec.shape),
                compression=compression,
                compression_opts=self._compression_opts if compression == "gzip" else None,
                shuffle=compression is not None,
            )
            ds.attrs["name"] = name
        self._step_specs = specs

    def _create_episodes(self, specs: dict[str, FieldSpec]) -> None:
        group = self._file["episodes"]
        for name, spec in specs.items():
            ds = group.create_dataset(
                encode_key(name),
                shape=(0, *spec.shape),
                maxshape=(None, *spec.shape),
                dtype=h5_dtype(spec),
                chunks=(1024, *spec.shape),
            )
            ds.attrs["name"] = name
        self._episode_specs = specs

    @staticmethod
    def _check(kind: str, specs: Mapping[str, FieldSpec], values: Mapping[str, np.ndarray]) -> None:
        if set(specs) != set(values):
            missing, extra = sorted(set(specs) - set(values)), sorted(set(values) - set(specs))
            raise KeyError(
                f"{kind} fields differ from the schema: missing {missing}, extra {extra}"
            )

    def append_episode(
        self, step_fields: Mapping[str, Any], episode_fields: Mapping[str, Any] | None = None
    ) -> int:
        """Write one episode and return its index.

        Args:
            step_fields: ``{name: array [T, *shape]}``, the same ``T`` for every field.
            episode_fields: ``{name: scalar | array | str}`` for this episode.
        """
        if self._file is None:
            raise RuntimeError("writer is closed")
        steps = {k: as_array(v) for k, v in step_fields.items()}
        episode = {k: as_array(v) for k, v in (episode_fields or {}).items()}
        lengths = {k: (v.shape[0] if v.ndim else None) for k, v in steps.items()}
        if not steps or len(set(lengths.values())) != 1 or None in lengths.values():
            raise ValueError(f"step fields need one common leading length, got {lengths}")
        t = next(iter(lengths.values()))
        if t == 0:
            raise ValueError("an episode needs at least one step")
        if self._step_specs is None:
            self._create_steps({k: spec_from(v, self._float_dtype, True) for k, v in steps.items()})
        if self._episode_specs is None:
            self._create_episodes({k: spec_from(v, None, False) for k, v in episode.items()})
        self._check("step", self._step_specs, steps)
        self._check("episode", self._episode_specs, episode)
        for name, arr in steps.items():
            _check_value("step", name, arr, arr.shape[1:], self._step_specs[name])
        for name, arr in episode.items():
            _check_value("episode", name, arr, arr.shape, self._episode_specs[name])

        n, e = self.n_steps, self.n_episodes
        for name, arr in steps.items():
            ds = self._handle("steps", name)
            if ds.shape[0] < n + t:
                # Grow geometrically, whole chunks at a time: resizing on every episode makes
                # HDF5 evict and recompress the partially filled chunk each time (3-10x slower).
                rows = ds.chunks[0]
                want = max(n + t, int(1.25 * ds.shape[0]))
                ds.resize(-(-want // rows) * rows, axis=0)
            ds[n : n + t] = arr.astype(self._step_specs[name].dtype, copy=False)
        for name, arr in episode.items():
            ds = self._handle("episodes", name)
            ds.resize(e + 1, axis=0)
            ds[e] = arr
        # The index goes last: an episode counts only once all its fields are on disk.
        for name, value in (("start", n), ("length", t)):
            ds = self._handle("index", name)
            ds.resize(e + 1, axis=0)
            ds[e] = value
        self.n_steps += t
        self.n_episodes += 1
        return e

    def update_attrs(self, attrs: Mapping[str, Any]) -> None:
        """Add or replace file-level metadata (merged into the JSON ``extra`` attribute)."""
        if self._file is None:
            raise RuntimeError("writer is closed")
        extra = json.loads(self._file.attrs.get("extra", "{}") or "{}")
        extra.update(jsonable(dict(attrs)))
        self._file.attrs["extra"] = json.dumps(extra)

    def flush(self) -> None:
        """Push buffered chunks to the file."""
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        """Trim the over-allocated rows, flush and close the file (idempotent)."""
        if self._file is not None:
            for ds in self._file["steps"].values():
                if ds.shape[0] != self.n_steps:
                    ds.resize(self.n_steps, axis=0)
            self._handles.clear()
            self._file.close()
            self._file = None

    def __enter__(self) -> RolloutWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
