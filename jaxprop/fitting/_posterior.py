"""A fit with a prior, and its Laplace posterior: data of any window plus the Wageningen prior as one objective.

The objective is the fit's own residual vector (`residual_vector`: C_T and (2/0.7) C_Q residuals, normalised by
`n = sqrt(sum of the weights)`, the anchors, the constraint penalties) with one more block,
`prior_weight * L^{-1} (c(theta) - mean)`, where `c(theta)` are the harmonic-4 model's 22 curve coefficients
(`jaxprop.fitting.curve_coefficients`) and `covariance = L L^T` the prior's. It is solved by the same multistart
Levenberg-Marquardt under the same exterior-penalty schedule and checked by the same independent constraint checks
as every fit; `prior_weight` is a traced argument (a new weight does not recompile).

Reading the objective as a negative log posterior: with data noise `sigma` per unit-weight point (C_T units, and
(2/0.7) C_Q), `-log p(theta | data) = J(theta) / (2 prior_weight^2)` for `prior_weight = sigma / n`, where `J` is the
sum of squares (no penalties: they vanish at a feasible optimum). The Laplace posterior covariance of the free
parameters is then `2 prior_weight^2 H^{-1}`, `H = jax.hessian(J)` at the optimum, propagated linearly to the
curve coefficients and from them to C_T(beta), C_Q(beta) over the whole circle. The bands add the prior's measured
model-form error of the harmonic-4 curves in quadrature.

What it ignores: the posterior is Gaussian around one optimum (other local optima and the constraints' truncation
are not in it); the prior's form (a regression linear in Z and A_E/A_0, quadratic in P/D) and the model's order are
taken as given beyond the measured model-form error; the noise `sigma` is set, not estimated.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core import ExportedProgram
from ..data import Source
from ._api import START_BUCKET, _feasible, _finish, _host, _pitch_angle, _require_x64, _starts, shape_bucket
from ._config import FitConfig, Settings
from ._objective import residual_vector
from ._parametrisation import HarmonicParametrisation
from ._result import FitResult
from ._solve import multistart, penalty_schedule
from ._targets import FitData, fit_data
from .prior import (
    DATA_SIGMA,
    GaussianPrior,
    Posterior,
    WageningenPrior,
    band_scale,
    check_prior,
    checked_prior,
    coefficient_model,
    curve_coefficients,
    wageningen_prior,
)

__all__ = [
    "PosteriorFit",
    "PriorTerm",
    "design_prior",
    "fit_with_prior",
    "laplace_hessian",
    "posterior_model",
    "prior_objective",
]


class PriorTerm(eqx.Module):
    """The prior block's arrays: `mean` (22,) and `whitening` `L^{-1}` (22, 22)."""

    mean: jax.Array
    whitening: jax.Array


def prior_objective(z, data: FitData, settings: Settings, penalty, term: PriorTerm, prior_weight):
    """The residual vector of a fit with a prior at the solver's unknowns `z`: the data's (`residual_vector`, with
    the constraint `penalty`) followed by `prior_weight * L^-1 (c(z) - mean)` of the prior `term`."""
    model = settings.parametrisation.build(settings.physical(z))
    r_data = residual_vector(model, data, settings, penalty)
    r_prior = prior_weight * (term.whitening @ (curve_coefficients(model) - term.mean))
    return jnp.concatenate([r_data, r_prior])


def _solve(z0, data: FitData, settings: Settings, penalty, term: PriorTerm, prior_weight):
    def fn(z, args):
        return prior_objective(z, data, settings, penalty, term, prior_weight)

    return multistart(fn, z0, settings)


#: Exported and kept when a program cache is set (the CLI's), as the plain fit's solver: a later process with data in
#: the same shape buckets neither traces nor compiles it.
solve_with_prior = ExportedProgram("prior-solve", _solve)


def _laplace_hessian(z, data: FitData, settings: Settings, term: PriorTerm, prior_weight):
    """`(H, F)`: the Hessian of the sum of squares `J` (penalties off) in the free unknowns at `z`, and the Jacobian
    of the 22 curve coefficients in them."""

    def cost(v):
        r = prior_objective(v, data, settings, jnp.asarray(0.0), term, prior_weight)
        return r @ r

    def coefficients(v):
        return curve_coefficients(settings.parametrisation.build(settings.physical(v)))

    return jax.hessian(cost)(z), jax.jacfwd(coefficients)(z)


laplace_hessian = ExportedProgram("prior-laplace", _laplace_hessian)


@dataclasses.dataclass(frozen=True)
class PosteriorFit:
    """A fit with a prior.

    - `result`: the `FitResult` (model, parameters, metrics, constraint checks) with `uncertainty` set.
    - `prior`: the `GaussianPrior` used; `posterior`: the `Posterior`.
    - `prior_weight`, `data_sigma`: the weight of the prior block and the data noise it stands for (C_T units).
    - `coverage`: what the data covered (beta range in degrees, points, bollard points).
    """

    result: FitResult
    prior: GaussianPrior
    posterior: Posterior
    prior_weight: float
    data_sigma: float
    coverage: str

    def report(self) -> str:
        """The fit's report with the prior, the data's coverage and the predictions with +-1 sigma."""
        # The prior's design warnings are the result's own (`warning: prior: ...` in its report), printed once.
        lines = [self.result.report(), f"  prior: {self.posterior.prior or self.prior.label}"]
        lines.append(
            f"  data covered: {self.coverage}; data noise {self.data_sigma:g}, prior weight {self.prior_weight:.4g}"
        )
        lines.append("  predicted (posterior mean +- 1 sigma, model-form error included):")
        for name, p in self.posterior.predictions().items():
            kt = f"; K_T {p.k_t:.4f}, 10 K_Q {10 * p.k_q:.4f}" if math.isfinite(p.k_t) else ""
            lines.append(f"    {name:<24} C_T {p.c_t:+.4f} +- {p.sd_t:.4f}, C_Q {p.c_q:+.5f} +- {p.sd_q:.5f}{kt}")
        return "\n".join(lines)


def _coverage(data: FitData) -> str:
    used = (np.asarray(data.w_t) > 0) | (np.asarray(data.w_q) > 0)
    beta = np.rad2deg(np.angle(np.exp(1j * np.asarray(data.beta)[used])))
    bollard = [name for name, b in (("ahead", 0.0), ("astern", 180.0)) if np.any(np.abs(np.abs(beta) - b) < 1e-6)]
    pts = np.unique(np.round(beta, 9)).size
    return (
        f"beta {beta.min():.1f}..{beta.max():.1f} deg, {pts} points, bollard "
        f"{' and '.join(bollard) if bollard else 'none'}"
    )


def design_prior(
    source: Any,
    prior: WageningenPrior,
    config: FitConfig | None = None,
    *,
    blades: float | None = None,
    area_ratio: float | None = None,
    pitch_ratio: float | None = None,
) -> GaussianPrior:
    """The Wageningen prior of the propeller behind `source`, checked against its data (`check_prior`): at its
    design where the design is known (the arguments, else the source's metadata `blades`, `area_ratio` and its
    P/D), else weighted by the evidence of its data (`WageningenPrior.for_data`, over the points `config` fits).
    Where the data disagree with the design, the prior is averaged over the designs they allow (`checked_prior`);
    where they lie outside the family, `fit_with_prior` widens the posterior's bands (`band_scale`); the prior's
    `warnings` say so and its `check` holds the numbers."""
    src = Source.of(source)
    meta = src.metadata or {}
    blades = blades if blades is not None else meta.get("blades")
    area_ratio = area_ratio if area_ratio is not None else meta.get("area_ratio")
    pitch_ratio = pitch_ratio if pitch_ratio is not None else src.pitch_ratio
    data, _ = fit_data(src, config or FitConfig(model="harmonic-4", efficiency_weight=0.0))
    used = (np.asarray(data.w_t) > 0) | (np.asarray(data.w_q) > 0)
    beta, c_t, c_q = (np.asarray(v)[used] for v in (data.beta, data.c_t, data.c_q))
    design = None
    if blades is not None and area_ratio is not None and pitch_ratio is not None:
        design = (float(blades), float(area_ratio), float(pitch_ratio))
        prior.for_design(*design)  # its argument checks first, naming the argument
    check = check_prior(prior, beta, c_t, c_q, design)
    out = checked_prior(prior, check, beta, c_t, c_q)
    return dataclasses.replace(out, warnings=(*out.warnings, *check.warnings), check=check)


def fit_with_prior(
    source: Any,
    prior: GaussianPrior | WageningenPrior | None = None,
    config: FitConfig | None = None,
    *,
    blades: float | None = None,
    area_ratio: float | None = None,
    pitch_ratio: float | None = None,
    data_sigma: float = DATA_SIGMA,
    prior_weight: float | None = None,
    accept_poor: bool = True,
    **overrides: Any,
) -> PosteriorFit:
    """Fit the harmonic-4 model to `source` (any source: open-water tables, polynomials, samples in any beta range,
    thruster data with bollard pulls) together with a four-quadrant prior, and its Laplace posterior.

    `prior`: a `GaussianPrior`, or the Wageningen family (`WageningenPrior`, default `wageningen_prior()`), taken
    at the propeller's design by `design_prior` (`blades`, `area_ratio`, `pitch_ratio` where given, else the
    source's metadata; without a whole design, weighted by the evidence of the data). One call from a table:
    `fit_with_prior(table, blades=4, area_ratio=0.7)`.

    Defaults: the harmonic-4 model's windows and bollard anchors (`FitConfig`), efficiency-shape weight 0 (the
    efficiency targets are the same data again). `data_sigma` (> 0, C_T units) is the noise of one unit-weight
    data point; `prior_weight` defaults to `data_sigma / sqrt(sum of the data weights)` (module docstring). Failed
    fits come back with `result.success = False`. Requires float64.
    """
    _require_x64("fit_with_prior")
    if prior is None:
        prior = wageningen_prior()
    if isinstance(prior, WageningenPrior):
        base = config or FitConfig(model="harmonic-4", efficiency_weight=0.0)
        prior = design_prior(
            source,
            prior,
            dataclasses.replace(base, **overrides),
            blades=blades,
            area_ratio=area_ratio,
            pitch_ratio=pitch_ratio,
        )
    elif any(x is not None for x in (blades, area_ratio, pitch_ratio)):
        raise ValueError(
            "fit_with_prior: blades, area_ratio and pitch_ratio choose the design of a WageningenPrior; "
            "this prior is already one design's"
        )
    if not isinstance(prior, GaussianPrior):
        raise TypeError(
            f"fit_with_prior: prior must be a jaxprop.fitting.GaussianPrior or WageningenPrior, got "
            f"{type(prior).__name__}"
        )
    if isinstance(data_sigma, bool) or not isinstance(data_sigma, int | float) or not data_sigma > 0:
        raise ValueError(f"fit_with_prior: data_sigma must be a number > 0, got {data_sigma!r}")
    base = config or FitConfig(model="harmonic-4", efficiency_weight=0.0)
    config = dataclasses.replace(base, **overrides)
    if config.model != "harmonic-4":
        raise ValueError(f"fit_with_prior: the prior is on the harmonic-4 model; config.model is {config.model!r}")
    start = time.perf_counter()
    data, targets = fit_data(source, config)
    phi = _pitch_angle(config, targets)
    settings = config.settings(phi)
    # On the host (np.sum of a jax.Array would dispatch a JAX sum, compiled once per data length).
    n = math.sqrt(max(float(np.asarray(data.w_t).sum() + np.asarray(data.w_q).sum()), 1.0))
    weight = data_sigma / n if prior_weight is None else prior_weight
    if isinstance(weight, bool) or not isinstance(weight, int | float) or not weight > 0:
        raise ValueError(f"fit_with_prior: prior_weight must be a number > 0, got {prior_weight!r}")
    term = PriorTerm(jnp.asarray(prior.mean), prior.whitening())
    # Starts: the fit's own, plus the prior mean projected on the harmonic-4 parameters (near the optimum).
    p = config.parametrisation
    if not isinstance(p, HarmonicParametrisation):
        raise TypeError(
            f"fit_with_prior: the harmonic-4 parametrisation is a {type(p).__name__}, not a HarmonicParametrisation"
        )
    spectral = p.unknowns({**p._spectral(prior.model(), phi), "pitch_angle": phi}, config.fixed, config.constrained)
    z0 = np.unique(np.vstack([_starts(config, data, targets, phi), [[spectral[k] for k in config.free]]]), axis=0)
    w = np.asarray(weight, dtype=float)
    # Shape buckets, as in `fit`: a table of another length reuses the compiled (and exported) solver and Hessian.
    # Padding samples have zero weight (zero residuals); padding starts repeat the first (their results dropped).
    padded = data.pad(shape_bucket(data.beta.shape[0]), shape_bucket(data.j.shape[0]))
    rows = z0.shape[0] + (-z0.shape[0] % START_BUCKET)

    def run(z, penalty):
        z = np.asarray(z[0])
        out = solve_with_prior(
            np.concatenate([z, np.repeat(z[:1], rows - z.shape[0], axis=0)]),
            padded,
            settings,
            np.asarray(penalty),
            term,
            w,
        )
        return tuple(np.asarray(x)[None, : z.shape[0]] for x in out)

    host = _host(settings)
    stage = penalty_schedule(run, z0[None], config.constrained, lambda b, z: _feasible(config, host, z))[0]
    result = _finish(stage, data, targets, config, host, start, "return", accept_poor)
    hess, jac = (np.asarray(x) for x in laplace_hessian(np.asarray(stage.z), padded, settings, term, w))
    hess = 0.5 * (hess + hess.T)
    cov_z = 2.0 * weight**2 * np.linalg.inv(hess)
    cov_z = 0.5 * (cov_z + cov_z.T)
    cov_c = jac @ cov_z @ jac.T
    mean = np.asarray(curve_coefficients(config.parametrisation.build(host.physical(stage.z))))
    # Data outside the family widen the bands (coefficient covariance and model-form error), not the fit's prior.
    scale = band_scale(prior.check)
    label = (
        prior.label if scale == 1.0 else f"{prior.label}; bands widened x{math.sqrt(scale):.2f} (outside the family)"
    )
    posterior = Posterior(
        jnp.asarray(mean),
        jnp.asarray(0.5 * (cov_c + cov_c.T) * scale),
        prior.form_sd_t * math.sqrt(scale),
        prior.form_sd_q * math.sqrt(scale),
        jnp.asarray(cov_z * scale),
        config.free,
        label,
        prior.check,
    )
    # The prior's design warnings (a design outside the sets, an extrapolation) belong to the result, in its file too.
    result = dataclasses.replace(result, warnings=(*result.warnings, *(f"prior: {w}" for w in prior.warnings)))
    if np.linalg.eigvalsh(hess).min() <= 0:
        note = "the Hessian at the optimum is not positive definite: the Laplace posterior is not valid there"
        result = dataclasses.replace(result, warnings=(*result.warnings, note))
    result = dataclasses.replace(result, uncertainty=posterior)
    return PosteriorFit(result, prior, posterior, float(weight), float(data_sigma), _coverage(data))


def posterior_model(posterior: Posterior):
    """The posterior mean curves as a Fourier model (harmonics 0..5)."""
    return coefficient_model(posterior.mean)
