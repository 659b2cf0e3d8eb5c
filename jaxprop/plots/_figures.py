"""The seed paper's figures (Figs. 2-6) for any data set and fit, and the plots of a fit.

matplotlib is imported only when a figure is drawn (importing jaxprop stays free of it), with the non-interactive
Agg backend unless one is already selected. Every function returns the path of the file it wrote.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .._core import TORQUE_ARM, advance_ratio_from_angle, atomic_write
from ..analysis import efficiency_from_angle, ideal_efficiency, open_water
from ..data import DataSet
from ..models import CoefficientModel, HModel, LModel, lift_drag_coefficients, monotonicity_criterion
from ..propeller import Propeller

__all__ = [
    "STYLE",
    "convergence_figure",
    "data_figure",
    "figure_2",
    "figure_3",
    "figure_4",
    "figure_5",
    "figure_6",
    "fit_figure",
    "four_quadrant_figure",
    "manoeuvre_figure",
    "paper_figures",
]

#: One style for every figure: line styles of the paper's Fig. 3 (O dotted, H dashed, L solid).
STYLE = {
    "O": {"linestyle": ":", "color": "tab:blue", "linewidth": 1.8},
    "H": {"linestyle": "--", "color": "tab:orange", "linewidth": 1.6},
    "L": {"linestyle": "-", "color": "tab:green", "linewidth": 1.8},
    "L (paper)": {"linestyle": "-.", "color": "tab:gray", "linewidth": 1.2},
    "harmonic": {"linestyle": "-", "color": "tab:purple", "linewidth": 1.6},
    "K4": {"linestyle": "-", "color": "tab:purple", "linewidth": 1.6},
    "1Q": {"linestyle": "-", "color": "tab:red", "linewidth": 1.0},
}
_DPI = 110


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "legend.fontsize": 8})
    return plt


def save_figure(fig, path: Path) -> Path:
    """Save through `atomic_write` (exclusive, unpredictable temporary name; renamed over `path`): no half-written
    figure on error, and a symlink planted beside the target is never followed."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    try:
        return atomic_write(path, lambda f: fig.savefig(f, format=fmt, dpi=_DPI, bbox_inches="tight"))
    finally:
        fig.clf()
        _plt().close(fig)


def _style(label: str) -> dict[str, Any]:
    return STYLE.get(label.split(" ")[0] if label not in STYLE else label, STYLE["L"])


def figure_2(
    models: dict[str, CoefficientModel],
    path: str | Path,
    diameter: float = 0.076,
    n_max: float = 50.0,
    rho: float = 1025.0,
) -> Path:
    """Fig. 2: thrust T(n) and torque Q(n) for v_a in {-2, -1.5, ..., 2} m/s, one column per model (darker: more
    negative v_a). Default: a MEDUSA-size thruster, D = 76 mm, |n| <= 50 rev/s (3000 rpm), sea water."""
    plt = _plt()
    fig, axes = plt.subplots(2, len(models), figsize=(3.3 * len(models), 5.2), sharex=True, squeeze=False)
    n = np.linspace(-n_max, n_max, 401)
    speeds = np.arange(-2.0, 2.01, 0.5)
    colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, speeds.size))
    for j, (label, model) in enumerate(models.items()):
        prop = Propeller(model, diameter, rho)
        for v_a, color in zip(speeds, colors, strict=True):
            t, q = (np.asarray(x) for x in prop.thrust_torque(n, v_a))
            axes[0, j].plot(n, t, color=color, linewidth=1.2, label=f"{v_a:+.1f}")
            axes[1, j].plot(n, q, color=color, linewidth=1.2)
        axes[0, j].set_title(label)
        axes[1, j].set_xlabel("n [rev/s]")
    axes[0, 0].set_ylabel("T [N]")
    axes[1, 0].set_ylabel("Q [N m]")
    axes[0, -1].legend(title="v_a [m/s]", loc="upper left", ncol=1, fontsize=7)
    fig.suptitle(f"Four-quadrant thrust and torque, D = {diameter * 1000:.0f} mm, |n| <= {n_max:g} rev/s")
    return save_figure(fig, Path(path))


def _two_panels(curves, x_label: str, y_labels: tuple[str, str], title: str, path: str | Path) -> Path:
    """Two stacked panels over an angle in degrees (-180..180), one line per model in the common style."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    for label, (angle, top, bottom) in curves.items():
        axes[0].plot(np.rad2deg(angle), top, label=label, **_style(label))
        axes[1].plot(np.rad2deg(angle), bottom, label=label, **_style(label))
    axes[0].set_ylabel(y_labels[0])
    axes[1].set_ylabel(y_labels[1])
    axes[1].set_xlabel(x_label)
    axes[1].set_xticks(np.arange(-180, 181, 45))
    axes[0].legend()
    fig.suptitle(title)
    return save_figure(fig, Path(path))


def figure_3(models: dict[str, CoefficientModel], path: str | Path) -> Path:
    """Fig. 3: C_T(beta) and C_Q(beta) over a full period (O dotted, H dashed, L solid)."""
    beta = np.linspace(-np.pi, np.pi, 1441)
    curves = {k: (beta, *(np.asarray(x) for x in m.coefficients(beta))) for k, m in models.items()}
    return _two_panels(
        curves, "advance angle beta [deg]", ("C_T [-]", "C_Q [-]"), "Four-quadrant thrust and torque coefficients", path
    )


def figure_4(models: dict[str, CoefficientModel], pitch_angle: float, path: str | Path) -> Path:
    """Fig. 4: lift and drag coefficients c_L(alpha), c_D(alpha) of each model at the pitch angle (radians)."""
    alpha = np.linspace(-np.pi, np.pi, 1441)
    curves = {
        k: (alpha, *(np.asarray(x) for x in lift_drag_coefficients(m, alpha, pitch_angle))) for k, m in models.items()
    }
    return _two_panels(
        curves,
        "angle of attack alpha = phi - beta [deg]",
        ("c_L [-]", "c_D [-]"),
        f"Lift and drag frame, phi = {np.rad2deg(pitch_angle):.2f} deg",
        path,
    )


def figure_5(models: dict[str, CoefficientModel], path: str | Path) -> Path:
    """Fig. 5: four-quadrant efficiency eta over J for both branches of the double cover (n > 0: beta in
    (-90, 90) deg; n < 0: beta + 180 deg), with the usual first-quadrant region (J >= 0, 0 <= eta <= 1) shaded."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(models), figsize=(3.3 * len(models), 3.4), sharey=True, squeeze=False)
    beta = np.linspace(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3, 2001)
    J = np.asarray(advance_ratio_from_angle(beta))
    for ax, (label, model) in zip(axes[0], models.items(), strict=True):
        for shift, name, ls in ((0.0, "n > 0 branch", "-"), (np.pi, "n < 0 branch", "--")):
            eta = np.asarray(efficiency_from_angle(model, beta + shift))
            eta = np.where(np.abs(eta) > 5, np.nan, eta)  # the pole where Q omega = 0: break the line
            ax.plot(J, eta, linestyle=ls, label=name)
        ax.fill_between([0.0, 2.0], 0.0, 1.0, color="gold", alpha=0.25, label="usual region")
        ax.set_xlim(-2, 2)
        ax.set_ylim(-2, 3)
        ax.set_title(label)
        ax.set_xlabel("J = v_a / (n D) [-]")
    axes[0, 0].set_ylabel("eta = T v_a / (Q omega) [-]")
    axes[0, 0].legend(loc="upper left")
    fig.suptitle("Four-quadrant efficiency, both branches of the double cover")
    return save_figure(fig, Path(path))


def figure_6(models: dict[str, CoefficientModel], path: str | Path) -> Path:
    """Fig. 6: open-water efficiency eta_0 against the thrust loading K_T / J^2, with the ideal efficiency of
    momentum theory (van Lammeren et al. 1969; Oosterveld 1970, Fig. 31)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    J = np.linspace(0.02, 2.0, 2000)
    for label, model in models.items():
        k_t, _, eta = (np.asarray(x) for x in open_water(model, J))
        ok = (k_t > 0) & (eta > 0) & (eta < 1.2)
        ax.plot((k_t / J**2)[ok], eta[ok], label=label, **_style(label))
    loading = np.logspace(-2, 2, 400)
    ideal = np.asarray(ideal_efficiency(8.0 / np.pi * loading))  # c_T^M = (8/pi) K_T / J^2
    ax.plot(loading, ideal, color="black", linewidth=1.0, label="ideal (momentum theory)")
    ax.set_xscale("log")
    ax.set_xlim(1e-2, 1e2)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("K_T / J^2 = (pi/8) c_T^M [-]")
    ax.set_ylabel("eta_0 [-]")
    ax.legend()
    fig.suptitle("Open-water efficiency against thrust loading")
    return save_figure(fig, Path(path))


def paper_figures(
    data_model: CoefficientModel,
    pitch_angle: float,
    out_dir: str | Path,
    fit_model: CoefficientModel | None = None,
    fmt: str = "png",
    diameter: float = 0.076,
    n_max: float = 50.0,
    include_paper: bool = True,
) -> list[Path]:
    """Figs. 2-6 for a data set (the O-model), Healey's approximation of it (H) and an L-model fit (and the paper's
    published L-model); returns the files written, `fig2.<fmt>` ... `fig6.<fmt>`."""
    if fmt not in ("png", "svg", "pdf"):
        raise ValueError(f"format must be png, svg or pdf, got {fmt!r}")
    out = Path(out_dir)
    models: dict[str, CoefficientModel] = {"O": data_model, "H": HModel.from_model(data_model, pitch_angle)}
    if fit_model is not None:
        models["L"] = fit_model
    all_models = dict(models)
    if include_paper:
        all_models["L (paper)"] = LModel.paper()
    return [
        figure_2(models, out / f"fig2.{fmt}", diameter=diameter, n_max=n_max),
        figure_3(all_models, out / f"fig3.{fmt}"),
        figure_4(all_models, pitch_angle, out / f"fig4.{fmt}"),
        figure_5(models, out / f"fig5.{fmt}"),
        figure_6(all_models, out / f"fig6.{fmt}"),
    ]


def model_figures(
    models: dict[str, CoefficientModel],
    out_dir: str | Path,
    fmt: str = "png",
    diameter: float = 0.076,
    n_max: float = 50.0,
) -> list[Path]:
    """Figs. 2-6 of the given models alone (no data set): `fig2.<fmt>` ... `fig6.<fmt>` in `out_dir`; Fig. 4 (lift
    and drag at the pitch angle) only if the first model has a pitch angle (radians). `diameter` in m, `n_max` in
    rev/s (Fig. 2)."""
    if fmt not in ("png", "svg", "pdf"):
        raise ValueError(f"format must be png, svg or pdf, got {fmt!r}")
    out = Path(out_dir)
    files = [
        figure_2(models, out / f"fig2.{fmt}", diameter=diameter, n_max=n_max),
        figure_3(models, out / f"fig3.{fmt}"),
    ]
    pitch_angle = _pitch_angle(next(iter(models.values())))
    if pitch_angle is not None:
        files.append(figure_4(models, pitch_angle, out / f"fig4.{fmt}"))
    return [*files, figure_5(models, out / f"fig5.{fmt}"), figure_6(models, out / f"fig6.{fmt}")]


def _pitch_angle(model: CoefficientModel) -> float | None:
    """The pitch angle (radians) of a model (or of the model a wrapper scales), None if it has none."""
    phi = model.design_pitch_angle()
    return None if phi is None else float(phi)


def _fitted(result: Any) -> tuple[CoefficientModel, CoefficientModel, str]:
    """(model, corrected model, title) of a `FitResult`, or of a bare model given in its place."""
    if isinstance(result, CoefficientModel):
        return result, result, f"{type(result).__name__} against the data"
    title = f"{result.config.model}-model fit to {result.source.text}"
    return result.model, result.corrected_model, title


def fit_figure(result, data, path: str | Path) -> Path:
    """A fit (a `FitResult`, or a model given in its place): data against model over the window, the residuals,
    and the constraint margins over beta (monotonicity criterion g(beta) and drag coefficient c_D(beta), both >= 0
    for a valid fit)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.0))
    beta = np.asarray(data.beta)
    model, _, title = _fitted(result)
    c_t, c_q = (np.asarray(x) for x in model.coefficients(beta))
    order = np.argsort(beta)
    deg = np.rad2deg(beta)[order]
    w_t, w_q = np.asarray(data.w_t)[order] > 0, np.asarray(data.w_q)[order] > 0
    ax = axes[0, 0]
    ax.plot(deg[w_t], np.asarray(data.c_t)[order][w_t], "o", markersize=3, color="tab:blue", label="data C_T")
    ax.plot(deg, c_t[order], color="tab:blue", label="model C_T")
    ax2 = ax.twinx()
    ax2.plot(deg[w_q], np.asarray(data.c_q)[order][w_q], "s", markersize=3, color="tab:red", label="data C_Q")
    ax2.plot(deg, c_q[order], color="tab:red", label="model C_Q")
    ax.set_xlabel("beta [deg]")
    ax.set_ylabel("C_T [-]", color="tab:blue")
    ax2.set_ylabel("C_Q [-]", color="tab:red")
    ax.set_title("data and model over the fit window")
    ax = axes[0, 1]
    ax.plot(deg[w_t], (c_t[order] - np.asarray(data.c_t)[order])[w_t], color="tab:blue", label="C_T")
    ax.plot(
        deg[w_q], (c_q[order] - np.asarray(data.c_q)[order])[w_q] * TORQUE_ARM, color="tab:red", label="(2/0.7) C_Q"
    )
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_xlabel("beta [deg]")
    ax.set_ylabel("model - data [-]")
    ax.set_title("residuals")
    ax.legend()
    full = np.linspace(-np.pi, np.pi, 1441)
    g = np.asarray(monotonicity_criterion(model, full, 0))
    c_d = np.asarray(model.drag_coefficient(full))
    ax = axes[1, 0]
    ax.plot(np.rad2deg(full), g, color="tab:green")
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_xlabel("beta [deg]")
    ax.set_ylabel("g = 2 C_T cos b - C_T' sin b")
    ax.set_title(f"monotone thrust: min g = {g.min():.3g}")
    ax = axes[1, 1]
    ax.plot(np.rad2deg(full), c_d, color="tab:purple")
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_xlabel("beta [deg]")
    ax.set_ylabel("c_D [-]")
    ax.set_title(f"passivity: min c_D = {c_d.min():.3g}")
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, Path(path))


def data_figure(result, data_set: DataSet, path: str | Path) -> Path:
    """A fit (a `FitResult`, or a model given in its place) drawn in the data's own terms, data points against the
    fitted model (`DataSet.in_own_terms`): an open-water table as K_T, 10 K_Q and eta_0 against J; thruster
    measurements as thrust T (N) and torque Q (N m) against shaft speed n (rev/s), one curve per advance speed."""
    plt = _plt()
    _, model, title = _fitted(result)
    view = data_set.in_own_terms(model)
    if view is None:
        raise ValueError(f"data_figure: a {type(data_set).__name__} has no view of its own (its fit figure shows it)")
    fig, axes = plt.subplots(1, len(view.panels), figsize=(6.4 if len(view.panels) == 1 else 9.0, 4.4), squeeze=False)
    for ax, panel in zip(axes[0], view.panels, strict=True):
        for series in panel.series:
            style = {"marker": "o", "markersize": 3, "linestyle": "none"} if series.measured else {}
            ax.plot(series.x, series.y, color=series.color, label=series.label or None, **style)
        ax.set_xlabel(panel.xlabel)
        ax.set_ylabel(panel.ylabel)
        if panel.y_bottom is not None:
            ax.set_ylim(bottom=panel.y_bottom)
        ax.legend(ncol=2 if len(view.panels) == 1 else 1)
    if view.subtitle:
        fig.suptitle(view.subtitle)
    fig.axes[0].set_title(title)
    fig.tight_layout()
    return save_figure(fig, Path(path))


def four_quadrant_figure(models: dict[str, CoefficientModel], path: str | Path, title: str = "") -> Path:
    """C_T and C_Q of several models over the whole circle (beta from -180 to 180 deg), with the bollard points
    (beta = 0 ahead, 180 deg astern) of each model marked; the first model is the reference (e.g. the data's O-model),
    drawn dotted."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(8.0, 6.4), sharex=True)
    beta = np.linspace(-np.pi, np.pi, 1441)
    bollard = np.array([0.0, np.pi])
    for label, model in models.items():
        style = _style(label)
        curves = [np.asarray(x) for x in model.coefficients(beta)]
        points = [np.asarray(x) for x in model.coefficients(bollard)]
        for ax, curve, point in zip(axes, curves, points, strict=True):
            ax.plot(np.rad2deg(beta), curve, label=label, **style)
            ax.plot([0.0, 180.0], point, "o", color=style["color"], markersize=5)
            ax.plot([-180.0], point[1:], "o", color=style["color"], markersize=5)
    for ax, name in zip(axes, ("C_T", "C_Q"), strict=True):
        ax.axhline(0, color="black", linewidth=0.6)
        for q in (-90, 0, 90):
            ax.axvline(q, color="gray", linewidth=0.5, linestyle=":")
        ax.set_ylabel(f"{name} [-]")
    axes[0].legend()
    axes[1].set_xlabel("beta [deg] (bollard ahead at 0, astern at +-180: dots)")
    axes[0].set_title(title or "the whole circle")
    fig.tight_layout()
    return save_figure(fig, Path(path))


def manoeuvre_figure(trajectories: dict[str, Any], path: str | Path, title: str = "") -> Path:
    """Trajectories of a manoeuvre (`jaxprop.sim.Trajectory`, one per label): position (the path in the
    horizontal plane for a planar vehicle), speed, shaft speeds and motor voltages against time."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.4))
    for label, tr in trajectories.items():
        style = _style(label)
        t = np.asarray(tr.time)
        pose = np.asarray(tr.pose)
        if pose.shape[1] == 1:
            axes[0, 0].plot(t, pose[:, 0], label=label, **style)
            axes[0, 0].set(xlabel="t (s)", ylabel="x (m)")
        else:
            # North (x) up, east (y) to the right: the usual chart view.
            axes[0, 0].plot(pose[:, 1], pose[:, 0], label=label, **style)
            axes[0, 0].set(xlabel="y east (m)", ylabel="x north (m)", aspect="equal")
        axes[0, 1].plot(t, np.asarray(tr.velocity)[:, 0], label=label, **style)
        n = np.asarray(tr.shaft_speed)
        v = np.asarray(tr.voltage)
        for i in range(n.shape[1]):
            extra = {} if i == 0 else {"alpha": 0.6, "linewidth": 0.9}
            axes[1, 0].plot(t, n[:, i], **{**style, **extra}, label=label if i == 0 else None)
            axes[1, 1].step(t[:-1], v[:, i], where="post", **{**style, **extra}, label=label if i == 0 else None)
    axes[0, 1].set(xlabel="t (s)", ylabel="surge speed u (m/s)")
    axes[1, 0].set(xlabel="t (s)", ylabel="shaft speed n (rev/s)")
    axes[1, 1].set(xlabel="t (s)", ylabel="motor voltage (V)")
    for ax in axes[1]:
        ax.axhline(0.0, color="k", linewidth=0.6)
    axes[0, 0].legend()
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, Path(path))


def convergence_figure(histories: dict[str, list[float]], path: str | Path, title: str = "") -> Path:
    """Gradient norm (infinity norm) against iteration, one line per label (for example "L newton-tr")."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for label, norms in histories.items():
        style = dict(_style(label))
        if "lbfgs" in label:  # the model's colour, thin and faded, so that each model's two methods pair up
            style.update(linewidth=0.8, alpha=0.6)
        ax.semilogy(np.arange(len(norms)), norms, label=label, **style)
    ax.set(xlabel="iteration", ylabel="|grad|_inf of the objective", xscale="symlog")
    ax.legend(ncol=2)
    fig.suptitle(title)
    return save_figure(fig, Path(path))
