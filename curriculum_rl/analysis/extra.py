"""The ``analysis`` extra: the packages only the analyses use, and the error when one is missing.

Training, evaluation, ``mode=show``, ``import-sb3`` and the task plugins import none of them, so
they are not core dependencies; ``pip install 'curriculum-rl[analysis]'`` installs them (the
``dev`` extra has all but umap-learn). An analysis module imports them inside
:func:`required_for`, which turns a missing one into :class:`MissingAnalysisDependency`, one line
that names what needs it and the install command; ``curriculum-rl-analyze`` prints that line with
the command's name.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

INSTALL = "pip install 'curriculum-rl[analysis]'"

PACKAGES = {  # import name -> distribution, for everything in the extra
    "h5py": "h5py",
    "scipy": "scipy",
    "sklearn": "scikit-learn",
    "threadpoolctl": "threadpoolctl",
    "umap": "umap-learn",
}


class MissingAnalysisDependency(ModuleNotFoundError):
    """A package of the ``analysis`` extra is not installed (``package``: its distribution)."""

    def __init__(self, message: str, *, package: str, name: str | None = None) -> None:
        super().__init__(message, name=name)
        self.package = package


def extra_package(exc: BaseException) -> str | None:
    """The distribution of the ``analysis`` extra that ``exc`` says is missing, else ``None``."""
    if isinstance(exc, MissingAnalysisDependency):
        return exc.package
    if isinstance(exc, ModuleNotFoundError) and exc.name:
        return PACKAGES.get(exc.name.split(".")[0])
    return None


def missing_message(needed_by: str, package: str) -> str:
    return f"{needed_by} needs {package}, which is not installed: {INSTALL}"


@contextmanager
def required_for(needed_by: str) -> Iterator[None]:
    """Imports inside this block that fail for a package of the extra raise
    :class:`MissingAnalysisDependency` saying that ``needed_by`` needs it; others pass through."""
    try:
        yield
    except ModuleNotFoundError as exc:
        package = extra_package(exc)
        if package is None or isinstance(exc, MissingAnalysisDependency):
            raise
        raise MissingAnalysisDependency(
            missing_message(needed_by, package), package=package, name=exc.name
        ) from exc
