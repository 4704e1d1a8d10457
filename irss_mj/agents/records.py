"""Parameters by name for the compiled ticks: one record built from the config dataclasses.

A kernel reads ``c.state.object_distance.close_m`` or ``c.drive.max_wheel_speed``, where
``c`` is the one element of the structured array :func:`record` builds. The dtype is
derived from the dataclasses' fields, so a field is named once, where it is declared:

* a number becomes a float64, an int or a bool an int64 (every field 8 bytes, so the
  records stay aligned: numba's dispatch and loads are slower on unaligned ones);
* a nested dataclass (``StateConfig.object_distance``) becomes a nested record;
* a ``((name, value), ...)`` field (``ActionConfig.speed``) becomes a record by name
  (``c.actions.speed.intercept``);
* anything else (a name such as ``OpponentStyle.support``) is left out: the owner passes
  its code as a number.

Keyword arguments that are plain numbers or dicts (derived values such as the cosine of
an angle, or a kernel's mutable state) are taken as they are.

Kernels take the record's float64 view (:func:`flat`; numba dispatches a plain float
array fastest) and turn it back with ``params.view(SCHEMA)[0]``, ``SCHEMA`` the module's
:func:`record_dtype` of its configs' defaults. The dtype's scalar type is ``np.record``,
so ``c.name`` works compiled and as plain Python (``NUMBA_DISABLE_JIT=1``) alike.
"""

from __future__ import annotations

import dataclasses
import numbers

import numpy as np


def _fields(value) -> dict | None:
    """``{name: value}`` of a dataclass, a dict or a tuple of (name, number) pairs."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return dict(value)
    if (isinstance(value, tuple) and value
            and all(isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str)
                    and isinstance(p[1], numbers.Real) for p in value)):
        return dict(value)
    return None


def _layout(parts: dict) -> tuple[list, list]:
    """(dtype description, values) of the numeric leaves of ``parts``, in field order."""
    spec, values = [], []
    for name, value in parts.items():
        if isinstance(value, (bool, np.bool_, numbers.Integral)):
            spec.append((name, np.int64))
            values.append(int(value))
        elif isinstance(value, numbers.Real):
            spec.append((name, np.float64))
            values.append(float(value))
        else:
            inner = _fields(value)
            if inner is None:
                continue  # a name, not a number: its owner passes a code
            sub_spec, sub_values = _layout(inner)
            spec.append((name, np.dtype(sub_spec)))
            values.append(tuple(sub_values))
    return spec, values


def record_dtype(**parts) -> np.dtype:
    """The dtype :func:`record` builds from ``parts``: a kernel module's schema, derived
    once from its configs' defaults (kernels view their float64 argument as it)."""
    spec, _ = _layout(parts)
    return np.dtype((np.record, spec))


def record(n: int = 1, dtype: np.dtype | None = None, **parts) -> np.ndarray:
    """A structured array of ``n`` equal records of ``parts`` (see the module docstring),
    in ``dtype`` when given (the kernel's schema: the same names; numbers converted to
    its types, so an int given for a float field stays a float).

    ``record(state=StateConfig(), drive=limits.drive(), front_cos=0.7)[0].state.clear_width_m``
    """
    spec, values = _layout(parts)
    own = np.dtype((np.record, spec))
    if dtype is not None:
        if _names(own) != _names(dtype):
            raise ValueError(f"record fields {_names(own)} do not match {_names(dtype)}")
        own = dtype
    out = np.empty(n, dtype=own)
    out[:] = tuple(values)
    return out


def _names(dtype: np.dtype) -> tuple:
    if dtype.names is None:
        return ()
    return tuple((name, _names(dtype.fields[name][0])) for name in dtype.names)


def flat(rec: np.ndarray) -> np.ndarray:
    """The float64 view of a record array that kernels take (every field is 8 bytes); a
    kernel turns it back with ``params.view(SCHEMA)``, so numba dispatches on a plain
    float array (a structured argument costs about a microsecond more per call)."""
    return rec.view(np.float64)


def field_fields(geometry) -> dict[str, float]:
    """The field part of a tick's record: half length, half width and half goal width
    (m), the derived sizes the kernels use."""
    return {"half_length": geometry.half_length, "half_width": geometry.half_width,
            "half_goal_width": geometry.half_goal_width}


__all__ = ["field_fields", "flat", "record", "record_dtype"]
