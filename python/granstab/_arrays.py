"""The one validator family: every user input (arrays, numbers, choices)
passes through these before it reaches the core. Each raises InvalidInput
(a ValueError and a TypeError) with the field's name and the value."""

from __future__ import annotations

import math
import numbers
import warnings

import numpy as np

from .errors import InvalidInput


def _shape_text(shape: tuple) -> str:
    return "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def float_array(name: str, value, shape: tuple) -> np.ndarray:
    """A C-contiguous float64 array (no copy when `value` already is one) of
    the given shape (None in `shape` matches any length) with finite
    entries. Complex values are refused, not cast."""
    if value is None:
        raise InvalidInput(f"{name}: an array is required, got None")
    raw = value if isinstance(value, np.ndarray) else None
    if raw is None:
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"{name}: expected an array of numbers ({exc})") from None
    if np.iscomplexobj(raw):
        raise InvalidInput(f"{name}: expected real numbers, got dtype {raw.dtype}")
    if raw.dtype.kind not in "iuf":
        raise InvalidInput(f"{name}: expected an array of numbers, got dtype {raw.dtype}")
    arr = np.ascontiguousarray(raw, dtype=np.float64)
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        raise InvalidInput(f"{name}: expected shape {_shape_text(shape)}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.unravel_index(int(np.argmax(~np.isfinite(arr))), arr.shape)
        raise InvalidInput(f"{name}: values must be finite (found NaN or inf: {arr[bad]} at {tuple(map(int, bad))})")
    return arr


def positive_array(name: str, value, shape: tuple) -> np.ndarray:
    """float_array with every entry > 0; the message names the first that is not."""
    arr = float_array(name, value, shape)
    if np.any(arr <= 0):
        k = int(np.argmax(arr.ravel() <= 0))
        raise InvalidInput(f"{name}: must be positive (entry {k} is {arr.ravel()[k]})")
    return arr


def index_array(name: str, value) -> np.ndarray:
    """A 1-d int64 array of particle indices (integral floats accepted)."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name}: expected an array of integers ({exc})") from None
    if arr.ndim != 1:
        raise InvalidInput(f"{name}: expected a 1-d array, got shape {arr.shape}")
    integral_floats = (
        np.issubdtype(arr.dtype, np.floating) and np.all(np.isfinite(arr)) and np.all(arr == np.round(arr))
    )
    if arr.size and not np.issubdtype(arr.dtype, np.integer) and not integral_floats:
        raise InvalidInput(f"{name}: expected integer particle indices, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=np.int64)


def real_number(
    name: str, value, positive: bool = False, minimum: float | None = None, below: float | None = None
) -> float:
    """A finite real number (bool refused), optionally > 0, >= minimum, < below."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInput(f"{name}: expected a real number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise InvalidInput(f"{name}: must be finite, got {value}")
    if positive and value <= 0:
        raise InvalidInput(f"{name}: must be positive, got {value}")
    if minimum is not None and value < minimum:
        raise InvalidInput(f"{name}: must be a number >= {minimum:g}, got {value}")
    if below is not None and not value < below:
        raise InvalidInput(f"{name}: must be < {below}, got {value}")
    return value


def optional_real(name: str, value, **limits) -> float | None:
    """None, or real_number(name, value, **limits)."""
    return None if value is None else real_number(name, value, **limits)


def count(name: str, value, minimum: int = 0, maximum: int | None = None) -> int:
    """An integer (bool refused) in [minimum, maximum]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidInput(f"{name}: expected an integer, got {type(value).__name__} {value!r}")
    value = int(value)
    if value < minimum:
        raise InvalidInput(f"{name}: must be >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise InvalidInput(f"{name}: must be <= {maximum}, got {value}")
    return value


def renamed_property(owner: str, old: str, name: str) -> property:
    """A read-only attribute `old` of class `owner`, the old name of `name`
    (read for one version, with a DeprecationWarning)."""

    def read(self):
        warnings.warn(f"{owner}.{old} is deprecated: use {owner}.{name}", DeprecationWarning, stacklevel=2)
        return getattr(self, name)

    return property(read, doc=f"The old name of {name} (one version).")


def renamed(name: str, value, old: str, old_value, where: str):
    """The argument `name`, which `where` took as `old` before (accepted for
    one version, with a DeprecationWarning); InvalidInput when neither is given."""
    if old_value is not None:
        warnings.warn(f"{where}({old}=...) is deprecated: use {name}", DeprecationWarning, stacklevel=3)
        value = old_value if value is None else value
    if value is None:
        raise InvalidInput(f"{name}: required")
    return value


def choice(name: str, value, allowed) -> str:
    """One of the strings `allowed`."""
    if not isinstance(value, str) or value not in allowed:
        raise InvalidInput(f"{name}: expected one of {tuple(allowed)}, got {value!r}")
    return value


def flag(name: str, value) -> bool:
    """True or False (numpy bools included, 0/1 refused)."""
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInput(f"{name}: expected True or False, got {value!r}")
    return bool(value)


FIRE_LIMITS: dict[str, dict] = {
    "max_step": dict(positive=True),
    "dt_max_factor": dict(minimum=1.0),
    "dt_min_factor": dict(positive=True, below=1.0 + 1e-12),
    "f_inc": dict(minimum=1.0),
    "f_dec": dict(positive=True, below=1.0),
    "alpha0": dict(positive=True, below=1.0),
    "f_alpha": dict(positive=True, below=1.0 + 1e-12),
}
"""The ranges in which FIRE 2.0's parameters keep it a descent (dt factors,
mixing factors); n_delay is a count and abc a flag."""
MAX_DELAY = 1_000_000


def fire_params(params: dict) -> dict:
    """FIRE's parameters checked (names as the core's FIRE defaults)."""
    out: dict[str, object] = {}
    for name, value in params.items():
        if name == "abc":
            out[name] = flag(name, value)
        elif name == "n_delay":
            out[name] = count(name, value, maximum=MAX_DELAY)
        elif name in FIRE_LIMITS:
            out[name] = real_number(name, value, **FIRE_LIMITS[name])
        else:
            raise InvalidInput(
                f"relax: unknown FIRE parameter {name!r} (known: {sorted(FIRE_LIMITS) + ['abc', 'n_delay']})"
            )
    return out
