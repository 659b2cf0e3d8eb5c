"""The figure of a fit with a prior: data, prior mean, posterior mean with 1- and 2-sigma bands over the circle."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._figures import _plt, save_figure

__all__ = ["posterior_figure"]


def posterior_figure(pf, data, path: str | Path) -> Path:
    """C_T and C_Q over beta = -180..180 deg for a `PosteriorFit` `pf` and its `FitData` `data`: the data points,
    the prior mean, the posterior mean with its 1- and 2-sigma bands, bollard ahead and astern marked."""
    plt = _plt()
    beta = np.linspace(-np.pi, np.pi, 721)
    deg = np.rad2deg(beta)
    post = [np.asarray(v) for v in pf.posterior.bands(beta)]
    prior = [np.asarray(v) for v in pf.prior.bands(beta)]
    used = (np.asarray(data.w_t) > 0) | (np.asarray(data.w_q) > 0)
    d_beta = np.rad2deg(np.angle(np.exp(1j * np.asarray(data.beta)[used])))
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 7.0), sharex=True)
    for ax, (m, s), (pm, _), values, label in (
        (axes[0], post[:2], prior[:2], np.asarray(data.c_t)[used], "C_T"),
        (axes[1], post[2:], prior[2:], np.asarray(data.c_q)[used], "C_Q"),
    ):
        ax.fill_between(deg, m - 2 * s, m + 2 * s, color="tab:blue", alpha=0.15, label="posterior 2 sigma")
        ax.fill_between(deg, m - s, m + s, color="tab:blue", alpha=0.3, label="posterior 1 sigma")
        ax.plot(deg, m, color="tab:blue", label="posterior mean")
        ax.plot(deg, pm, color="tab:gray", linestyle="--", label="prior mean")
        ax.plot(d_beta, values, "o", markersize=3, color="black", label="data")
        for b in (0.0, 180.0, -180.0):
            ax.axvline(b, color="tab:red", linewidth=0.8, alpha=0.6)
        ax.set_ylabel(f"{label} [-]")
        ax.legend(loc="best")
    axes[0].set_title(f"{pf.prior.label}; bollard ahead (0 deg) and astern (180 deg) marked")
    axes[1].set_xlabel("beta [deg]")
    fig.tight_layout()
    return save_figure(fig, Path(path))
