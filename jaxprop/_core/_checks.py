"""Parameter checks that run at construction time, on concrete values only.

Models are pytrees: JAX rebuilds them with tracers inside `jit`, `vmap` and `grad`. The checks below look at a value
only when it is concrete, so that they never put Python control flow into traced code.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.core
import numpy as np


def is_concrete(x: Any) -> bool:
    """True if `x` holds actual numbers (not a JAX tracer)."""
    return not isinstance(x, jax.core.Tracer)


def concrete_value(x: Any) -> np.ndarray | None:
    """`x` as a NumPy array if it is concrete, otherwise None."""
    if not is_concrete(x):
        return None
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None


def check_finite(name: str, x: Any) -> None:
    """Raise a ValueError naming `name` if the concrete value `x` is not all finite."""
    value = concrete_value(x)
    if value is not None and not np.all(np.isfinite(value)):
        raise ValueError(f"{name} must be finite, got {value}")


def check_positive(name: str, x: Any) -> None:
    """Raise a ValueError naming `name` if the concrete value `x` is not finite and > 0."""
    check_finite(name, x)
    value = concrete_value(x)
    if value is not None and not np.all(value > 0):
        raise ValueError(f"{name} must be > 0, got {value}")


def check_nonnegative(name: str, x: Any) -> None:
    """Raise a ValueError naming `name` if the concrete value `x` is not finite and >= 0."""
    check_finite(name, x)
    value = concrete_value(x)
    if value is not None and np.any(value < 0):
        raise ValueError(f"{name} must be >= 0, got {value}")


#: The settings jaxprop accepts: name -> (low, high, unit). Beyond them a propeller is no propeller any more, and the
#: range of float64 (overflow of rho n^2 D^4, underflow of a finite-difference step), not the model, would decide
#: the answers: `jaxprop check paper --diameter 1e-300` said "all checks pass".
RANGES = {
    "diameter": (1e-3, 100.0, "m"),
    "rho": (0.5, 5000.0, "kg/m^3"),
    "n_max": (1e-3, 1000.0, "rev/s"),
    "v_max": (1e-3, 100.0, "m/s"),
    "origin_radius": (0.0, 100.0, "m/s"),
    "thrust": (1e-6, 1e7, "N"),
    "torque": (1e-9, 1e6, "N m"),
}


def check_range(name: str, value: Any, key: str | None = None) -> float:
    """`value` as a float if it is a real number within `RANGES[key or name]`; else a ValueError naming `name` and
    the range with its unit. For a symmetric bound (a grid axis from -N to N) pass the magnitude."""
    low, high, unit = RANGES[key or name]
    if isinstance(value, bool) or np.iscomplexobj(value):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a number, got {str(value)[:40]!r}") from None
    if not np.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number}")
    if low > 0 and not number > 0:
        raise ValueError(f"{name} must be > 0 (from {low:g} to {high:g} {unit}), got {number:g}")
    if low == 0 and number < 0:
        raise ValueError(f"{name} must be >= 0 (from 0 to {high:g} {unit}), got {number:g}")
    if not low <= number <= high:
        raise ValueError(f"{name} must be from {low:g} to {high:g} {unit}, got {number:g}")
    return number


def check_equal_vectors(owner: str, arrays: dict[str, Any], what: str = "coefficient arrays") -> int:
    """Raise a ValueError naming `owner` and the argument unless every array is 1-D, non-empty, of one length and
    (where concrete) finite; return that length."""
    lengths = {}
    for name, value in arrays.items():
        shape = np.shape(value)
        if len(shape) != 1 or shape[0] < 1:
            raise ValueError(f"{owner}: {name} must be a non-empty 1-D array, got shape {shape}")
        lengths[name] = shape[0]
    if len(set(lengths.values())) != 1:
        listed = ", ".join(f"{k}={v}" for k, v in lengths.items())
        raise ValueError(f"{owner}: {what} must have equal lengths, got {listed}")
    for name, value in arrays.items():
        check_finite(f"{owner}: {name}", value)
    return next(iter(lengths.values()))
