"""The one way irss-mj compiles its per-step kernels.

Every kernel module (``agents``, ``sensing``, ``tasks``) writes its per-tick laws as plain
Python on floats and small arrays and decorates them with :func:`jit`. With numba (a
dependency) they are compiled once and cached on disk (``cache=True``) and release the GIL
(``nogil=True``); without numba, or with ``NUMBA_DISABLE_JIT=1`` (the CI step that runs the
kernel tests as plain Python), the same functions run uncompiled. There is no second
implementation to keep in step: the decorated function *is* the law.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

try:
    from numba import njit as _njit
except ImportError:  # pragma: no cover - numba is a dependency; this keeps imports working
    _njit = None

#: True when kernels are compiled (numba importable and ``NUMBA_DISABLE_JIT`` unset).
COMPILED = False
if _njit is not None:
    from numba.core import config as _config

    COMPILED = not _config.DISABLE_JIT


def jit(f: F | None = None, *, inline: bool = False):
    """``f`` compiled by numba (``cache=True, nogil=True``), or ``f`` itself where numba is
    missing or disabled. ``@jit(inline=True)``: a small kernel other kernels call per
    element, inlined into them (numba's ``inline="always"``: no call and no reference
    counting of its array arguments per call)."""
    if f is None:
        return lambda g: jit(g, inline=inline)
    if _njit is None:
        return f
    if inline:
        return _njit(cache=True, nogil=True, inline="always")(f)
    return _njit(cache=True, nogil=True)(f)


__all__ = ["COMPILED", "jit"]
