"""Shared pieces of the block library: parameter validation and complex-step-safe
scalar helpers used by the kernels.

Every block is a ``control.NonlinearIOSystem`` with named inputs, outputs and states and
its parameters in ``sys.params``. Its equations are numba-compiled scalar kernels in the
block's own module; the python-control block and the fast engine call the same kernels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fahv_analysis.kernel import kernel


class BlockParameterError(ValueError):
    """A block was built with a malformed parameter (message names block and parameter)."""


def check_finite(block: str, name: str, value: float) -> float:
    """``value`` as a finite float, else :class:`BlockParameterError`.

    Parameters
    ----------
    block : str
        Name of the block (for the error message).
    name : str
        Name of the parameter (for the error message).

    value : float
        The value, in the parameter's unit.
    """
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise BlockParameterError(
            f"block {block!r}: parameter {name!r}: {value!r} is not a number"
        ) from exc
    if not math.isfinite(v):
        raise BlockParameterError(f"block {block!r}: parameter {name!r}: {value!r} is not finite")
    return v


def check_positive(block: str, name: str, value: float) -> float:
    """``value`` as a finite float > 0, else :class:`BlockParameterError`.

    Parameters
    ----------
    block : str
        Name of the block (for the error message).
    name : str
        Name of the parameter (for the error message).

    value : float
        The value, in the parameter's unit.
    """
    v = check_finite(block, name, value)
    if not v > 0.0:
        raise BlockParameterError(f"block {block!r}: parameter {name!r}: {value!r} must be > 0")
    return v


def check_limits(block: str, name: str, lower: float, upper: float) -> tuple[float, float]:
    """A finite interval with ``lower < upper``, else :class:`BlockParameterError`.

    Parameters
    ----------
    block : str
        Name of the block (for the error message).
    name : str
        Name of the parameter (for the error message).

    lower, upper : float
        The interval's ends, in the unit of the limited signal.
    """
    lo = check_finite(block, name + ".lower", lower)
    hi = check_finite(block, name + ".upper", upper)
    if not lo < hi:
        raise BlockParameterError(
            f"block {block!r}: parameter {name!r}: limits reversed (lower {lo!r} >= upper {hi!r})"
        )
    return lo, hi


def check_array(
    block: str, name: str, value: Sequence[float] | np.ndarray, shape: tuple[int | None, ...]
) -> np.ndarray:
    """A finite float64 array of the given shape (``None`` = any length).

    Parameters
    ----------
    block : str
        Name of the block (for the error message).
    name : str
        Name of the parameter (for the error message).

    value : sequence of float or ndarray
        The values, in the parameter's unit.
    shape : tuple of int or None
        Expected shape; ``None`` for an axis of any length.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise BlockParameterError(f"block {block!r}: parameter {name!r}: not numeric") from exc
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        raise BlockParameterError(
            f"block {block!r}: parameter {name!r}: wrong shape {arr.shape}, expected "
            f"{tuple('any' if s is None else s for s in shape)}"
        )
    if not np.all(np.isfinite(arr)):
        raise BlockParameterError(
            f"block {block!r}: parameter {name!r}: contains non-finite values"
        )
    return np.ascontiguousarray(arr)


def check_sign(block: str, name: str, value: float) -> float:
    """A control direction: exactly +1 or -1.

    Parameters
    ----------
    block : str
        Name of the block (for the error message).
    name : str
        Name of the parameter (for the error message).

    value : float
        The direction, +1 or -1 [-].
    """
    v = check_finite(block, name, value)
    if v not in (1.0, -1.0):
        raise BlockParameterError(
            f"block {block!r}: parameter {name!r}: {value!r} must be +1 or -1"
        )
    return v


@kernel
def cs_abs(x):
    """``|x|`` that keeps the complex-step derivative: ``x sign(Re x)``."""
    if x.real >= 0.0:
        return x
    return -x


def block_params(block: str, **values) -> tuple[dict[str, object], dict[str, str]]:
    """Parameters of a block keyed ``"<block>.<name>"``, and the key of each name.

    python-control merges the parameter dicts of all subsystems of an interconnect, so
    every key must be unique across blocks; prefixing with the block name makes it so.

    Parameters
    ----------
    block : str
        Name of the block (the keys' prefix).
    **values
        The parameters, ``name=value`` (values in their own units).
    """
    keys = {k: f"{block}.{k}" for k in values}
    return {keys[k]: v for k, v in values.items()}, keys
