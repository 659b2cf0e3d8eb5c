"""User open-water regression polynomials: coefficient/exponent files like the bundled B-series and Ka files.

A regression polynomial is `K = sum C J^s (P/D)^t (A_E/A_0)^u Z^v` for each of K_T, K_Q (and optionally K_Tn, the
nozzle thrust of a ducted propeller), valid for 0 <= J <= J(K_T = 0). Two file formats (docs/export.md, "Regression
polynomials"):

* JSON in the bundled format `jaxprop-openwater-polynomial-1` (data/openwater/*.json): keys `K_T`, `K_Q`
  (optionally `K_Tn`) holding rows `[C, s, t, u, v]`, or rows `[coef, x, y]` meaning `coef (P/D)^x J^y` when `form`
  is the Ka file's form; optional `validity` (`pitch_ratio`, `area_ratio`, `blades`: `[low, high]`; `J`: text);
  other keys are metadata.
* CSV with the columns `quantity, C, s, t, u, v` below `# key: value` metadata lines (docs/data-formats.md, "User
  files"); `# pitch_ratio: LOW HIGH` (likewise `area_ratio`, `blades`) states a validity range.

At given P/D, A_E/A_0 and Z the polynomial becomes a `RegressionPolynomial`, an `OpenWaterPolynomial` like
`BSeriesPolynomial`: `jaxprop.fit`, `open_water_facts` and `samples` take it.
"""

from __future__ import annotations

import hashlib
import math
import numbers
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import Array, atomic_write_text, dumps_strict, read_json
from ._base import Source
from ._common import DataFileError
from ._files import _parse_number, _require_columns, read_table
from ._open_water_polynomial import OpenWaterPolynomial, check_regression_range, first_positive_root

__all__ = ["POLYNOMIAL_FORMAT", "RegressionPolynomial", "read_polynomial", "write_polynomial"]

POLYNOMIAL_FORMAT = "jaxprop-openwater-polynomial-1"
#: Largest exponent of any variable (J, P/D, A_E/A_0, Z) in a term: the published regressions use at most 6.
MAX_EXPONENT = 10
#: The quantities a polynomial file may hold: thrust and torque are required, the nozzle thrust is optional.
QUANTITIES = ("K_T", "K_Q", "K_Tn")
#: The design variables, in the order of the exponents t, u, v.
DESIGN_VARIABLES = ("pitch_ratio", "area_ratio", "blades")
_SYMBOLS = {"pitch_ratio": "P/D", "area_ratio": "A_E/A_0", "blades": "Z"}
_CSV_COLUMNS = ("quantity", "C", "s", "t", "u", "v")
_MAX_JSON_BYTES = 16 * 2**20
#: Roots of K_T(J) are searched on 0 < J <= this (the zero thrust of a real propeller lies well below).
_J_SEARCH = 3.0

# The two row layouts of the bundled files, told by the text of `form` before its ';' (blanks ignored):
# the B-series form [C, s, t, u, v] and the Ka form [coef, x, y] = coef (P/D)^x J^y.
_FORM_FULL = "K=sumCJ^s(P/D)^t(A_E/A_0)^uZ^v"
_FORM_KA = "K=sumcoef(P/D)^xJ^y"

#: One term: (quantity, C, s, t, u, v) with s, t, u, v the exponents of J, P/D, A_E/A_0 and Z.
Term = tuple[str, float, int, int, int, int]


# ---------------------------------------------------------------------------------------------------------------
# The model
# ---------------------------------------------------------------------------------------------------------------


def _whole(value: numbers.Real) -> int | None:
    """`value` as an int if it is a whole number (an integral number, or a finite one whose float has a whole
    value), else None."""
    if isinstance(value, numbers.Integral):
        return int(value)
    number = float(value)
    return int(number) if number.is_integer() else None


def _exponent(value: Any, where: str, name: str) -> int:
    """A whole number 0..MAX_EXPONENT (an int, or a float with a whole value); a ValueError names `where`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ValueError(f"{where}: exponent {name} must be a whole number 0..{MAX_EXPONENT}, got {value!r}")
    whole = _whole(value)
    if whole is None or float(value) != whole or not 0 <= whole <= MAX_EXPONENT:
        raise ValueError(f"{where}: exponent {name} must be a whole number 0..{MAX_EXPONENT}, got {value!r}")
    return whole


def _check_terms(terms: Sequence[Sequence[Any]], where: Sequence[str]) -> tuple[Term, ...]:
    """Validated terms: known quantity, finite C, exponents whole 0..MAX_EXPONENT, each exponent set once per
    quantity, K_T and K_Q present. `where[i]` names term i in messages (file, line or row)."""
    out: list[Term] = []
    seen: dict[tuple[str, int, int, int, int], str] = {}
    for row, loc in zip(terms, where, strict=True):
        if len(row) != 6:
            raise ValueError(f"{loc}: a term is (quantity, C, s, t, u, v), got {len(row)} entries")
        quantity, c = row[0], row[1]
        if quantity not in QUANTITIES:
            raise ValueError(f"{loc}: unknown quantity {quantity!r} (expected one of {', '.join(QUANTITIES)})")
        if isinstance(c, bool) or not isinstance(c, numbers.Real) or not math.isfinite(float(c)):
            raise ValueError(f"{loc}: coefficient C must be a finite number, got {c!r}")
        s, t, u, v = (_exponent(x, loc, n) for x, n in zip(row[2:], ("s", "t", "u", "v"), strict=True))
        key = (quantity, s, t, u, v)
        if key in seen:
            raise ValueError(
                f"{loc}: {quantity} has the term J^{s} (P/D)^{t} (A_E/A_0)^{u} Z^{v} twice (first at {seen[key]}); "
                "add the coefficients into one term"
            )
        seen[key] = loc
        out.append((quantity, float(c), s, t, u, v))
    for quantity in ("K_T", "K_Q"):
        if not any(term[0] == quantity for term in out):
            raise ValueError(f"{where[0] if where else 'polynomial'}: no {quantity} terms (K_T and K_Q are required)")
    return tuple(out)


class RegressionPolynomial(OpenWaterPolynomial):
    """A user's open-water regression polynomial `K = sum C J^s (P/D)^t (A_E/A_0)^u Z^v`, evaluated at one design
    (P/D, A_E/A_0, Z): K_T(J), K_Q(J) (and K_Tn(J) if given) as polynomials in J, valid on 0 <= J <= J(K_T = 0).

    Usually made by `read_polynomial`. Works wherever an `OpenWaterPolynomial` does (`jaxprop.fit`,
    `open_water_facts`, `samples`, `OpenWaterExtension.fit_to`); with the bundled B-series file it equals
    `BSeriesPolynomial` (the same terms summed in the same order).

    **Arguments:**

    - `terms`: `(quantity, C, s, t, u, v)` tuples; quantity `K_T`, `K_Q` (both required) or `K_Tn`; exponents whole
      numbers 0..`MAX_EXPONENT`, each exponent set once per quantity; C finite.
    - `pitch_ratio` P/D (required: it also gives the pitch angle of a fit); `area_ratio` A_E/A_0 and `blades` Z,
      required if a term uses them (u > 0, v > 0); given but unused they are only recorded (and range-checked).
    - `validity`: `{name: (low, high)}` for `pitch_ratio`, `area_ratio`, `blades`; a design value outside raises
      `OpenWaterRangeError` unless `extrapolate=True` (which also lifts the J range check of `open_water`).
    - `label`: names the polynomial in messages (the file it came from); `metadata`: its text metadata;
      `checksum`: of the file.

    Raises a ValueError if K_T(0) or K_Q(0) is not > 0, or K_T has no zero in 0 < J <= 3 (no valid J range).
    """

    pitch_ratio: float = eqx.field(static=True)
    area_ratio: float | None = eqx.field(static=True)
    blades: int | None = eqx.field(static=True)
    ktn_poly: tuple[float, ...] | None = eqx.field(static=True)
    terms: tuple[Term, ...] = eqx.field(static=True)
    validity: tuple[tuple[str, float, float], ...] = eqx.field(static=True)
    label: str = eqx.field(static=True)
    metadata_items: tuple[tuple[str, str], ...] = eqx.field(static=True)
    checksum: str | None = eqx.field(static=True)

    def __init__(
        self,
        terms: Sequence[Sequence[Any]],
        pitch_ratio: float,
        area_ratio: float | None = None,
        blades: int | None = None,
        extrapolate: bool = False,
        *,
        validity: dict[str, Sequence[float]] | None = None,
        label: str = "RegressionPolynomial",
        metadata: dict[str, str] | None = None,
        checksum: str | None = None,
        _where: Sequence[str] | None = None,
    ):
        where = list(_where) if _where is not None else [f"{label}: term {i}" for i in range(len(terms))]
        self.terms = _check_terms(terms, where)
        self.validity = _check_validity(label, validity or {})
        self.label = str(label)
        self.metadata_items = tuple(sorted((str(k), str(v)) for k, v in (metadata or {}).items()))
        self.checksum = checksum
        self.extrapolate = bool(extrapolate)
        values = {"pitch_ratio": pitch_ratio, "area_ratio": area_ratio, "blades": blades}
        for index, name in enumerate(DESIGN_VARIABLES):
            value = values[name]
            users = [loc for term, loc in zip(self.terms, where, strict=True) if term[3:][index] > 0]
            if value is None:
                if name == "pitch_ratio" or users:
                    why = f"{users[0]} uses {_SYMBOLS[name]}" if users else "it gives the pitch angle of a fit"
                    raise ValueError(f"{label}: {name} is required ({why}); pass {name}=...")
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
                raise ValueError(f"{label}: {name} must be a finite number, got {value!r}")
            whole = _whole(value)
            if name == "blades" and (whole is None or float(value) != whole or whole < 1):
                raise ValueError(f"{label}: blades must be a whole number >= 1, got {value!r}")
            if float(value) <= 0:
                raise ValueError(f"{label}: {name} must be > 0, got {value!r}")
            for key, low, high in self.validity:
                if key == name:
                    check_regression_range(label, name, float(value), low, high, self.extrapolate)
        self.pitch_ratio = float(pitch_ratio)
        self.area_ratio = None if area_ratio is None else float(area_ratio)
        self.blades = None if blades is None else int(blades)
        polys = {}
        for quantity in QUANTITIES:
            rows = [term for term in self.terms if term[0] == quantity]
            if not rows:
                continue
            poly = np.zeros(1 + max(term[2] for term in rows))
            for _, c, s, t, u, v in rows:
                # As BSeriesPolynomial sums them (term by term, in the file's order, the same products), so that the
                # bundled file gives the same coefficients to the last bit. An unused variable's power is 1.
                a = 1.0 if self.area_ratio is None else self.area_ratio
                z = 1 if self.blades is None else self.blades
                poly[s] += c * self.pitch_ratio**t * a**u * z**v
            polys[quantity] = poly
        at = f"{label} at {self._design_text()}"
        for quantity in ("K_T", "K_Q"):
            if not polys[quantity][0] > 0:
                raise ValueError(
                    f"{at}: {quantity}(J = 0) = {polys[quantity][0]:.6g} must be > 0 (bollard pull ahead: thrust "
                    "and torque are positive); check the signs and the scaling of the coefficients"
                )
        self.kt_poly = tuple(polys["K_T"].tolist())
        self.kq_poly = tuple(polys["K_Q"].tolist())
        self.ktn_poly = tuple(polys["K_Tn"].tolist()) if "K_Tn" in polys else None
        self.j_max = first_positive_root(polys["K_T"], _J_SEARCH)
        if not math.isfinite(self.j_max):
            raise ValueError(
                f"{at}: K_T has no zero in 0 < J <= {_J_SEARCH:g}, so the polynomial has no valid J range "
                "(0 to zero thrust)"
            )

    def _design_text(self) -> str:
        parts = [f"P/D = {self.pitch_ratio:g}"]
        if self.area_ratio is not None:
            parts.append(f"A_E/A_0 = {self.area_ratio:g}")
        if self.blades is not None:
            parts.append(f"Z = {self.blades}")
        return ", ".join(parts)

    @property
    def metadata(self) -> dict[str, str]:
        """The file's text metadata (name, title, publication, ...)."""
        return dict(self.metadata_items)

    @property
    def has_nozzle_thrust(self) -> bool:
        """True if the polynomial has K_Tn terms (the nozzle thrust of a ducted propeller)."""
        return self.ktn_poly is not None

    def nozzle_thrust(self, J: ArrayLike) -> Array:
        """Nozzle thrust coefficient K_Tn(J) (part of the total K_T), if the file has K_Tn terms."""
        if self.ktn_poly is None:
            raise ValueError(f"{self.label}: the polynomial has no K_Tn (nozzle thrust) terms")
        self._check_j(J)
        J = jnp.asarray(J, dtype=float)
        return self._poly(self.ktn_poly, J)

    def as_source(self, text: str | None = None, checksum: str | None = None) -> Source:
        """The polynomial as a `Source` named after its file, with the file's checksum and metadata."""
        return Source(
            text or self.label,
            "polynomial",
            self,
            pitch_ratio=self.pitch_ratio,
            checksum=checksum or self.checksum,
            metadata=dict(self.metadata),
        )

    def to_json(self) -> dict[str, Any]:
        """The polynomial as a JSON-ready dict in the bundled format `jaxprop-openwater-polynomial-1` (rows
        `[C, s, t, u, v]`), with the design it was evaluated at under `design`."""
        doc: dict[str, Any] = {"format": POLYNOMIAL_FORMAT, **self.metadata}
        doc["form"] = "K = sum C J^s (P/D)^t (A_E/A_0)^u Z^v; columns of each term: C, s, t, u, v"
        if self.validity:
            doc["validity"] = {name: [_bound(name, low), _bound(name, high)] for name, low, high in self.validity}
        doc["design"] = {"pitch_ratio": self.pitch_ratio, "area_ratio": self.area_ratio, "blades": self.blades}
        for quantity in QUANTITIES:
            rows = [[c, s, t, u, v] for q, c, s, t, u, v in self.terms if q == quantity]
            if rows:
                doc[quantity] = rows
        return doc


def _bound(name: str, value: float) -> float | int:
    """A validity bound as written: blade counts as whole numbers."""
    return int(value) if name == "blades" and value == int(value) else value


def _check_validity(label: str, validity: dict[str, Any]) -> tuple[tuple[str, float, float], ...]:
    out = []
    for name, value in validity.items():
        if name == "J":
            continue  # a description ("0 to K_T = 0"): the J range is always 0 to zero thrust
        if name not in DESIGN_VARIABLES:
            raise ValueError(
                f"{label}: validity range of unknown variable {name!r} (expected {', '.join(DESIGN_VARIABLES)})"
            )
        if isinstance(value, str | bytes) or not isinstance(value, Sequence) or len(value) != 2:
            raise ValueError(f"{label}: validity {name!r} must be two numbers [low, high], got {value!r}")
        low, high = value
        for x in (low, high):
            if isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(float(x)):
                raise ValueError(f"{label}: validity {name!r} must be two finite numbers, got {value!r}")
        if not float(low) <= float(high):
            raise ValueError(f"{label}: validity {name!r} must have low <= high, got {value!r}")
        out.append((name, float(low), float(high)))
    return tuple(out)


# ---------------------------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------------------------


def _form_of(path: Path, doc: dict[str, Any]) -> str:
    """The row layout: "full" (rows C, s, t, u, v) or "ka" (rows coef, x, y); without `form` a file has full rows."""
    form = doc.get("form")
    if form is None:
        return "full"
    if not isinstance(form, str):
        raise ValueError(f"{path}: field 'form' must be a text, got {form!r}")
    head = re.sub(r"\s+", "", form.partition(";")[0])
    if head == _FORM_FULL:
        return "full"
    if head == _FORM_KA:
        return "ka"
    raise ValueError(
        f"{path}: unknown 'form' {form!r}; jaxprop reads 'K = sum C J^s (P/D)^t (A_E/A_0)^u Z^v' (rows "
        "[C, s, t, u, v]) and 'K = sum coef (P/D)^x J^y' (rows [coef, x, y])"
    )


def _read_json_terms(path: Path) -> tuple[list[tuple], list[str], dict[str, Any], dict[str, str]]:
    doc = read_json(path, _MAX_JSON_BYTES, "a regression polynomial")
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: a regression polynomial must be a JSON object, got {type(doc).__name__}")
    fmt = doc.get("format")
    if fmt is not None and fmt != POLYNOMIAL_FORMAT:
        raise ValueError(f"{path}: field 'format' must be {POLYNOMIAL_FORMAT!r}, got {fmt!r}")
    form = _form_of(path, doc)
    width = 5 if form == "full" else 3
    layout = "[C, s, t, u, v]" if form == "full" else "[coef, x, y] (coef (P/D)^x J^y)"
    terms: list[tuple] = []
    where: list[str] = []
    for key, value in doc.items():
        if not isinstance(value, list) or key in QUANTITIES:
            continue
        raise ValueError(f"{path}: unknown quantity {key!r} (expected one of {', '.join(QUANTITIES)})")
    for quantity in QUANTITIES:
        if quantity not in doc:
            continue
        rows = doc[quantity]
        if not isinstance(rows, list) or not rows:
            raise ValueError(f"{path}: field {quantity!r} must be a non-empty list of rows {layout}")
        for i, row in enumerate(rows):
            loc = f"{path}: {quantity}[{i}]"
            if not isinstance(row, list) or len(row) != width:
                raise ValueError(f"{loc}: a row must be {layout}, got {row!r}")
            if form == "full":
                c, s, t, u, v = row
            else:
                (c, t, s), u, v = row, 0, 0
            terms.append((quantity, c, s, t, u, v))
            where.append(loc)
    if not terms:
        raise ValueError(f"{path}: no K_T and K_Q rows (a regression polynomial has rows {layout} under each)")
    validity = doc.get("validity", {})
    if not isinstance(validity, dict):
        raise ValueError(f"{path}: field 'validity' must be an object of [low, high] ranges, got {validity!r}")
    meta = {k: v for k, v in doc.items() if isinstance(v, str) and k not in ("format", "form")}
    return terms, where, validity, meta


def _read_csv_terms(path: Path) -> tuple[list[tuple], list[str], dict[str, Any], dict[str, str]]:
    table = read_table(path)
    _require_columns(table, _CSV_COLUMNS)
    index = {name: table.header.index(name) for name in _CSV_COLUMNS}
    terms: list[tuple] = []
    where: list[str] = []
    for number, cells in table.rows:
        quantity = cells[index["quantity"]]
        if quantity not in QUANTITIES:
            raise DataFileError(
                path, f"unknown quantity {quantity!r} (expected one of {', '.join(QUANTITIES)})", number, "quantity"
            )
        values = []
        for name in _CSV_COLUMNS[1:]:
            value, reason = _parse_number(cells[index[name]])
            if value is None:
                raise DataFileError(path, reason, number, name)
            values.append(value)
        terms.append((quantity, *values))
        where.append(f"{path}, line {number}")
    validity: dict[str, Any] = {}
    meta: dict[str, str] = {}
    for key, text in table.metadata.items():
        line = table.metadata_lines[key]
        if key == "format":
            if text != POLYNOMIAL_FORMAT:
                raise DataFileError(path, f"metadata 'format' must be {POLYNOMIAL_FORMAT}, got {text!r}", line)
            continue
        if key not in DESIGN_VARIABLES:
            meta[key] = text
            continue
        parts = [p for p in re.split(r"[\s,]+", text) if p]
        numbers_ = [_parse_number(p) for p in parts]
        if len(parts) != 2 or any(x is None for x, _ in numbers_):
            message = f"metadata {key!r} of a polynomial file is its validity range: two numbers LOW HIGH, got {text!r}"
            raise DataFileError(path, message, line)
        validity[key] = [x for x, _ in numbers_]
    return terms, where, validity, meta


def _checksum(path: Path) -> str:
    try:
        return "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as error:
        raise ValueError(f"{path}: cannot read ({error.strerror})") from None


def read_polynomial(
    path: str | Path,
    pitch_ratio: float,
    area_ratio: float | None = None,
    blades: int | None = None,
    extrapolate: bool = False,
) -> RegressionPolynomial:
    """Read a regression polynomial file (JSON or CSV, by suffix) and evaluate it at the design P/D, A_E/A_0, Z.

    - JSON: the bundled format `jaxprop-openwater-polynomial-1` (data/openwater/wageningen-b-1975.json): `K_T`,
      `K_Q`, optionally `K_Tn`, rows `[C, s, t, u, v]` = `C J^s (P/D)^t (A_E/A_0)^u Z^v`; or, with the `form` of
      data/openwater/ka4-70-19a-1970.json, rows `[coef, x, y]` = `coef (P/D)^x J^y`. `validity` (optional):
      `[low, high]` of `pitch_ratio`, `area_ratio`, `blades`. Any other list-valued key is refused as an unknown
      quantity; text fields are kept as metadata.
    - CSV: columns `quantity, C, s, t, u, v` (quantity `K_T`, `K_Q` or `K_Tn`); `# pitch_ratio: LOW HIGH` (also
      `area_ratio`, `blades`) before the header states a validity range, other `# key: value` lines are metadata.

    `pitch_ratio` is required; `area_ratio` and `blades` when a term uses them. A design value outside a stated
    range raises `OpenWaterRangeError` unless `extrapolate`. Every error is a ValueError naming the file and the
    row (JSON: `K_T[i]`) or line (CSV). See `RegressionPolynomial` for the checks on the terms.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        terms, where, validity, meta = _read_json_terms(path)
    elif suffix == ".csv":
        terms, where, validity, meta = _read_csv_terms(path)
    else:
        raise ValueError(f"{path}: a regression polynomial must be a .json or .csv file")
    return RegressionPolynomial(
        terms,
        pitch_ratio,
        area_ratio,
        blades,
        extrapolate,
        validity=validity,
        label=str(path),
        metadata=meta,
        checksum=_checksum(path),
        _where=where,
    )


# ---------------------------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------------------------


def _csv_field(text: str) -> str:
    return " ".join(str(text).split())  # one line: a metadata value cannot span lines


def write_polynomial(polynomial: RegressionPolynomial, path: str | Path) -> Path:
    """Write the terms of `polynomial` (with its validity ranges and text metadata) to `path`: CSV (columns
    `quantity, C, s, t, u, v`) or JSON (the bundled format, rows `[C, s, t, u, v]`), by suffix, atomically.
    Coefficients are written with the shortest digits that read back as the same float64, so that
    `read_polynomial` gives the same polynomial. Returns the path."""
    if not isinstance(polynomial, RegressionPolynomial):
        raise ValueError(f"write_polynomial: expected a RegressionPolynomial, got {type(polynomial).__name__}")
    if not isinstance(path, str | Path) or str(path) == "":
        raise ValueError(f"write_polynomial: path must be a file name, got {path!r}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        doc = polynomial.to_json()
        doc.pop("design")  # a file holds the regression, not one design
        text = dumps_strict(doc, indent=1)
    elif suffix == ".csv":
        lines = [f"# format: {POLYNOMIAL_FORMAT}"]
        lines += [f"# {key}: {_csv_field(value)}" for key, value in polynomial.metadata_items if key.isidentifier()]
        lines += [f"# {name}: {_bound(name, low)!r} {_bound(name, high)!r}" for name, low, high in polynomial.validity]
        lines.append(",".join(_CSV_COLUMNS))
        lines += [f"{q},{c!r},{s},{t},{u},{v}" for q, c, s, t, u, v in polynomial.terms]
        text = "\n".join(lines) + "\n"
    else:
        raise ValueError(f"{path}: a regression polynomial is written as .csv or .json")
    atomic_write_text(path, text)
    return path
