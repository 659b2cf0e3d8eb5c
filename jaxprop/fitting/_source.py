"""A resolved source: what a fit, a check or an export works on, with where it came from.

`jaxprop.io.resolve` makes one from the command-line grammar (docs/data-formats.md, "Sources"); the library's
functions take a `Source` or the model or data set itself."""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from ..analysis import OpenWaterPolynomial
from ..models import CoefficientModel, FourierModel
from ._data import OpenWaterTable, Samples, ThrusterData

__all__ = ["Source"]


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
    - `findings`: what `jaxprop.io.validate` found wrong with a user's Fourier file (empty otherwise); a fit refuses
      a source with findings.
    """

    text: str
    kind: Literal["model", "fourier", "polynomial", "samples", "open_water", "thruster"]
    obj: Any
    pitch_ratio: float | None = None
    checksum: str | None = None
    corrected: bool = False
    corrections: tuple[str, ...] = ()
    diameter: float | None = None
    rho: float | None = None
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)
    findings: tuple[str, ...] = ()

    @classmethod
    def of(cls, obj: Any) -> Source:
        """`obj` as a source: a `Source` as it is; a model, an open-water polynomial or a data set (`Samples`,
        `OpenWaterTable`, `ThrusterData`) wrapped, named after its type. A name or path is refused: resolve it with
        `jaxprop.io.resolve`, which knows the grammar."""
        if isinstance(obj, Source):
            return obj
        name = type(obj).__name__
        if isinstance(obj, str):
            raise TypeError(
                f"{obj!r}: the library takes models and data, not source names; resolve a name or a file with "
                f"jaxprop.resolve({obj!r}) first"
            )
        if isinstance(obj, FourierModel):
            return cls(name, "fourier", obj)
        if isinstance(obj, CoefficientModel):
            return cls(name, "model", obj)
        if isinstance(obj, OpenWaterPolynomial):
            return cls(getattr(obj, "label", name), "polynomial", obj, pitch_ratio=obj.pitch_ratio,
                       checksum=getattr(obj, "checksum", None))  # fmt: skip
        if isinstance(obj, ThrusterData):
            pitch = obj.metadata.get("pitch_ratio")
            return cls(name, "thruster", obj, None if pitch is None else float(pitch), diameter=obj.diameter,
                       rho=obj.rho, metadata=dict(obj.metadata))  # fmt: skip
        if isinstance(obj, OpenWaterTable | Samples):
            pitch = obj.metadata.get("pitch_ratio")
            kind = "open_water" if isinstance(obj, OpenWaterTable) else "samples"
            return cls(name, kind, obj, None if pitch is None else float(pitch), metadata=dict(obj.metadata))
        raise TypeError(
            f"cannot use a {name} as a source: give a model, an open-water polynomial, Samples, an OpenWaterTable, "
            "ThrusterData, or a name for jaxprop.resolve"
        )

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
            raise ValueError(
                f"{self.text}: {what} needs a model, and this is {self.kind.replace('_', '-')} data. Give a model "
                "(paper, a bundled name, a fit result .json, a Fourier .csv), or fit one first: "
                f"jaxprop fit {self.text}{hint}"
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
