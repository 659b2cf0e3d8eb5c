"""The bundled sets of the Wageningen four-quadrant prior, and the prior built from them (`jaxprop.fitting`
holds the prior's mathematics; this module supplies the bundled data)."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Sequence

import jax.numpy as jnp
import numpy as np

from ..._core import bundled_json
from ...data import DataDefectWarning, info, load
from .._parametrisation import parametrisation
from ._gaussian import PriorSet, WageningenPrior, build_prior, curve_coefficients

__all__ = ["wageningen_prior", "wageningen_set_names", "wageningen_sets"]


@functools.cache
def wageningen_sets() -> tuple[PriorSet, ...]:
    """The bundled four-quadrant sets with their design and their harmonic-4 fit's coefficients
    (`data/atlas/harmonic4_fits.json`, copied from fits/results/harmonic-4 by scripts/bundle_prior_fits.py)."""
    fits = bundled_json("atlas", "harmonic4_fits.json")["fits"]
    build = parametrisation("harmonic-4").build
    out = []
    for name, doc in fits.items():
        meta = info(name)
        with warnings.catch_warnings():  # documented defects: `jaxprop data check` reports them
            warnings.simplefilter("ignore", DataDefectWarning)
            series = load(name, corrected=doc["source"].endswith(":corrected"))
        model = build({k: jnp.asarray(v, dtype=float) for k, v in doc["params"].items()})
        coef = np.asarray(curve_coefficients(model), dtype=float)
        design = (float(meta["blades"]), float(meta["area_ratio"]), float(meta["pitch_ratio"]))
        out.append(PriorSet(name, design, coef, series))
    return tuple(out)


def wageningen_set_names() -> tuple[str, ...]:
    """The names of the sets the prior can be built from (the 13 open Wageningen B sets)."""
    return tuple(s.name for s in wageningen_sets())


def wageningen_prior(exclude: Sequence[str] | str = ()) -> WageningenPrior:
    """The Wageningen prior from the bundled sets, leaving out the sets named in `exclude` (for leave-one-set-out:
    the regression, the covariance and the model-form error are then built from the others alone). Needs at least
    7 sets; unknown names raise a ValueError naming them."""
    exclude = (exclude,) if isinstance(exclude, str) else tuple(exclude)
    known = wageningen_set_names()
    unknown = sorted(set(exclude) - set(known))
    if unknown:
        raise ValueError(
            f"wageningen_prior: exclude names unknown sets {', '.join(unknown)} (known: {', '.join(known)})"
        )
    if len(known) - len(set(exclude)) < 7:
        raise ValueError("wageningen_prior: exclude leaves fewer than 7 sets, too few for the regression and its error")
    return _prior(tuple(sorted(set(exclude))))


@functools.lru_cache(maxsize=32)
def _prior(exclude: tuple[str, ...]) -> WageningenPrior:
    return build_prior(wageningen_sets(), exclude)
