"""Checking joint-state inputs (q, qd, qdd) where they come in.

A state argument is a sequence of n joint values, shape (n,), or a batch of N
states, shape (N, n). The single-state path avoids numpy overhead: it returns a
plain list of floats. Everything else comes back as a float ndarray.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["parse_state", "parse_states"]

_FLOAT_TYPES = (float, int)


def _shape_error(name: str, n: int, shape: object) -> ValueError:
    return ValueError(f"{name} must have shape ({n},) or (N, {n}) (got {shape})")


def parse_state(name: str, x: Any, n: int) -> list[float] | np.ndarray:
    """Validate one state argument.

    Returns a list of n floats for a single state, or a float array of shape (N, n).
    Raises ValueError naming ``name`` for a wrong shape, non-numeric or non-finite input.
    """
    # Fast path: a float64 vector of the right length, or a short list/tuple of floats.
    if type(x) is np.ndarray:
        if x.shape == (n,) and x.dtype == np.float64:
            values = x.tolist()
            for v in values:
                if not math.isfinite(v):
                    raise ValueError(f"{name} contains a non-finite value")
            return values
    elif type(x) in (list, tuple) and len(x) == n:
        values = []
        ok = True
        for v in x:
            if type(v) in _FLOAT_TYPES:
                values.append(float(v))
            else:
                ok = False
                break
        if ok:
            for v in values:
                if not math.isfinite(v):
                    raise ValueError(f"{name} contains a non-finite value")
            return values
    return _parse_general(name, x, n)


def _parse_general(name: str, x: Any, n: int) -> list[float] | np.ndarray:
    try:
        arr = np.asarray(x)
    except (ValueError, TypeError):  # ragged nested lists and the like
        raise ValueError(f"{name} must be an array of numbers") from None
    if arr.dtype.kind not in "iuf":  # strings, objects, booleans and complex numbers
        raise ValueError(f"{name} must be an array of real numbers (got dtype {arr.dtype})")
    if arr.ndim not in (1, 2) or arr.shape[-1] != n:
        raise _shape_error(name, n, arr.shape)
    arr = arr.astype(np.float64, copy=False)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains a non-finite value")
    if arr.ndim == 1:
        return arr.tolist()
    return arr


def parse_states(n: int, **arguments: Any) -> tuple[bool, list[Any], tuple[int, ...]]:
    """Validate several state arguments together (keyword name -> value).

    Returns ``(single, values, lead)``. When every argument is a single state,
    ``single`` is True and ``values`` are lists of floats. Otherwise ``values`` are
    float arrays broadcast to a common shape ``lead + (n,)``, with ``lead = (N,)``.
    """
    parsed = [parse_state(name, value, n) for name, value in arguments.items()]
    if all(type(v) is list for v in parsed):
        return True, parsed, ()
    counts = {len(v) for v in parsed if type(v) is not list}
    if len(counts) > 1:
        shapes = ", ".join(
            f"{name} {np.shape(v)}" for name, v in zip(arguments, parsed, strict=True)
        )
        raise ValueError(f"state batches must have the same number of rows N (got {shapes})")
    big = counts.pop()
    arrays = [np.broadcast_to(np.asarray(v, dtype=np.float64), (big, n)) for v in parsed]
    return False, arrays, (big,)
