"""`resolve`: the SOURCE grammar of `jaxprop.data.resolve` with the fitting layer's own product, the fit result
file (`PATH.json`, read by `load_fit_with_uncertainty`: its model, and a prior fit's posterior as the source's
`uncertainty`). The one way a name or a file becomes a typed object: library functions take
the object; the commands and scripts call this first."""

from __future__ import annotations

from typing import Any, Literal

from ..data import GRAMMAR, Source, resolve as resolve_data
from ._result import load_fit_with_uncertainty

__all__ = ["GRAMMAR", "resolve"]


def resolve(source: str | Source | Any, scaling: Literal["plain", "published"] | None = None) -> Source:
    """A `Source` from `source` by the grammar of docs/data-formats.md ("Sources"): a name, a data or result file,
    or a model or data set (wrapped). `scaling` applies to Fourier CSV files ("published": the tables' 100 C_T* and
    -1000 C_Q*). Errors are ValueErrors that name the source and list what is accepted."""
    return resolve_data(source, scaling, read_result=load_fit_with_uncertainty)
