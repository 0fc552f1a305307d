"""Rollout datasets: one HDF5 file per recording, written one episode at a time.

A recorder opens a :class:`RolloutWriter`, calls :meth:`RolloutWriter.append_episode` once per
episode with that episode's per-step arrays and per-episode values, and closes it; the episode
goes straight to disk, so nothing accumulates in memory beyond the episode being appended. The
analyses read it back with :class:`RolloutDataset`, which opens the file lazily and returns a
field as one concatenated ``[rows, *shape]`` array, as per-episode slices, or restricted to a
selection of episodes (e.g. ``condition == "cw"``).

File layout (format ``curriculum_rl.rollouts``, version 1)::

    path                      shape / type              meaning
    ------------------------  ------------------------  -------------------------------------------
    /  (attrs)                format, format_version,   file-level metadata; ``extra`` holds any
                              task, checkpoint,         further attributes as JSON
                              variant, seed,
                              created_at, extra
    /index/start              int64 [E]                 first row of episode e in every /steps field
    /index/length             int64 [E]                 number of steps of episode e
    /steps/<key>              [N, *shape]               one per-step field, rows of all episodes
                                                        back to back (N = sum of lengths); chunked
                                                        along rows, shuffle + compression
    /episodes/<key>           [E, *shape]               one per-episode field (scalars, vectors,
                                                        or UTF-8 strings)

``<key>`` is the field name with ``%`` and ``/`` percent-encoded (``reward/solved`` is stored as
``reward%2Fsolved``, so that ``reward`` and ``reward/<term>`` can coexist); each dataset also
carries its original name in ``attrs["name"]``. Floating per-step fields are stored as float32 by
default (``float_dtype=None`` keeps the input dtype); integers, booleans and per-episode fields
keep theirs. ``/index`` is written last for every episode, so a file cut off mid-episode still
reads back every complete episode (rows past ``start[-1] + length[-1]`` are ignored, and reopening
with ``append=True`` trims them).

Measured with ``python bench/dataset_io.py`` (this project's 2-core CPU VM, local disk, reads
from the page cache; 1,000 episodes x 200 steps, 17 fields, 1,933 float32 per step = 1.55 GB raw,
smooth signals plus noise; one run, and repeated runs on this VM vary by up to 2x)::

    compression       write (MB/s)   file      read lstm_c          its cw half   lstm_c episode
                                               [200k x 256], 205 MB  (500 eps)     by episode
    ----------------  -------------  --------  -------------------  ------------  --------------
    auto (default)    10.4 s (148)   1.55 GB   0.60 s               0.38 s        0.06 s
    lzf + shuffle     15.7 s (98)    1.42 GB   1.00 s               0.78 s        0.55 s
    gzip-4 + shuffle  58.6 s (26)    1.29 GB   1.79 s               1.37 s        0.84 s
    none              5.1 s (304)    1.55 GB   1.03 s               0.64 s        0.05 s

The writer's process peaked at 95 MB RSS (51 MB after imports) for the whole 1,000 episodes: memory
does not grow with the recording. Float activations barely compress (their float32 mantissas are
noise), hence ``"auto"``: floats stored chunked but uncompressed, everything else LZF.

Example:
    >>> with RolloutWriter("run.h5", task="baoding", seed=0) as w:  # doctest: +SKIP
    ...     w.append_episode({"qpos": qpos, "action": act}, {"condition": "cw", "mass_1": 0.15})
    >>> ds = RolloutDataset("run.h5")  # doctest: +SKIP
    >>> ds.field("qpos", episodes=ds.select(condition="cw")).shape  # doctest: +SKIP
"""

from __future__ import annotations

from curriculum_rl.analysis.reader import RolloutDataset
from curriculum_rl.analysis.results import jsonable, write_csv, write_json
from curriculum_rl.analysis.rollout_format import (
    FORMAT_NAME,
    FORMAT_VERSION,
    EpisodeSelection,
    FieldSpec,
    decode_key,
    encode_key,
)
from curriculum_rl.analysis.writer import RolloutWriter

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "EpisodeSelection",
    "FieldSpec",
    "RolloutDataset",
    "RolloutWriter",
    "decode_key",
    "encode_key",
    "jsonable",
    "write_csv",
    "write_json",
]
