"""A four-quadrant prior from the Wageningen B-series: the harmonic-4 model's curves as a function of the design.

What the prior is. Each bundled four-quadrant set has a harmonic-4 fit (`fits/results/harmonic-4/`). Its C_T(beta)
and C_Q(beta) are Fourier series of order 5 in beta: 22 numbers (`curve_coefficients`, in the order
`[a_t0..a_t5, b_t1..b_t5, a_q0..a_q5, b_q1..b_q5]`), linear in the curves, so invariant under the parameter
symmetries of the lift/drag form. The prior regresses these 22 numbers on the design by least squares,

    c(Z, A_E/A_0, P/D) = W^T [1, Z - 4, A_E/A_0 - 0.7, P/D - 1, (P/D - 1)^2],

linear in the blade number and the area ratio (the sets vary both at P/D 1.0) and quadratic in P/D (six sets along
B4-70). The sets span two lines of the design space, and nothing varies P/D together with (Z, A_E/A_0): a design
off both lines is an additive extrapolation, flagged by `design_warnings`, as is any design outside the series'
range. The mean is a polynomial in the design: differentiable in it under `jax.grad`.

Its error. The covariance is estimated, not chosen: each training set is left out in turn, the regression is
fitted to the others and the left-out set's coefficients are predicted; the residuals' second moment, shrunk toward
its diagonal by the Schäfer–Strimmer estimate of the optimal weight (12 residuals cannot fill a 22 x 22 matrix), is
the covariance. The harmonic-4 curves differ from the series themselves (the order, and the data's non-monotone
region near beta = -95 deg): that model-form error, measured per beta as the rms over the training sets of series
minus their own harmonic-4 fit, is added to the variance of every band (`form_sd`).

Leave-one-set-out. `jaxprop.fitting.wageningen_prior(exclude=("b4-70-pd1.0",))` builds everything (regression,
covariance, model-form error) from the other sets alone; `WageningenPrior.names` lists the sets it used.

Unknown design. `WageningenPrior.for_data` weights the prior at every design of a grid along the sets' two lines
(`candidate_designs`) by the evidence of the data (the exact Gaussian marginal likelihood: the curves are linear in
the 22 coefficients) and returns the moment-matched mixture.

Units and conventions: C_T and C_Q as in docs/conventions.md (right-handed, beta = atan2(v_a, 0.7 pi n D), radians).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import encode
from ...models import AbstractBands, CoefficientModel, FourierModel, HarmonicModel
from ._verdict import PriorCheck

__all__ = [
    "DATA_SIGMA",
    "DESIGN_RANGE",
    "N_COEFFICIENTS",
    "PREDICTION_ANGLES",
    "BollardPrediction",
    "GaussianPrior",
    "Posterior",
    "PriorSet",
    "WageningenPrior",
    "build_prior",
    "coefficient_model",
    "curve_basis",
    "curve_coefficients",
    "design_features",
    "design_warnings",
]

#: Harmonics of C_T, C_Q in beta of the harmonic-4 model (order K + 1 = 5).
HARMONICS = 5
#: Length of the coefficient vector `[a_t0..a_t5, b_t1..b_t5, a_q0..a_q5, b_q1..b_q5]`.
N_COEFFICIENTS = 4 * HARMONICS + 2
#: The range of the bundled sets: Z 3..7, A_E/A_0 0.40..1.00, P/D 0.5..1.4.
DESIGN_RANGE = {"blades": (3.0, 7.0), "area_ratio": (0.40, 1.00), "pitch_ratio": (0.5, 1.4)}
#: Beta grid (radians, 0.5 deg apart) on which the model-form error is tabulated.
FORM_GRID = 720
#: Default standard deviation of one first-quadrant data point in C_T units (and of (2/0.7) C_Q), for the evidence:
#: the order of the harmonic-4 fits' 0-50 deg rms error against the series (0.003-0.023, median 0.007; README).
DATA_SIGMA = 0.01


def curve_coefficients(model: CoefficientModel) -> jax.Array:
    """The 22 coefficients of a harmonic-4 model's C_T, C_Q (any model with `fourier_coefficients` giving
    harmonics 0..5), in the order `[a_t0..a_t5, b_t1..b_t5, a_q0..a_q5, b_q1..b_q5]`."""
    if not isinstance(model, HarmonicModel):
        raise TypeError(f"curve_coefficients: model must be a HarmonicModel, got {type(model).__name__}")
    a_t, b_t, a_q, b_q = model.fourier_coefficients()
    if a_t.shape[-1] != HARMONICS + 1:
        raise ValueError(f"curve_coefficients: model must have harmonics 0..{HARMONICS}, got {a_t.shape[-1] - 1}")
    return jnp.concatenate([a_t, b_t[1:], a_q, b_q[1:]])


def coefficient_model(c: ArrayLike) -> FourierModel:
    """The Fourier model (harmonics 0..5) of a coefficient vector `c` of shape (22,)."""
    c = jnp.asarray(c, dtype=float)
    if c.shape != (N_COEFFICIENTS,):
        raise ValueError(f"coefficient_model: c must have shape ({N_COEFFICIENTS},), got {c.shape}")
    n = HARMONICS + 1
    zero = jnp.zeros(1, dtype=c.dtype)
    return FourierModel(
        c[:n],
        jnp.concatenate([zero, c[n : 2 * n - 1]]),
        c[2 * n - 1 : 3 * n - 1],
        jnp.concatenate([zero, c[3 * n - 1 :]]),
    )


def curve_basis(beta: ArrayLike, xp: Any = jnp) -> tuple[Any, Any]:
    """`(A_t, A_q)`, each of shape `beta.shape + (22,)`: `C_T(beta) = A_t @ c`, `C_Q(beta) = A_q @ c`."""
    b = xp.asarray(beta, dtype=float)[..., None]
    k = xp.arange(HARMONICS + 1, dtype=float)
    cos, sin = xp.cos(k * b), xp.sin(k * b)[..., 1:]
    zero = xp.zeros((*b.shape[:-1], 2 * HARMONICS + 1))
    return xp.concatenate([cos, sin, zero], axis=-1), xp.concatenate([zero, cos, sin], axis=-1)


def design_features(blades: Any, area_ratio: Any, pitch_ratio: Any, xp: Any = jnp) -> Any:
    """The regression's design features `[1, Z - 4, A_E/A_0 - 0.7, P/D - 1, (P/D - 1)^2]`."""
    z, a, p = (xp.asarray(v, dtype=float) for v in (blades, area_ratio, pitch_ratio))
    return xp.stack([xp.ones_like(z), z - 4.0, a - 0.7, p - 1.0, (p - 1.0) ** 2], axis=-1)


def design_warnings(blades: float, area_ratio: float, pitch_ratio: float) -> tuple[str, ...]:
    """What to know of a design: outside the series' range (`DESIGN_RANGE`), or off the two lines the sets span
    (P/D 1.0, and Z 4 with A_E/A_0 0.70), where the prior is an additive extrapolation."""
    out = []
    for name, value in (("blades", blades), ("area_ratio", area_ratio), ("pitch_ratio", pitch_ratio)):
        if not np.isfinite(value):
            raise ValueError(f"design: {name} must be a finite number, got {value!r}")
        lo, hi = DESIGN_RANGE[name]
        if not lo - 1e-9 <= value <= hi + 1e-9:
            out.append(f"{name} = {value:g} is outside the Wageningen sets' range {lo:g}..{hi:g}: extrapolated")
    on_pd_line = abs(blades - 4.0) < 1e-9 and abs(area_ratio - 0.70) < 1e-9
    if abs(pitch_ratio - 1.0) > 1e-9 and not on_pd_line:
        out.append(
            f"the design (Z {blades:g}, A_E/A_0 {area_ratio:g}, P/D {pitch_ratio:g}) is off the sets' two lines "
            "(P/D 1.0; B4-70 at any P/D): the prior adds the P/D and the (Z, A_E/A_0) effects, untested together"
        )
    return tuple(out)


class GaussianPrior(eqx.Module):
    """A Gaussian over the 22 curve coefficients, with the model-form error of the harmonic-4 curves.

    - `mean`: (22,); `covariance`: (22, 22), symmetric positive definite.
    - `form_sd_t`, `form_sd_q`: (FORM_GRID,) model-form standard deviation of C_T and C_Q on
      `beta = 2 pi i / FORM_GRID` (added in quadrature to every band).
    - `label`: what the prior is (for reports); `warnings`: design warnings; `weights`: for an evidence-weighted
      prior, the posterior weights of the candidate designs (else empty), and `designs` those designs (n, 3).
    - `check`: the predictive check of the data it was chosen for (`jaxprop.fitting.prior.PriorCheck`), or None.
    """

    mean: jax.Array
    covariance: jax.Array
    form_sd_t: jax.Array
    form_sd_q: jax.Array
    label: str = eqx.field(static=True, default="")
    warnings: tuple[str, ...] = eqx.field(static=True, default=())
    weights: np.ndarray = eqx.field(default_factory=lambda: np.zeros(0))
    designs: np.ndarray = eqx.field(default_factory=lambda: np.zeros((0, 3)))
    check: PriorCheck | None = eqx.field(static=True, default=None)

    def whitening(self) -> jax.Array:
        """`L^{-1}` with `covariance = L L^T`: the prior residual is `L^{-1} (c - mean)`."""
        chol = jnp.linalg.cholesky(self.covariance)
        return jax.scipy.linalg.solve_triangular(chol, jnp.eye(N_COEFFICIENTS, dtype=chol.dtype), lower=True)

    def form_sd(self, beta: ArrayLike) -> tuple[jax.Array, jax.Array]:
        """Model-form standard deviations of C_T, C_Q at beta (radians), periodic linear interpolation."""
        grid = jnp.linspace(0.0, 2 * jnp.pi, FORM_GRID, endpoint=False)
        b = jnp.mod(jnp.asarray(beta, dtype=float), 2 * jnp.pi)
        return (
            jnp.interp(b, grid, self.form_sd_t, period=2 * jnp.pi),
            jnp.interp(b, grid, self.form_sd_q, period=2 * jnp.pi),
        )

    def model(self) -> FourierModel:
        """The prior mean as a Fourier model (harmonics 0..5)."""
        return coefficient_model(self.mean)

    def bands(self, beta: ArrayLike) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
        """`(C_T mean, C_T sd, C_Q mean, C_Q sd)` at beta (radians): coefficient covariance and model form."""
        a_t, a_q = curve_basis(beta)
        f_t, f_q = self.form_sd(beta)
        sd_t = jnp.sqrt(jnp.einsum("...i,ij,...j->...", a_t, self.covariance, a_t) + f_t**2)
        sd_q = jnp.sqrt(jnp.einsum("...i,ij,...j->...", a_q, self.covariance, a_q) + f_q**2)
        return a_t @ self.mean, sd_t, a_q @ self.mean, sd_q


@dataclasses.dataclass(frozen=True)
class PriorSet:
    """One four-quadrant set the prior learns from: its `name`, its `design` (Z, A_E/A_0, P/D), the 22 curve
    coefficients of its harmonic-4 fit (`curve_coefficients`), and its own four-quadrant `series` (a model, for
    the model-form error). `jaxprop.fitting.wageningen_sets()` gives the bundled ones."""

    name: str
    design: tuple[float, float, float]
    coefficients: np.ndarray
    series: CoefficientModel


def _regression(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    return coef


def _shrunk_covariance(e: np.ndarray) -> tuple[np.ndarray, float]:
    """Second moment of the rows of `e` (zero-mean residuals) shrunk toward its diagonal with the Schäfer–Strimmer
    weight `sum Var(s_ij) / sum s_ij^2` over i != j (clipped to [0, 1])."""
    m = e.shape[0]
    w = e[:, :, None] * e[:, None, :]
    s = w.mean(axis=0)
    var = m / (m - 1.0) ** 3 * ((w - s) ** 2).sum(axis=0)
    off = ~np.eye(s.shape[0], dtype=bool)
    lam = float(np.clip(var[off].sum() / max((s[off] ** 2).sum(), 1e-300), 0.0, 1.0))
    return (1.0 - lam) * s + lam * np.diag(np.diag(s)), lam


class WageningenPrior(eqx.Module):
    """The design regression and its leave-one-set-out covariance (`wageningen_prior` builds it).

    - `names`: the sets used; `designs`: their (Z, A_E/A_0, P/D), shape (n, 3); `coefficients` (n, 22).
    - `weights`: regression coefficients (5, 22) on `[1, Z - 4, A_E/A_0 - 0.7, P/D - 1, (P/D - 1)^2]`.
    - `covariance`: (22, 22) from the leave-one-set-out residuals among `names`; `shrinkage`: its weight.
    - `loo_residuals`: (n, 22) those residuals; `form_sd_t`, `form_sd_q`: model-form error (see `GaussianPrior`).
    """

    names: tuple[str, ...] = eqx.field(static=True)
    designs: np.ndarray
    coefficients: np.ndarray
    weights: jax.Array
    covariance: jax.Array
    shrinkage: float = eqx.field(static=True)
    loo_residuals: np.ndarray
    form_sd_t: jax.Array
    form_sd_q: jax.Array

    def mean(self, blades: ArrayLike, area_ratio: ArrayLike, pitch_ratio: ArrayLike) -> jax.Array:
        """The prior mean (22,) at a design; differentiable in all three (a continuous Z is a relaxation)."""
        return design_features(blades, area_ratio, pitch_ratio) @ self.weights

    def for_design(self, blades: float, area_ratio: float, pitch_ratio: float) -> GaussianPrior:
        """The prior of a known design, with its `design_warnings`."""
        for name, value in (("blades", blades), ("area_ratio", area_ratio), ("pitch_ratio", pitch_ratio)):
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
                raise ValueError(f"WageningenPrior.for_design: {name} must be a number, got {value!r}")
        notes = design_warnings(float(blades), float(area_ratio), float(pitch_ratio))
        label = f"wageningen (Z {blades:g}, A_E/A_0 {area_ratio:g}, P/D {pitch_ratio:g}; {len(self.names)} sets)"
        return GaussianPrior(
            self.mean(blades, area_ratio, pitch_ratio), self.covariance, self.form_sd_t, self.form_sd_q, label, notes
        )

    def candidate_designs(self) -> np.ndarray:
        """The designs the evidence weighs (n, 3), on the two lines the sets span: P/D 1.0 with Z 3..7 and
        A_E/A_0 0.40..1.00 by 0.05, and B4-70 with P/D 0.5..1.4 by 0.05. Designs off the lines are additive
        extrapolations that no set tests (a first validation run with the whole box as candidates averaged Z and
        A_E/A_0 over it: astern within 15 % on 5 of 13 sets, against 8 measured here; docs/prior-validation.md)."""
        z = np.arange(3.0, 7.5)
        a = np.round(np.arange(0.40, 1.0001, 0.05), 4)
        p = np.round(np.arange(0.5, 1.4001, 0.05), 4)
        at_pd1 = np.stack([g.ravel() for g in np.meshgrid(z, a, [1.0], indexing="ij")], axis=-1)
        b4_70 = np.stack([np.full(p.size, 4.0), np.full(p.size, 0.7), p], axis=-1)
        return np.concatenate([at_pd1, b4_70])

    def evidence(self, beta: ArrayLike, c_t: ArrayLike, c_q: ArrayLike, sigma: float = DATA_SIGMA) -> np.ndarray:
        """Log marginal likelihood of data (beta, C_T, C_Q; radians) at each `candidate_designs` row: the curves are
        `A c`, `c ~ N(mean(design), covariance)`, plus independent noise `sigma` on C_T and on (2/0.7) C_Q."""
        beta, c_t, c_q = (np.asarray(v, dtype=float) for v in (beta, c_t, c_q))
        if not (beta.shape == c_t.shape == c_q.shape) or beta.ndim != 1 or beta.size == 0:
            raise ValueError("WageningenPrior.evidence: beta, c_t, c_q must be 1-D arrays of one nonzero length")
        if not sigma > 0:
            raise ValueError(f"WageningenPrior.evidence: sigma must be > 0, got {sigma!r}")
        a_t, a_q = curve_basis(beta, np)
        arm = 2.0 / 0.7
        a = np.concatenate([a_t, arm * a_q])
        y = np.concatenate([c_t, arm * c_q])
        cov = a @ np.asarray(self.covariance) @ a.T + sigma**2 * np.eye(y.size)
        chol = np.linalg.cholesky(cov)
        means = design_features(*self.candidate_designs().T, xp=np) @ np.asarray(self.weights)
        r = np.linalg.solve(chol, (y[None, :] - means @ a.T).T)
        return -0.5 * np.sum(r**2, axis=0) - np.sum(np.log(np.diag(chol))) - 0.5 * y.size * np.log(2 * np.pi)

    def for_data(self, beta: ArrayLike, c_t: ArrayLike, c_q: ArrayLike, sigma: float = DATA_SIGMA) -> GaussianPrior:
        """The prior of an unknown design: the candidate designs weighted by the evidence of the data, moment-matched
        to one Gaussian (mean of the means; covariance plus the spread of the means)."""
        log_e = self.evidence(beta, c_t, c_q, sigma)
        w = np.exp(log_e - log_e.max())
        w /= w.sum()
        designs = self.candidate_designs()
        best = designs[int(np.argmax(w))]
        label = (
            f"wageningen, design from the data (evidence-weighted; most likely Z {best[0]:g}, "
            f"A_E/A_0 {best[1]:g}, P/D {best[2]:g}; {len(self.names)} sets)"
        )
        return self.mixture(designs, w, label)

    def mixture(self, designs: np.ndarray, w: np.ndarray, label: str, warnings: tuple[str, ...] = ()) -> GaussianPrior:
        """The prior averaged over `designs` (n, 3) with weights `w` (n,, summing to 1), moment-matched to one
        Gaussian: the weighted mean of the means, the covariance plus the spread of the means."""
        means = design_features(*designs.T, xp=np) @ np.asarray(self.weights)
        mean = w @ means
        spread = (means - mean).T @ (w[:, None] * (means - mean))
        return GaussianPrior(
            jnp.asarray(mean),
            self.covariance + jnp.asarray(spread),
            self.form_sd_t,
            self.form_sd_q,
            label,
            warnings,
            w,
            designs,
        )


def build_prior(sets: Sequence[PriorSet], exclude: Sequence[str] = ()) -> WageningenPrior:
    """The Wageningen prior from `sets` less those named in `exclude` (leave-one-set-out: the regression, the
    covariance and the model-form error are then built from the others alone). `jaxprop.fitting.wageningen_prior`
    calls it with the bundled sets."""
    sets = [s for s in sets if s.name not in set(exclude)]
    names = tuple(s.name for s in sets)
    designs = np.asarray([s.design for s in sets])
    y = np.stack([s.coefficients for s in sets])
    x = design_features(*designs.T, xp=np)
    weights = _regression(x, y)
    loo = np.stack([y[i] - x[i] @ _regression(np.delete(x, i, 0), np.delete(y, i, 0)) for i in range(len(sets))])
    covariance, lam = _shrunk_covariance(loo)
    grid = np.linspace(0.0, 2 * np.pi, FORM_GRID, endpoint=False)
    a_t, a_q = curve_basis(grid, np)
    err_t, err_q = [], []
    for s, c in zip(sets, y, strict=True):
        d_t, d_q = (np.asarray(v) for v in s.series.coefficients(grid))
        err_t.append(d_t - a_t @ c)
        err_q.append(d_q - a_q @ c)
    form_t, form_q = (np.sqrt(np.mean(np.square(e), axis=0)) for e in (err_t, err_q))
    return WageningenPrior(
        names,
        designs,
        y,
        jnp.asarray(weights),
        jnp.asarray(covariance),
        lam,
        loo,
        jnp.asarray(form_t),
        jnp.asarray(form_q),
    )


#: Angles (radians) of the predictions the report lists: bollard ahead and astern, shaft stopped moving ahead,
#: crash back at J = -0.7 pi (beta = 135 deg).
PREDICTION_ANGLES = {
    "bollard ahead": 0.0,
    "bollard astern": math.pi,
    "shaft stopped (90 deg)": 0.5 * math.pi,
    "crash back (135 deg)": 0.75 * math.pi,
}


@dataclasses.dataclass(frozen=True)
class BollardPrediction:
    """A predicted point of the curves: `beta_deg`, `c_t`, `c_q` (posterior mean) with standard deviations `sd_t`,
    `sd_q` (coefficient covariance and model form), and `k_t`, `k_q` = `(pi/8) C (J^2 + 0.49 pi^2)` at J = 0 for the
    bollard points (NaN elsewhere)."""

    beta_deg: float
    c_t: float
    sd_t: float
    c_q: float
    sd_q: float
    k_t: float
    k_q: float


class Posterior(AbstractBands):
    """The Laplace posterior of a fit with a prior, as what reproduces its bands.

    - `mean` (22,): curve coefficients at the optimum; `covariance` (22, 22): their posterior covariance.
    - `form_sd_t`, `form_sd_q`: the prior's model-form error (see `jaxprop.fitting.GaussianPrior`).
    - `parameter_covariance`: of the free parameters `free` (the fit's unknowns), `2 prior_weight^2 H^{-1}`.
    - `prior`: what the prior was (`GaussianPrior.label`: the family, the design or how it was weighted), recorded
      in the result file so that a result says what it was fitted with ("" in files written before).
    - `check`: the prior's predictive check against the data (`PriorCheck`; None for a prior given as a
      `GaussianPrior`, and in files written before).
    """

    mean: jax.Array
    covariance: jax.Array
    form_sd_t: jax.Array
    form_sd_q: jax.Array
    parameter_covariance: jax.Array
    free: tuple[str, ...] = eqx.field(static=True)
    prior: str = eqx.field(static=True, default="")
    check: PriorCheck | None = eqx.field(static=True, default=None)

    def bands(self, beta) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
        """`(C_T mean, C_T sd, C_Q mean, C_Q sd)` at beta (radians)."""
        return GaussianPrior(self.mean, self.covariance, self.form_sd_t, self.form_sd_q).bands(beta)

    def samples(self, count: int, seed: int = 0) -> FourierModel:
        """`count` draws of the curve coefficients from the posterior (mean, covariance), as one `FourierModel`
        whose arrays carry a leading batch axis of `count`: `jax.vmap` over it evaluates every draw at once (Monte
        Carlo, robust control). The draws carry the coefficient covariance only, not the model-form error that
        `bands` adds (that error is no distribution over models), and a draw need not be passive or monotone."""
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 10**6:
            raise ValueError(f"samples: count must be a whole number from 1 to 10^6, got {count!r}")
        cov = np.asarray(self.covariance, dtype=float)
        # An eigen-decomposition, not a Cholesky factor: the covariance is positive semi-definite (22 coefficients,
        # fewer identified directions), and the clipped eigenvalues keep the draws real.
        values, vectors = np.linalg.eigh(0.5 * (cov + cov.T))
        root = vectors * np.sqrt(np.clip(values, 0.0, None))
        z = np.random.default_rng(seed).standard_normal((count, N_COEFFICIENTS))
        draws = np.asarray(self.mean, dtype=float) + z @ root.T
        return jax.vmap(coefficient_model)(jnp.asarray(draws))

    def predictions(self) -> dict[str, BollardPrediction]:
        """The points of `PREDICTION_ANGLES` with their standard deviations."""
        beta = np.asarray(list(PREDICTION_ANGLES.values()))
        m_t, s_t, m_q, s_q = (np.asarray(v) for v in self.bands(beta))
        scale = np.pi / 8 * 0.49 * np.pi**2
        out = {}
        for i, (name, b) in enumerate(PREDICTION_ANGLES.items()):
            bollard = name.startswith("bollard")
            out[name] = BollardPrediction(
                math.degrees(b),
                float(m_t[i]),
                float(s_t[i]),
                float(m_q[i]),
                float(s_q[i]),
                float(m_t[i] * scale) if bollard else math.nan,
                float(m_q[i] * scale) if bollard else math.nan,
            )
        return out

    def to_json(self) -> dict[str, Any]:
        """The `uncertainty` block of a result file: what reproduces the bands (and the predictions), through the
        codec."""
        return encode(
            {
                "kind": "laplace",
                "coefficients": "[a_t0..a_t5, b_t1..b_t5, a_q0..a_q5, b_q1..b_q5] of C_T, C_Q in beta",
                "mean": self.mean,
                "covariance": self.covariance,
                "form_sd_t": self.form_sd_t,
                "form_sd_q": self.form_sd_q,
                "free": self.free,
                "prior": self.prior,
                **({} if self.check is None else {"check": self.check}),
                "parameter_covariance": self.parameter_covariance,
                "predictions": self.predictions(),
            }
        )

    @classmethod
    def from_json(cls, doc: Any, where: str = "uncertainty") -> Posterior:
        if not isinstance(doc, dict) or doc.get("kind") != "laplace":
            raise ValueError(f"{where}: expected an object with kind 'laplace'")
        try:
            arrays = [
                np.asarray(doc[k], dtype=float)
                for k in ("mean", "covariance", "form_sd_t", "form_sd_q", "parameter_covariance")
            ]
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"{where}: missing or malformed field ({error})") from None
        if arrays[0].shape != (22,) or arrays[1].shape != (22, 22) or not all(np.all(np.isfinite(a)) for a in arrays):
            raise ValueError(f"{where}: 'mean' must hold 22 and 'covariance' 22 x 22 finite numbers")
        mean, covariance, form_sd_t, form_sd_q, parameter_covariance = (jnp.asarray(a) for a in arrays)
        prior = doc.get("prior", "")
        if not isinstance(prior, str):
            raise ValueError(f"{where}: 'prior' must be a string, got {type(prior).__name__}")
        check = None if doc.get("check") is None else PriorCheck.from_json(doc["check"], f"{where}.check")
        free = tuple(doc.get("free", ()))
        return cls(mean, covariance, form_sd_t, form_sd_q, parameter_covariance, free, prior, check)
