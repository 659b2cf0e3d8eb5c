"""The fitting entry points: `fit`, `fit_batch`, `bootstrap`.

Each prepares targets and starts on the host, runs the compiled solver (one compilation per model kind and shapes,
shared by every later call whatever its weights), and turns the solver's best point into a typed `FitResult`:
parameters, metrics, independent constraint checks, identifiability, the quality gate and warnings.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable, Sequence
from typing import Any, Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh

from .._core import ExportedProgram, JsonCodec
from ..analysis import ETA_LIMIT, OpenWaterFacts, block, check_mesh, gather, gather_rows, pad_rows, put_rows, replicate
from ._config import FitConfig, Settings
from ._objective import residual_vector
from ._parametrisation import lift_drag_of
from ._report import (
    ConstraintMargins,
    FitMetrics,
    Identifiability,
    constraint_failures,
    constraint_margins,
    four_quadrant_metrics,
    identifiability,
    metrics,
)
from ._result import FitError, FitResult
from ._solve import Stage, penalty_schedule, solve, solve_batch
from ._targets import FitData, Targets, fit_data

__all__ = ["POOR_FIT_RATIO", "BootstrapResult", "bootstrap", "fit", "fit_batch"]

#: The quality gate: a fit is poor if its rms error of C_T (or C_Q) over the window exceeds this fraction of the
#: rms of the data's own C_T (C_Q) there. Measured on the atlas (fits/README.md): the default L fits reach 0.03-0.28
#: for C_T and 0.07-0.37 for C_Q, except b4-70-pd0.5, whose small torque in the window the model misses (C_Q 0.80:
#: flagged poor, as it misses the quality bar); an H fit to b4-70-pd1.4 reaches 0.53; random data 1.0, negative
#: C_T throughout 0.69.
POOR_FIT_RATIO = 0.6


#: Starts are padded to a multiple of this, data to `shape_bucket` sizes, so that compiled solvers are shared.
START_BUCKET = 8


def shape_bucket(n: int) -> int:
    """The padded size of n samples: the next power of two, at least 128.

    Why at least 128: the default propeller's 101 samples and a user's table of a few dozen rows then share one
    compiled (and exported) solver, while padding costs little, since the penalty grids' 900 points outweigh the
    data in every step."""
    return max(128, 1 << max(int(n) - 1, 0).bit_length())


def _require_x64(what: str) -> None:
    if not jax.config.read("jax_enable_x64"):
        raise RuntimeError(f"{what} needs float64: call jax.config.update('jax_enable_x64', True) first")


def _pitch_angle(config: FitConfig, targets: Targets) -> float:
    phi = config.fixed.get("pitch_angle", targets.pitch_angle)
    if phi is None:
        raise ValueError(
            f"{targets.source.text}: the pitch angle is unknown: give pitch_angle (radians) or the data's pitch ratio "
            "(metadata '# pitch_ratio: <P/D>' in the file, or --pitch-ratio on the command line)"
        )
    return float(phi)


def _validate_source(targets: Targets) -> None:
    """Data validation before a fit: a Fourier file with findings (e.g. the published 100 C_T* scaling read as
    plain coefficients) is refused with the findings, as `jaxprop data check` reports them. Bundled sets carry
    documented defects (docs/provenance.md) and are fitted as published."""
    src = targets.source
    findings = src.findings
    if findings:
        listed = "; ".join(findings[:3])
        raise ValueError(
            f"{src.text}: the data fail validation ({len(findings)} finding(s): {listed}). If the file holds the "
            "published tables' 100 C_T* and -1000 C_Q*, give --scaling published (library: "
            "jaxprop.data.read(path, scaling='published')); 'jaxprop data check' lists every finding"
        )


def _starts(config: FitConfig, data: FitData, targets: Targets, phi: float) -> np.ndarray:
    p = config.parametrisation
    source_model = targets.source.obj if targets.source.is_model else None
    lift_drag = None if source_model is not None else lift_drag_of(data.c_t, data.c_q, data.beta)
    rows = []
    for start in p.starts(source_model, lift_drag, phi):
        params = {**start, "pitch_angle": phi, **config.fixed}
        z = p.unknowns(params, config.fixed, config.constrained)
        rows.append([z[name] for name in config.free])
    return np.unique(np.asarray(rows, dtype=float), axis=0)


def _host(settings: Settings) -> Settings:
    """The settings with NumPy leaves, for post-processing on the host without eager JAX dispatch."""
    return jax.tree.map(np.asarray, settings)


def _params(settings: Settings, z: np.ndarray) -> dict[str, float]:
    return {k: float(v) for k, v in settings.physical(np.asarray(z)).items()}


def _model_or_none(config: FitConfig, params: dict[str, float]):
    try:
        return config.parametrisation.build(params), None
    except ValueError as error:
        return None, str(error)


def _jacobian_of(x: jax.Array, data: FitData, settings: Settings):
    """Jacobian and value of the plain residuals (no transform, no penalty) in the free physical parameters;
    compiled once per model kind and shapes, with every value traced."""
    p = settings.parametrisation

    def fn(v):
        return residual_vector(p.build(settings.physical(v)), data, settings, jnp.asarray(0.0))

    return jax.jacfwd(fn)(x), fn(x)


_jacobian = ExportedProgram("fit-jacobian", _jacobian_of)


def _identifiability(config: FitConfig, data: FitData, params: dict[str, float]) -> Identifiability:
    free = config.free
    # The same problem with every non-free parameter held at its fitted value, unconstrained (so that the unknowns
    # are the physical parameters themselves).
    plain = dataclasses.replace(config, constrained=False, fixed={k: v for k, v in params.items() if k not in free})
    settings = plain.settings(params["pitch_angle"])
    # Padded to the solver's shape buckets, so that a data set of another size reuses the compiled (and exported)
    # Jacobian; the padding's rows (zero weight, so zero residuals and derivatives) are dropped again, so that the
    # residual count and hence the covariance's degrees of freedom are the data's own. The rows follow
    # `residual_vector`: C_T and C_Q per sample, then the efficiency targets.
    n, m = int(data.beta.shape[0]), int(data.j.shape[0])
    size, size_j = shape_bucket(n), shape_bucket(m)
    padded = data.pad(size, size_j)
    rows = np.concatenate([np.arange(n), size + np.arange(n), 2 * size + np.arange(m)])

    def jacobian(x):
        jac, r = (np.asarray(v) for v in _jacobian(np.asarray(x), padded, settings))
        return jac[rows], r[rows]

    return identifiability(jacobian, np.asarray([params[k] for k in free]), free)


def _warnings(config: FitConfig, params: dict[str, float], m: FitMetrics, targets: Targets) -> list[str]:
    out = []
    if config.constrained and "cd_min" in config.free and params.get("cd_min", 1.0) < 1e-8:
        out.append(
            f"c_Dmin = {params['cd_min']:.3g} is at its bound 0: the efficiency reaches 1 where c_D = 0 (passive, "
            "but no minimum drag); fix it (--fix cd_min=...) if that is unphysical"
        )
    if m.model.eta_peak >= 0.98:
        data_peak = m.data.eta_peak
        versus = f" against {data_peak:.3f} in the data" if np.isfinite(data_peak) else ""
        out.append(f"the model's peak eta_0 is {m.model.eta_peak:.4f}{versus}: efficiency (nearly) reaches 1")
    if targets.dropped:
        out.append(
            f"{targets.dropped} data points lie outside the beta window and were left out ({targets.points} used)"
        )
    return out


def _poor(m: FitMetrics, data: FitData) -> list[str]:
    """The quality gate (relative to the data's own scale, so it means the same for any propeller)."""
    out = []
    for label, err, values, weights in (("C_T", m.rms_ct, data.c_t, data.w_t), ("C_Q", m.rms_cq, data.c_q, data.w_q)):
        used = np.asarray(weights) > 0
        if not np.any(used):
            continue
        scale = float(np.sqrt(np.mean(np.asarray(values)[used] ** 2)))
        if not (scale > 0):
            out.append(f"the data's {label} is zero throughout the window: nothing to fit")
        elif not (err <= POOR_FIT_RATIO * scale):
            out.append(
                f"poor fit: rms {label} error {err:.3g} is {err / scale:.0%} of the data's rms {label} {scale:.3g} "
                f"(the gate is {POOR_FIT_RATIO:.0%}); the model cannot follow these data"
            )
    return out


def _finish(
    stage: Stage,
    data: FitData,
    targets: Targets,
    config: FitConfig,
    settings: Settings,
    start: float,
    on_failure: str,
    accept_poor: bool,
) -> FitResult:
    p = config.parametrisation
    failures = list(stage.failures)
    params = p.canonical(_params(settings, stage.z))
    params = {k: params[k] for k in (*p.names, "pitch_angle")}
    model, invalid = _model_or_none(config, params)
    fit_metrics = functools.partial(
        FitMetrics,
        starts=int(stage.ok.size),
        starts_converged=int(stage.ok.sum()),
        iterations=stage.steps,
        iterations_total=stage.iterations,
        penalty_weight=stage.penalty,
        points=targets.points,
        dropped=targets.dropped,
    )
    warnings: list[str] = []
    if model is not None:
        measured = metrics(model, data, p)
        margins = measured.constraints
        ident = _identifiability(config, data, params)
        errors = (measured.rms_ct, measured.max_ct, measured.rms_cq, measured.max_cq)
        four_quadrant = four_quadrant_metrics(model, targets.source)
        own = targets.source.own_fit(model)
        m = fit_metrics(
            *errors, measured.facts, targets.facts, margins, ident, four_quadrant=four_quadrant, own_data=own
        )
        if config.constrained:
            eta = measured.facts.eta_peak
            failures.extend(constraint_failures(margins, p, None if p.lossless_by_form else eta))
            if p.lossless_by_form and not eta < ETA_LIMIT:
                warnings.append(
                    f"peak open-water efficiency {eta:.4f}: the {p.kind}-model reaches 1 by its form (c_D = 0 on the "
                    "thrusting branch), so jaxprop check says no to eta_below_one; the L-model removes this defect"
                )
        if ident.unidentifiable and not p.overparametrised:
            failures.append(
                f"parameters not identifiable from these data (Jacobian condition number {ident.condition_number:.3g}"
                f"): {'; '.join(ident.unidentifiable)}. Fix some parameters (fixed=... / --fix), add data, or scale "
                "a published model with bollard_correction"
            )
        if ident.unidentifiable and p.overparametrised:
            warnings.append(
                f"some harmonics are poorly determined by these data (Jacobian condition number "
                f"{ident.condition_number:.3g}); the fitted curves, which the checks and metrics measure, are not"
            )
        poor = _poor(m, data)
        (warnings if accept_poor else failures).extend(poor)
        warnings.extend(_warnings(config, params, m, targets))
    else:
        failures.append(f"the fitted parameters are not a valid model: {invalid}")
        nan = float("nan")
        empty = OpenWaterFacts(*([nan] * 8))
        m = fit_metrics(nan, nan, nan, nan, empty, targets.facts, ConstraintMargins(nan, nan, nan, nan, nan), None)
    m = dataclasses.replace(m, wall_time_s=time.perf_counter() - start)
    result = FitResult(model, params, not failures, tuple(failures), m, config, targets, tuple(warnings))
    if failures and on_failure == "raise":
        raise FitError("fit failed: " + "; ".join(failures), result)
    return result


def _feasible(config: FitConfig, settings: Settings, z: np.ndarray) -> bool:
    model, _ = _model_or_none(config, _params(settings, z))
    return model is not None and not constraint_failures(
        constraint_margins(model, config.parametrisation), config.parametrisation
    )


def _refuse_one_quadrant(config: FitConfig, data: FitData, targets: Targets) -> None:
    """A harmonic model is not determined by first-quadrant data alone (its other quadrants would be free)."""
    beta = np.mod(np.asarray(data.beta)[(np.asarray(data.w_t) > 0) | (np.asarray(data.w_q) > 0)], 2 * np.pi)
    if config.model.startswith("harmonic") and not targets.source.is_model and np.all(beta < 0.5 * np.pi):
        raise ValueError(
            f"{targets.source.text}: these data cover the first quadrant only (beta {np.rad2deg(beta.min()):.0f}.."
            f"{np.rad2deg(beta.max()):.0f} deg), which does not determine the {config.model} model's other quadrants. "
            "Fit it with a four-quadrant prior (--prior wageningen; library: jaxprop.fitting.fit_with_prior), or fit "
            "the L-model (--model L), which extends the first quadrant by point symmetry"
        )


def _check_on_failure(on_failure: str) -> None:
    if on_failure not in ("raise", "return"):
        raise ValueError(f"on_failure must be 'raise' or 'return', got {on_failure!r}")


def fit(
    source: Any,
    config: FitConfig | None = None,
    *,
    on_failure: Literal["raise", "return"] = "raise",
    accept_poor: bool = False,
    **overrides: Any,
) -> FitResult:
    """Fit a model (the L-model by default) to `source`: a resolved source (`jaxprop.resolve`), a model, a
    polynomial or a data set.

    Keyword `overrides` replace fields of `config` (e.g. `fit("b4-70-pd1.4", model="H")`). Raises `FitError` if the
    solver does not converge from any start, a constraint is violated, the parameters are not identifiable, or the
    fit fails the quality gate (`POOR_FIT_RATIO`; `accept_poor=True` turns that into a warning); with
    `on_failure="return"` the result comes back with `success=False` and the reasons in `failures`. Requires
    float64 (`jax.config.update("jax_enable_x64", True)`).
    """
    _require_x64("fit")
    _check_on_failure(on_failure)
    config = dataclasses.replace(config or FitConfig(), **overrides)
    start = time.perf_counter()
    data, targets = fit_data(source, config)
    _validate_source(targets)
    _refuse_one_quadrant(config, data, targets)
    phi = _pitch_angle(config, targets)
    settings = config.settings(phi)
    z0 = _starts(config, data, targets, phi)
    # Shape buckets: a data set of another size, or another number of starts, reuses the compiled (and exported)
    # solver. Padding samples have zero weight; padding starts repeat the first (their results are dropped).
    # Every penalty stage (the later ones warm-start from one point) runs the same shapes.
    padded = data.pad(shape_bucket(data.beta.shape[0]), shape_bucket(data.j.shape[0]))
    rows = z0.shape[0] + (-z0.shape[0] % START_BUCKET)

    def run(z, penalty):  # a batch of one; the batch axis is added and removed on the host
        z = np.asarray(z[0])
        starts = np.concatenate([z, np.repeat(z[:1], rows - z.shape[0], axis=0)])
        out = solve(starts, padded, settings, np.asarray(penalty))
        return tuple(np.asarray(x)[None, : z.shape[0]] for x in out)

    host = _host(settings)
    stage = penalty_schedule(run, z0[None], config.constrained, lambda b, z: _feasible(config, host, z))[0]
    return _finish(stage, data, targets, config, host, start, on_failure, accept_poor)


def _stack(trees):
    # On the host: NumPy stacking compiles nothing (jnp.stack would, once per shape).
    return jax.tree.map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *trees)


def fit_batch(
    sources: Sequence[Any],
    config: FitConfig | None = None,
    *,
    on_failure: Literal["raise", "return"] = "return",
    accept_poor: bool = False,
    progress: Callable[[int, int], None] | None = None,
    mesh: Mesh | None = None,
    **overrides: Any,
) -> list[FitResult]:
    """Fit one model kind to each of many data sets, all solved together: one vmapped Levenberg-Marquardt call
    (data sets x starts) per penalty stage, compiled once for the batch's shapes.

    Each result is what `fit(source, config)` gives for that source (same starts, penalty schedule, checks), to the
    solver's tolerance. Data sets of different sizes are padded with zero-weight samples. By default failed fits are
    returned flagged (`success=False`) rather than raised, so that one bad data set does not hide the others.
    `progress(done, total)` is told how many data sets are finished after each penalty stage (e.g.
    `jaxprop.analysis.text_progress(unit="fits")`). With a device `mesh` (`jaxprop.analysis.device_mesh`) the data sets
    are split over its devices (padded to a multiple of the device count with copies of the last one); the results
    are the same.
    """
    _require_x64("fit_batch")
    _check_on_failure(on_failure)
    config = dataclasses.replace(config or FitConfig(), **overrides)
    start = time.perf_counter()
    problem = batch_problem(sources, config, None if mesh is None or not sources else pad_rows(len(sources), mesh))
    prepared, hosts, pick = problem.prepared, problem.hosts, problem.pick
    run = _batch_runner(problem.data, problem.settings, mesh)
    feasible = lambda b, z: _feasible(config, hosts[pick[b]], z)  # noqa: E731
    report = None if progress is None else lambda done, total: progress(min(done, len(sources)), len(sources))
    stages = penalty_schedule(run, problem.starts, config.constrained, feasible, report)
    stages = stages[: len(sources)]
    return [
        _finish(stage, data, targets, config, host, start, on_failure, accept_poor)
        for stage, (data, targets), host in zip(stages, prepared, hosts, strict=True)
    ]


@dataclasses.dataclass(frozen=True)
class BatchProblem:
    """The stacked problem that `fit_batch` hands to the batched solver (`jaxprop.fitting.solve_batch`), one row
    per data set, `rows >= len(sources)` (padding rows repeat the last data set; their results are dropped).

    - `starts`: the solver's starting unknowns, shape `(rows, starts, parameters)` (padded with copies of the first
      start where data sets have fewer).
    - `data`: the `FitData` of every row stacked on a leading axis, each padded with zero-weight samples to the
      largest data set; `settings`: their `Settings`, stacked likewise.
    - `prepared`, `hosts`, `pick`: per data set, its `(FitData, Targets)`, its settings as host numbers, and the data
      set behind each row.
    """

    starts: np.ndarray
    data: FitData
    settings: Settings
    prepared: list[tuple[FitData, Targets]]
    hosts: list[Any]
    pick: list[int]


def batch_problem(sources: Sequence[Any], config: FitConfig | None = None, rows: int | None = None) -> BatchProblem:
    """The stacked problem of `fit_batch(sources, config)` (see `BatchProblem`), with `rows` rows (at least one per
    source; more rows repeat the last source, as a device mesh needs). The sources are checked as `fit` checks
    them. For benchmarks and for callers that drive `solve_batch` themselves."""
    if len(sources) == 0:
        raise ValueError("fit_batch: sources is empty")
    config = config or FitConfig()
    prepared = [fit_data(source, config) for source in sources]
    for _, targets in prepared:
        _validate_source(targets)
    phis = [_pitch_angle(config, targets) for _, targets in prepared]
    settings = [config.settings(phi) for phi in phis]
    starts = [_starts(config, d, t, phi) for (d, t), phi in zip(prepared, phis, strict=True)]
    n_starts = max(len(z) for z in starts)
    z0 = np.stack([np.concatenate([z, np.repeat(z[:1], n_starts - len(z), axis=0)]) for z in starts])
    n_beta = max(int(d.beta.shape[0]) for d, _ in prepared)
    n_j = max(int(d.j.shape[0]) for d, _ in prepared)
    padded = [d.pad(n_beta, n_j) for d, _ in prepared]
    hosts = [_host(s) for s in settings]
    rows = max(len(sources), rows or 0)
    # Padding rows repeat the last problem (their results are dropped).
    pick = [min(i, len(sources) - 1) for i in range(rows)]
    return BatchProblem(
        z0[pick], _stack([padded[i] for i in pick]), _stack([settings[i] for i in pick]), prepared, hosts, pick
    )


def _batch_runner(batch: FitData, batch_settings: Settings, mesh: Mesh | None):
    """`(starts, penalty) -> solve_batch(...)` as host arrays: on the default device, or split over `mesh`."""
    if mesh is None:
        return lambda z, penalty: solve_batch(z, batch, batch_settings, np.asarray(penalty))
    # Each process solves its own block of the problems on its own devices, so that the solver's loop (whose
    # stopping test looks at every problem of the batch) never waits on another process; the blocks meet once per
    # call, when the results are gathered.
    where = block(int(np.shape(jax.tree.leaves(batch)[0])[0]), check_mesh(mesh, "fit_batch"))
    mine = slice(where.start, where.stop)
    local = where.mesh
    batch, batch_settings = put_rows(jax.tree.map(lambda x: np.asarray(x)[mine], (batch, batch_settings)), local)

    def run(z, penalty):
        out = solve_batch(
            put_rows(np.asarray(z)[mine], local),
            batch,
            batch_settings,
            replicate(np.asarray(penalty), local),
        )
        return gather_rows(tuple(gather(x) for x in out), where)

    return run


@dataclasses.dataclass(frozen=True)
class BootstrapResult(JsonCodec):
    """Parameter uncertainty by the bootstrap.

    - `fit`: the fit to the full data; `resamples`: how many resampled fits were run, `converged` how many
      converged; `samples`: the converged resamples' free parameters (arrays, radians for angles);
      `mean`, `std` (ddof 1), `percentiles` (2.5 and 97.5) of each.
    """

    fit: FitResult
    resamples: int
    converged: int
    samples: dict[str, np.ndarray]
    mean: dict[str, float]
    std: dict[str, float]
    percentiles: dict[str, tuple[float, float]]


def bootstrap(
    source: Any,
    resamples: int = 100,
    config: FitConfig | None = None,
    seed: int = 0,
    mesh: Mesh | None = None,
    **overrides: Any,
) -> BootstrapResult:
    """`resamples` fits, solved in one vmapped call, each to the data with its C_T/C_Q samples drawn with
    replacement (as multinomial weights, so that shapes stay fixed), from the full fit's optimum and at its final
    penalty weight. A second call with the same shapes reuses the compiled solver. With a device `mesh` the
    resamples are split over its devices (the same results)."""
    if isinstance(resamples, bool) or not isinstance(resamples, int) or not 2 <= resamples <= 100_000:
        raise ValueError(f"bootstrap: resamples must be a whole number from 2 to 100000, got {resamples!r}")
    config = dataclasses.replace(config or FitConfig(), **overrides)
    full = fit(source, config)
    data, _ = fit_data(source, config)
    phi = full.params["pitch_angle"]
    p = config.parametrisation
    rng = np.random.default_rng(seed)
    n = int(data.beta.size)
    counts = rng.multinomial(n, np.full(n, 1.0 / n), size=resamples).astype(float)
    unknowns = p.unknowns(full.params, config.fixed, config.constrained)
    z_full = np.asarray([unknowns[k] for k in config.free])
    rows = resamples if mesh is None else pad_rows(resamples, mesh)
    weights = np.concatenate([counts, np.repeat(counts[-1:], rows - resamples, axis=0)])
    # The resamples differ in their weights only: the other fields are broadcast views, built on the host.
    host = jax.tree.map(np.asarray, data)
    batch = jax.tree.map(lambda x: np.broadcast_to(x, (rows, *x.shape)), host)
    batch = eqx.tree_at(lambda d: (d.w_t, d.w_q), batch, (host.w_t * weights, host.w_q * weights))
    settings = config.settings(phi)
    run = _batch_runner(batch, _stack([settings] * rows), mesh)
    z0 = np.broadcast_to(z_full, (rows, 1, z_full.size))
    z, _, ok, _ = run(z0, full.metrics.penalty_weight)
    z = np.asarray(z)[:resamples, 0, :]
    ok = np.asarray(ok)[:resamples, 0]
    host = _host(settings)
    fitted = [p.canonical(_params(host, row)) for row in z[ok]]
    arrays = {k: np.array([r[k] for r in fitted]) for k in config.free}
    return BootstrapResult(
        fit=full,
        resamples=resamples,
        converged=int(ok.sum()),
        samples=arrays,
        mean={k: float(v.mean()) for k, v in arrays.items()},
        std={k: float(v.std(ddof=1)) for k, v in arrays.items()},
        percentiles={k: (float(np.percentile(v, 2.5)), float(np.percentile(v, 97.5))) for k, v in arrays.items()},
    )
