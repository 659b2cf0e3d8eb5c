"""Figures: the seed paper's figures, fits, data, four-quadrant comparisons and manoeuvres (matplotlib, Agg)."""

from ._figures import (
    STYLE,
    convergence_figure,
    data_figure,
    figure_2,
    figure_3,
    figure_4,
    figure_5,
    figure_6,
    fit_figure,
    four_quadrant_figure,
    manoeuvre_figure,
    model_figures,
    paper_figures,
    save_figure,
)
from ._prior import posterior_figure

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
    "model_figures",
    "paper_figures",
    "posterior_figure",
    "save_figure",
]
