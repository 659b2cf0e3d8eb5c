"""The data layer's base: the interface every data kind answers (`DataSet`), four-quadrant samples (`Samples`, what
every kind gives a fit), and a resolved source (`Source`): what a fit, a check or an export works on, with where it
came from.

`jaxprop.resolve` makes a source from the command-line grammar (docs/data-formats.md, "Sources"); the library's
functions take a `Source` or the model or data set itself."""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np

from .._core import BLADE_SPEED_FACTOR
from ..analysis import OpenWaterFacts, coefficient_scale, table_facts
from ..models import AbstractBands, CoefficientModel
from ._common import BETA_TABLE_FORMAT
from ._own_fit import OwnDataFit
from ._views import DataView

__all__ = ["DataSet", "Samples", "Source", "SourceKind"]

SourceKind = Literal["model", "fourier", "polynomial", "samples", "open_water", "thruster"]
#: First-quadrant curves: advance ratios J -> (K_T, K_Q), NumPy in and out.
Curves = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class DataSet(abc.ABC):
    """What every data kind answers (a kind is abstract or final, in equinox's sense): data that can be fitted and
    drawn but not evaluated off its points. The commands ask these methods, never the kind's type.

    - `source_kind`: the kind's name in a `Source` (and in a result file's `source.kind`).
    - `metadata`: the file's or the caller's metadata (`pitch_ratio`, `path`, ...).
    """

    source_kind: ClassVar[SourceKind]
    #: How `jaxprop data show` prints a fact the data do not reach; None: the kind prints no facts.
    missing_fact: ClassVar[str | None] = None
    #: True where `in_own_terms` draws the data in terms of their own (not the four-quadrant ones).
    own_view: ClassVar[bool] = False
    if TYPE_CHECKING:
        metadata: dict[str, Any]

    @abc.abstractmethod
    def facts(self) -> OpenWaterFacts:
        """The data's first-quadrant facts (K_T and K_Q at J = 0, zeros, peak efficiency; NaN where not reached)."""

    @abc.abstractmethod
    def fit_samples(self, points: int) -> Samples:
        """The four-quadrant samples a fit takes (`points`: how many, for data that are curves)."""

    @abc.abstractmethod
    def describe(self) -> tuple[str, ...]:
        """Lines that say what the data are (`jaxprop data show`), without a trailing newline."""

    def in_own_terms(self, model: CoefficientModel) -> DataView | None:
        """The data beside `model` in the data's own terms (an open-water table: K_T, 10 K_Q and eta_0 against J;
        thruster data: T and Q against n), or None where the four-quadrant view is their own (samples, curves)."""
        return None

    def curves(self) -> Curves | None:
        """First-quadrant curves that can be evaluated at any J of their range (a polynomial), else None."""
        return None

    def own_fit(self, model: CoefficientModel) -> OwnDataFit | None:
        """How well `model` reproduces these data in their own terms (`OwnDataFit`: K_T, 10 K_Q and eta_0 against
        J), for open-water data (tables and polynomials); None for kinds whose own terms are the four-quadrant ones
        (samples) or that the fit report measures otherwise (thruster data: thrust and torque errors)."""
        return None

    def as_source(self, text: str | None = None, checksum: str | None = None) -> Source:
        """The data as a `Source` named `text` (default: the kind's class name), with the P/D its metadata state."""
        pitch = self.metadata.get("pitch_ratio")
        return Source(
            text or type(self).__name__,
            self.source_kind,
            self,
            None if pitch is None else float(pitch),
            checksum,
            metadata=dict(self.metadata),
        )


@dataclasses.dataclass(frozen=True)
class Samples(DataSet):
    """Four-quadrant samples: advance angle `beta` (radians) with `c_t` and `c_q` (either may be None if not
    measured), plus free-form metadata (`source`, `pitch_ratio`, ...)."""

    source_kind: ClassVar = "samples"
    missing_fact: ClassVar = "not reached in the samples"

    beta: np.ndarray
    c_t: np.ndarray | None
    c_q: np.ndarray | None
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        # Real, finite 1-D arrays of one length: a mismatch is a ValueError here, not an IndexError in a fit.
        sizes = {}
        for name in ("beta", "c_t", "c_q"):
            value = getattr(self, name)
            if value is None:
                if name == "beta":
                    raise ValueError("Samples: beta is required")
                continue
            if np.iscomplexobj(value):
                raise ValueError(f"Samples: {name} must be real numbers, got complex values")
            try:
                array = np.asarray(value, dtype=float)
            except (TypeError, ValueError, OverflowError):
                raise ValueError(f"Samples: {name} must be an array of numbers") from None
            if array.ndim != 1 or not array.size:
                raise ValueError(f"Samples: {name} must be a non-empty 1-D array, got shape {array.shape}")
            if not np.all(np.isfinite(array)):
                raise ValueError(f"Samples: {name} must be finite")
            object.__setattr__(self, name, array)
            sizes[name] = array.size
        if len(set(sizes.values())) > 1:
            raise ValueError(f"Samples: beta, c_t and c_q must have one length, got {sizes}")
        if self.c_t is None and self.c_q is None:
            raise ValueError("Samples: give c_t, c_q or both")

    def facts(self) -> OpenWaterFacts:
        """`OpenWaterFacts` of the first-quadrant samples (0 <= beta < 90 deg modulo 360) as an open-water table
        (`jaxprop.analysis.table_facts`); all NaN if there are none."""
        beta = np.mod(self.beta, 2 * np.pi)
        q1 = beta < 0.5 * np.pi
        if not np.any(q1):
            return OpenWaterFacts(*([float("nan")] * 8))
        J = np.asarray(BLADE_SPEED_FACTOR * np.tan(beta[q1]))
        scale = np.asarray(coefficient_scale(J))
        k_t = None if self.c_t is None else self.c_t[q1] * scale
        k_q = None if self.c_q is None else self.c_q[q1] * scale
        # Measurements repeat advance angles (a bollard test has many rows at beta = 0): their mean stands for them.
        J, index = np.unique(J, return_inverse=True)
        counts = np.bincount(index)

        def mean(k):
            return None if k is None else np.bincount(index, weights=k) / counts

        return table_facts(J, mean(k_t), mean(k_q))

    def fit_samples(self, points: int) -> Samples:
        """The samples themselves."""
        return self

    def describe(self) -> tuple[str, ...]:
        b = np.rad2deg(self.beta)
        return (
            f"{b.size} four-quadrant samples, beta from {b.min():.2f} to {b.max():.2f} deg",
            "first quadrant (0 <= beta < 90 deg), interpolated between the samples:",
        )


@dataclasses.dataclass(frozen=True)
class Source:
    """A resolved source.

    - `text`: what the user wrote.
    - `kind`: "model" (paper, fit results, derived models), "fourier" (a bundled set or Fourier file),
      "polynomial" (open-water regression polynomials), "samples", "open_water" (tables) or "thruster".
    - `obj`: the object: a `CoefficientModel`, a polynomial, or a `jaxprop.data` data set.
    - `pitch_ratio`: P/D if the source states it, else None. `checksum`: of the bundled columns or the file.
    - `corrected`: documented corrections applied; `corrections`: which coefficients.
    - `diameter`, `rho`: m and kg/m^3, for thruster data (else None).
    - `metadata`: the bundled set's or the file's metadata.
    - `findings`: what `jaxprop.data.validate` found wrong with a user's Fourier file (empty otherwise); a fit refuses
      a source with findings.
    - `uncertainty`: the +-1 sigma bands of the model (`jaxprop.models.AbstractBands`; a prior fit's result file
      carries its posterior), which the exports write beside the values; None where the source states none.
    """

    text: str
    kind: SourceKind
    obj: Any
    pitch_ratio: float | None = None
    checksum: str | None = None
    corrected: bool = False
    corrections: tuple[str, ...] = ()
    diameter: float | None = None
    rho: float | None = None
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)
    findings: tuple[str, ...] = ()
    uncertainty: AbstractBands | None = None

    @classmethod
    def of(cls, obj: Any) -> Source:
        """`obj` as a source: a `Source` as it is; a model or a data set (`DataSet.as_source`) wrapped, named after
        its type. A name or path is refused: resolve it with `jaxprop.resolve`, which knows the grammar."""
        if isinstance(obj, Source):
            return obj
        if isinstance(obj, str):
            raise TypeError(
                f"{obj!r}: the library takes models and data, not source names; resolve a name or a file with "
                f"jaxprop.resolve({obj!r}) first"
            )
        if isinstance(obj, CoefficientModel):
            return cls(type(obj).__name__, obj.source_kind, obj)
        if isinstance(obj, DataSet):
            return obj.as_source()
        raise TypeError(
            f"cannot use a {type(obj).__name__} as a source: give a model, an open-water polynomial, Samples, an "
            "OpenWaterTable, ThrusterData, or a name for jaxprop.resolve"
        )

    @property
    def has_own_view(self) -> bool:
        """True for data with a view in their own terms (`DataSet.in_own_terms`): tables and thruster data."""
        return isinstance(self.obj, DataSet) and self.obj.own_view

    def own_fit(self, model: CoefficientModel) -> OwnDataFit | None:
        """`DataSet.own_fit` of the source's data; None for a model source (its own terms are the four-quadrant
        ones, which the fit's metrics measure)."""
        return self.obj.own_fit(model) if isinstance(self.obj, DataSet) else None

    @property
    def is_model(self) -> bool:
        """True if the source can be evaluated at any beta (models and Fourier series)."""
        return isinstance(self.obj, CoefficientModel)

    def model(self, what: str = "this command") -> CoefficientModel:
        """The source's coefficient model; a ValueError says what to give instead if it is data only."""
        if not self.is_model:
            hint = (
                f" or {self.text}:openwater (its first quadrant extended by symmetry)"
                if self.kind == "polynomial"
                else ""
            )
            if self.kind == "samples":
                tag = f"'# format: {BETA_TABLE_FORMAT}'"
                hint = f" (or, if it is a beta table to interpolate, add {tag} before its header)"
            raise ValueError(
                f"{self.text}: {what} needs a model, and this is {self.kind.replace('_', '-')} data. Give a model "
                "(paper, a bundled name, a fit result .json, a Fourier .csv, a table jaxprop export wrote), or fit "
                f"one first: jaxprop fit {self.text}{hint}"
            )
        return self.obj

    def to_json(self) -> dict[str, Any]:
        """What a result file records of its source."""
        out: dict[str, Any] = {"source": self.text, "kind": self.kind}
        for key in ("pitch_ratio", "checksum", "diameter", "rho"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.corrected:
            out.update(corrected=True, corrections=list(self.corrections))
        return out
