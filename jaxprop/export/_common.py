"""What every exporter shares: turning a model, propeller, thruster or source into a model, and describing it."""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from pathlib import Path
from typing import Any, TypeVar

import jax
import numpy as np

from .._core import BLADE_SPEED_FACTOR, TORQUE_ARM
from ..data import METADATA_LIMITS, Source
from ..models import AbstractBands, CoefficientModel
from ..propeller import Propeller
from ..sim import Thruster

#: The coefficient conventions every exported table states in its metadata (docs/conventions.md).
CONVENTION = {
    "beta": "atan2(v_a, s 0.7 pi n D), s = +1 right-handed, -1 left-handed; degrees in *_deg fields",
    "thrust": "T = 0.5 rho C_T (v_a^2 + (0.7 pi n D)^2) pi D^2 / 4, positive pushing the vessel ahead",
    "torque": "Q = s 0.5 rho C_Q (v_a^2 + (0.7 pi n D)^2) pi D^3 / 4 about the shaft axis (right-hand rule)",
    "ahead": "C_T > 0 and C_Q > 0 in ahead running (0 < beta < 90 deg)",
    "open_water": "J = v_a / (n D) = 0.7 pi tan(beta), K = C (pi / 8) (J^2 + (0.7 pi)^2), eta_0 = J K_T / (2 pi K_Q)",
    "section": f"0.7 R (blade speed factor 0.7 pi = {BLADE_SPEED_FACTOR!r}, torque arm 2/0.7 = {TORQUE_ARM!r})",
    "reference": "docs/conventions.md, docs/export.md",
}

#: The type of one of the strings `check_choice` accepts (a Literal where the choices are literals).
_Choice = TypeVar("_Choice", bound=str)


@dataclasses.dataclass(frozen=True)
class Target:
    """What an exporter works on: the coefficient `model`, and the `propeller` and `thruster` if one was given;
    `pitch_ratio`: the P/D the source states (`jaxprop.data.Source.pitch_ratio`), else None; `uncertainty`: the
    model's +-1 sigma bands where the source carries them (a prior fit's result file), which the tables write."""

    model: CoefficientModel
    propeller: Propeller | None
    thruster: Thruster | None
    label: str
    pitch_ratio: float | None = None
    uncertainty: AbstractBands | None = None
    blades: float | None = None
    area_ratio: float | None = None

    def design(self) -> dict[str, float]:
        """The metadata a table keeps of its source's design: `pitch_ratio`, `blades` and `area_ratio` where the
        source states them (so that the table, read back as a SOURCE, fits and plots as its source does, a prior fit
        at its design too); else nothing."""
        out = {"pitch_ratio": self.pitch_ratio, "blades": self.blades, "area_ratio": self.area_ratio}
        return {k: float(v) for k, v in out.items() if v is not None}


#: What a table's `uncertainty` metadata says of its `sd_` columns.
SD_NOTE = (
    "sd_ columns: +-1 sigma of the source's bands (a prior fit: its Laplace posterior with the model-form error), "
    "in the units of the column each stands beside"
)


def table_sd(target: Target, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """`(sd C_T, sd C_Q)` of the target's bands at `beta` (radians) as float64 arrays, or None without bands."""
    if target.uncertainty is None:
        return None
    _, sd_t, _, sd_q = target.uncertainty.bands(np.asarray(beta, dtype=float))
    out = np.asarray(sd_t, dtype=float), np.asarray(sd_q, dtype=float)
    check_finite_tree("the source's uncertainty bands", [out[0], out[1]])
    return out


def resolve_target(model_or_source: Any) -> Target:
    """A `Target` from a `CoefficientModel`, a `Propeller`, a `Thruster` or a resolved `jaxprop.data.Source`. The
    library takes typed objects, as `jaxprop.fit` does: a name or a file is refused with a TypeError that says to
    resolve it first (`jaxprop.resolve`). A source that is data (samples, open-water tables, polynomials) is refused
    with a ValueError that says what to give instead."""
    if isinstance(model_or_source, Thruster):
        return Target(model_or_source.propeller.model, model_or_source.propeller, model_or_source, "Thruster")
    if isinstance(model_or_source, Propeller):
        return Target(model_or_source.model, model_or_source, None, "Propeller")
    if isinstance(model_or_source, CoefficientModel):
        return Target(model_or_source, None, None, type(model_or_source).__name__)
    # Anything else is a source: a resolved one as it is, a name refused (TypeError: resolve it first), data refused
    # by `Source.model` with what to give instead.
    source = Source.of(model_or_source)
    meta = source.metadata or {}
    blades, area = (meta.get(k) for k in ("blades", "area_ratio"))
    return Target(
        source.model("export"),
        None,
        None,
        source.text,
        source.pitch_ratio,
        source.uncertainty,
        float(blades) if isinstance(blades, int | float) and not isinstance(blades, bool) else None,
        float(area) if isinstance(area, int | float) and not isinstance(area, bool) else None,
    )


def describe_model(model: CoefficientModel) -> dict[str, Any]:
    """A JSON-ready description of a model for file headers: the model's own (`CoefficientModel.describe`)."""
    return model.describe()


def model_summary(model: CoefficientModel) -> str:
    """One line naming the model, for comment headers: the model's own (`CoefficientModel.summary`)."""
    return model.summary()


def check_number(
    name: str, value: Any, low: float | None = None, high: float | None = None, strict_low: bool = False
) -> float:
    """`value` as a float: a finite real number (not a boolean) within the bounds; a ValueError names `name`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    value = float(value)
    if low is not None and (value <= low if strict_low else value < low):
        raise ValueError(f"{name} must be {'>' if strict_low else '>='} {low:g}, got {value:g}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high:g}, got {value:g}")
    return value


def check_propeller_value(name: str, value: Any) -> float:
    """`value` (the propeller's `"diameter"` in m or the water's `"rho"` in kg/m^3) as a float within the range of
    `jaxprop.data.METADATA_LIMITS` (diameter 0.005 to 20 m, rho 500 to 2000 kg/m^3): outside it an export's numbers
    are no propeller's (and overflow: D^5 of 1e308), so it is refused with a ValueError naming `name`."""
    low, high, unit = METADATA_LIMITS[name]
    value = check_number(name, value)
    if not low <= value <= high:
        raise ValueError(
            f"{name} must be from {low:g} to {high:g} {unit} (jaxprop.data.METADATA_LIMITS), got {value:g}"
        )
    return value


def check_finite_tree(name: str, value: Any) -> None:
    """Refuse (ValueError naming the dotted key under `name`) any non-finite number in `value` (dicts, lists,
    tuples, floats, NumPy scalars and arrays): an export never writes NaN or inf as if it were a result."""
    if isinstance(value, dict):
        for key, item in value.items():
            check_finite_tree(f"{name}.{key}", item)
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            check_finite_tree(f"{name}[{i}]", item)
    elif isinstance(value, float | np.floating | np.ndarray) and not np.all(np.isfinite(value)):
        raise ValueError(
            f"{name}: the model gives a non-finite value (NaN or inf) here; nothing was written "
            "(check the model's parameters and the export's options)"
        )


def check_integer(name: str, value: Any, low: int, high: int) -> int:
    """`value` as an int in [low, high] (not a boolean); a ValueError names `name`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not low <= int(value) <= high:
        raise ValueError(f"{name} must be a whole number from {low} to {high}, got {value!r}")
    return int(value)


def check_choice(name: str, value: object, choices: tuple[_Choice, ...]) -> _Choice:
    """`value` if it is one of `choices` (the equal choice is returned, typed as one of them); a ValueError names
    `name` and lists them."""
    for choice in choices:
        if value == choice:
            return choice
    raise ValueError(f"{name} must be one of {', '.join(repr(c) for c in choices)}, got {value!r}")


_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,62}$")


def check_identifier(name: str, value: Any) -> str:
    """`value` if it is a C identifier (letters, digits, '_', not starting with a digit, at most 63 characters)."""
    if not isinstance(value, str) or not _IDENTIFIER.match(value):
        raise ValueError(
            f"{name} must be a C identifier (letters, digits and '_', not starting with a digit), got {value!r}"
        )
    return value


def check_target(path: Any, name: str = "path") -> Path:
    """`path` as a Path, refused before any work if it is an existing directory (as `jaxprop.data.atomic_write`
    would refuse it at the end: an IsADirectoryError, an OSError)."""
    if not isinstance(path, str | Path) or str(path) == "":
        raise ValueError(f"{name} must be a file name, got {path!r}")
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{name} {path}: is a directory; give a file name")
    return path


def precision() -> str:
    """ "float64" if JAX runs in double precision (`jax_enable_x64`), else "float32": stated in every export."""
    return "float64" if jax.config.read("jax_enable_x64") else "float32"
