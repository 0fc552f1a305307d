"""A pickle reader that builds only numpy arrays and plain containers.

Pickles from other tools (SB3's ``VecNormalize``, gym spaces) name classes to import and
callables to run; a crafted one can run any code on load. :func:`load_restricted` never imports
or calls what a pickle names, except numpy's own array constructors. Classes listed as *records*
(data classes whose state is all we want, e.g. ``VecNormalize``) become a :class:`Record`: a
plain ``dict`` of the pickled state that remembers the class name it stood for. Any other name is
refused with a one-line :class:`UnsafePickleError` that names the file.
"""

from __future__ import annotations

import collections
import io
import pickle
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np


class UnsafePickleError(ValueError):
    """A pickle refers to something outside the allowlist (nothing of it was run)."""


class Record(dict):
    """The pickled state of an allowlisted class, as a dict; ``class_name`` says which."""

    class_name = ""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__()
        self.args = args

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, tuple) and len(state) == 2:  # (__dict__, __slots__ values)
            for part in state:
                if isinstance(part, dict):
                    self.update(part)
        elif isinstance(state, dict):
            self.update(state)
        else:
            self["__state__"] = state


def _numpy_constructors() -> dict[str, Any]:
    multiarray = np._core.multiarray if hasattr(np, "_core") else np.core.multiarray
    out: dict[str, Any] = {"numpy.ndarray": np.ndarray, "numpy.dtype": np.dtype}
    for module in ("numpy.core.multiarray", "numpy._core.multiarray"):
        out[f"{module}._reconstruct"] = multiarray._reconstruct
        out[f"{module}.scalar"] = multiarray.scalar
    return out


# Real objects a pickle may build: numpy arrays/scalars/dtypes and plain containers.
_CONSTRUCTORS: dict[str, Any] = {
    **_numpy_constructors(),
    "collections.OrderedDict": collections.OrderedDict,
    "builtins.set": set,
    "builtins.frozenset": frozenset,
    "builtins.complex": complex,
    "builtins.bytearray": bytearray,
}


def _record_type(name: str) -> type[Record]:
    return type("Record", (Record,), {"class_name": name})


class _RestrictedUnpickler(pickle.Unpickler):
    def __init__(self, file: io.BufferedIOBase, source: str, records: frozenset[str]) -> None:
        super().__init__(file)
        self.source, self.records = source, records

    def find_class(self, module: str, name: str) -> Any:
        qualified = f"{module}.{name}"
        if qualified in _CONSTRUCTORS:
            return _CONSTRUCTORS[qualified]
        if qualified in self.records:
            return _record_type(qualified)
        raise UnsafePickleError(
            f"{self.source}: refusing to load {qualified} (this reader builds only numpy arrays "
            "and plain containers); nothing in the file was run"
        )


def load_restricted(path: str | Path, records: Iterable[str] = ()) -> Any:
    """Unpickle ``path`` with the allowlist above; ``records`` are the fully qualified class
    names to read as :class:`Record` dicts.

    Raises:
        UnsafePickleError: the pickle names anything else.
        ValueError: the file is not a (complete) pickle.
        OSError: it cannot be read.
    """
    path = Path(path)
    data = path.read_bytes()
    try:
        return _RestrictedUnpickler(io.BytesIO(data), str(path), frozenset(records)).load()
    except UnsafePickleError:
        raise
    except (pickle.UnpicklingError, EOFError, AttributeError, IndexError, TypeError) as exc:
        raise ValueError(
            f"{path} is not a readable pickle ({type(exc).__name__}: {exc}); it may be truncated"
        ) from None
