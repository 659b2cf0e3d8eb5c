"""Does the prior fit the data? A predictive check of a user's data against the Wageningen prior.

Two questions, both answered from the prior predictive distribution of the fitted points. Under the prior at a
design d, the data are `y = A c + e` with `c ~ N(mean(d), covariance)` (`A` the curve basis at the points' advance
angles), the harmonic-4 model-form error `f(beta)` and the data noise `e` (DATA_SIGMA, plus the noise the data show
themselves); so `y ~ N(A mean(d), A covariance A^T + diag(f^2) + sigma^2 I)`, an exact Gaussian marginal likelihood
(the evidence of d).

1. **Is the given design probable for these data?** `log_bayes_factor` is the log evidence of the best candidate
   design (`WageningenPrior.candidate_designs`) minus that of the given one. Above `DESIGN_LIMIT` the data are at
   least e^2 (7.4) times as probable under another design of the family: the check warns, and `checked_prior`
   averages the prior over the candidates and the given design by their evidence (the stated design keeps half of
   the prior weight), so the bands widen by the spread of the designs the data allow.
2. **Do the data lie in the family at all?** `misfit` is the squared Mahalanobis distance of the data from the
   best candidate's prediction per data value. Above `FAMILY_LIMIT` no design of the family explains the data (a
   ducted propeller, a table in the wrong units): the check warns, and the posterior's variances (coefficient
   covariance and model-form error) are scaled by `misfit / FAMILY_REFERENCE` (`band_scale`), the factor that brings
   the misfit to that of the clean tables. The prior itself stays as it is for the fit, which it regularises (a
   weaker prior leaves the table's few first-quadrant points to fix 18 parameters).

The limits are set from the leave-one-set-out study of docs/prior-check.md (`scripts/prior_check_study.py`, which
counts false alarms and detections at 0, 3 and 10 % noise on the tables): on the 13 clean tables the log Bayes
factor stays below 1 and the misfit below 0.15, P/D off by 0.2 gives about 2 to 18, and the Ka 4-70 table in
nozzle 19A a misfit of 0.77. A blade number off by one is not detectable from an open-water table (its first
quadrant moves less than the prior's own spread), and the check does not claim it.

The noise the data show: the residual rms of a quartic in beta through C_T and through (2/0.7) C_Q (the curves of
an open-water table are smooth to far below it), added in quadrature to DATA_SIGMA: a noisy table is not mistaken
for a wrong design.
"""

from __future__ import annotations

import math

import numpy as np
from jax.typing import ArrayLike

from ..._core import TORQUE_ARM
from ._gaussian import DATA_SIGMA, FORM_GRID, GaussianPrior, WageningenPrior, curve_basis, design_features
from ._verdict import DESIGN_LIMIT, FAMILY_LIMIT, FAMILY_REFERENCE, STATED_WEIGHT, PriorCheck

__all__ = ["band_scale", "check_prior", "checked_prior"]

#: The most data points the check compares (evenly spread over a longer file): its covariance is (2N) x (2N).
MAX_POINTS = 400


def _subset(beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray):
    """At most `MAX_POINTS` of the points, evenly spread (the predictive covariance is (2N)^2)."""
    if beta.size <= MAX_POINTS:
        return beta, c_t, c_q
    keep = np.unique(np.linspace(0, beta.size - 1, MAX_POINTS).round().astype(int))
    return beta[keep], c_t[keep], c_q[keep]


def _noise(beta: np.ndarray, y: np.ndarray) -> float:
    """Residual rms (dof-corrected) of a quartic in beta through `y`; 0 with too few points to tell."""
    if beta.size <= 6 or np.ptp(beta) <= 0:
        return 0.0
    x = (beta - beta.mean()) / np.ptp(beta)
    basis = np.vander(x, 5)
    residual = y - basis @ np.linalg.lstsq(basis, y, rcond=None)[0]
    return float(np.sqrt(residual @ residual / (beta.size - 5)))


def _evidence(
    prior: WageningenPrior, beta, y, designs: np.ndarray, sigma: float, noise: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Log evidence and misfit (squared Mahalanobis distance per data value, less the expected share of the data's
    `noise`) of `y` (C_T then arm C_Q) at each design; `sigma` the total noise of a value."""
    a_t, a_q = curve_basis(beta, np)
    a = np.concatenate([a_t, TORQUE_ARM * a_q])
    grid, wrapped = np.linspace(0.0, 2 * np.pi, FORM_GRID, endpoint=False), np.mod(beta, 2 * np.pi)
    f_t = np.interp(wrapped, grid, np.asarray(prior.form_sd_t), period=2 * np.pi)
    f_q = np.interp(wrapped, grid, np.asarray(prior.form_sd_q), period=2 * np.pi)
    form = np.concatenate([f_t, TORQUE_ARM * f_q])
    cov = a @ np.asarray(prior.covariance) @ a.T + np.diag(form**2) + sigma**2 * np.eye(y.size)
    chol = np.linalg.cholesky(cov)
    means = design_features(*np.asarray(designs, dtype=float).T, xp=np) @ np.asarray(prior.weights)
    r = np.linalg.solve(chol, (y[None, :] - means @ a.T).T)
    d2 = np.sum(r**2, axis=0)
    # The misfit leaves out what the data's own noise contributes to d^2 in expectation, `noise^2 tr(cov^-1)`: a
    # noisy table of a B-series propeller is not "outside the family".
    inverse = np.linalg.solve(chol.T, np.linalg.solve(chol, np.eye(y.size)))
    expected_noise = noise**2 * float(np.trace(inverse))
    return -0.5 * d2 - np.sum(np.log(np.diag(chol))), np.maximum(d2 - expected_noise, 0.0) / y.size


def check_prior(
    prior: WageningenPrior,
    beta: ArrayLike,
    c_t: ArrayLike,
    c_q: ArrayLike,
    design: tuple[float, float, float] | None = None,
    sigma: float = DATA_SIGMA,
) -> PriorCheck:
    """The predictive check of data (beta in radians, plain C_T and C_Q, 1-D arrays of one length) against the
    family `prior`, at the given `design` (Z, A_E/A_0, P/D) or, without one, at the data's own best design."""
    beta, c_t, c_q = (np.asarray(v, dtype=float).ravel() for v in (beta, c_t, c_q))
    if not (beta.size == c_t.size == c_q.size) or beta.size == 0:
        raise ValueError("check_prior: beta, c_t, c_q must be 1-D arrays of one nonzero length")
    if not all(np.all(np.isfinite(v)) for v in (beta, c_t, c_q)):
        raise ValueError("check_prior: beta, c_t, c_q must be finite")
    beta, c_t, c_q = _subset(beta, c_t, c_q)
    y = np.concatenate([c_t, TORQUE_ARM * c_q])
    noise = math.hypot(_noise(beta, c_t), _noise(beta, TORQUE_ARM * c_q)) / math.sqrt(2.0)
    total = math.hypot(sigma, noise)
    candidates = prior.candidate_designs()
    log_e, misfit = _evidence(prior, beta, y, candidates, total, noise)
    k = int(np.argmax(log_e))
    best = (float(candidates[k][0]), float(candidates[k][1]), float(candidates[k][2]))
    factor = 0.0
    given: tuple[float, float, float] | None = None
    if design is not None:
        given = (float(design[0]), float(design[1]), float(design[2]))
        factor = max(float(log_e[k] - _evidence(prior, beta, y, np.asarray([given]), total)[0][0]), 0.0)
    notes = []
    shown = f"Z {best[0]:g}, A_E/A_0 {best[1]:g}, P/D {best[2]:g}"
    if float(misfit[k]) > FAMILY_LIMIT:
        notes.append(
            f"the data lie outside the Wageningen family: no design of it explains them (misfit {misfit[k]:.2f} per "
            f"value at the best design, {shown}; clean B-series tables about {FAMILY_REFERENCE}; a ducted propeller "
            "or a table in other units?): the bands are widened by the misfit, and the four-quadrant predictions are "
            "extrapolations from a family these data do not belong to"
        )
    if given is not None and factor > DESIGN_LIMIT:
        notes.append(
            f"the data and the given design (Z {given[0]:g}, A_E/A_0 {given[1]:g}, P/D {given[2]:g}) disagree: the "
            f"data are e^{factor:.1f} = {math.exp(min(factor, 700.0)):.3g} times as probable at {shown}; the prior "
            "is averaged over the designs the data allow (the given one keeps half the weight), and the bands "
            "widen accordingly. Check the design (the pitch ratio, above all)"
        )
    return PriorCheck(given, best, factor, float(misfit[k]), noise, float(sigma), int(y.size), tuple(notes))


def checked_prior(
    prior: WageningenPrior, check: PriorCheck, beta: ArrayLike, c_t: ArrayLike, c_q: ArrayLike
) -> GaussianPrior:
    """The prior a fit uses after `check`: the given design's (`WageningenPrior.for_design`) when the data agree
    with it, else averaged over the candidates and the given design by their evidence; from the data alone
    (`for_data`) without a design. (Data outside the family keep the prior for the fit, which it regularises, and
    widen the posterior's bands instead: `band_scale`.)"""
    if check.design is None:
        return prior.for_data(beta, c_t, c_q, math.hypot(check.sigma, check.noise))
    if not check.design_improbable:
        return prior.for_design(*check.design)
    return _averaged(prior, check, beta, c_t, c_q)


def band_scale(check: PriorCheck | None) -> float:
    """The factor on the posterior's variances for data outside the family: `misfit / FAMILY_REFERENCE` (the
    widening that brings the misfit to that of the clean tables), else 1."""
    return check.misfit / FAMILY_REFERENCE if check is not None and check.outside_family else 1.0


def _averaged(prior: WageningenPrior, check: PriorCheck, beta, c_t, c_q) -> GaussianPrior:
    assert check.design is not None
    beta, c_t, c_q = _subset(*(np.asarray(v, dtype=float).ravel() for v in (beta, c_t, c_q)))
    y = np.concatenate([c_t, TORQUE_ARM * c_q])
    designs = np.vstack([[check.design], prior.candidate_designs()])
    log_e, _ = _evidence(prior, beta, y, designs, math.hypot(check.sigma, check.noise))
    share = np.full(designs.shape[0], (1.0 - STATED_WEIGHT) / (designs.shape[0] - 1))
    share[0] = STATED_WEIGHT
    w = np.exp(log_e - log_e.max()) * share
    w /= w.sum()
    stated = prior.for_design(*check.design)
    label = f"{stated.label}, averaged with the designs the data allow (stated design's weight {w[0]:.2g})"
    return prior.mixture(designs, w, label, stated.warnings)
