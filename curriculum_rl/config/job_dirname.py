"""The folder name of a multirun job: its overrides, short enough for any file system.

Hydra names a job's folder after every override of the command line (``hydra.job.
override_dirname``), so a sweep with a few ``curriculum.params_for.*`` settings exceeds the
255-byte limit of a file name and the sweep dies creating its first job. Past
:data:`MAX_CHARS`, the name keeps the overrides that tell the jobs of a grid apart to a reader
(task, curriculum, seed) and a hash of the whole set; the job's number prefixes it, and the
job's ``config.yaml`` and ``.hydra/overrides.yaml`` keep every override.
"""

from __future__ import annotations

import hashlib

MAX_CHARS = 120
KEPT_KEYS = ("task", "curriculum", "seed")
RESOLVER = "job_dirname"


def job_dirname(override_dirname: str) -> str:
    """``override_dirname`` itself when it is at most :data:`MAX_CHARS` long, else the kept
    overrides and ``overrides-<hash>`` (e.g. ``curriculum=sds,seed=0,overrides-3f2a91c0``)."""
    if len(override_dirname) <= MAX_CHARS:
        return override_dirname
    kept = [
        item
        for item in override_dirname.split(",")
        if item.split("=", 1)[0].lstrip("+~") in KEPT_KEYS
    ]
    digest = hashlib.sha1(override_dirname.encode()).hexdigest()[:8]
    head = ",".join(kept)[: MAX_CHARS - len(",overrides-") - len(digest)]
    return ",".join([*([head] if head else []), f"overrides-{digest}"])


def register_resolver() -> None:
    """Make ``${job_dirname:...}`` available to the configs (idempotent)."""
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver(RESOLVER):
        OmegaConf.register_new_resolver(RESOLVER, job_dirname)
