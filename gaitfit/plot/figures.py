"""Former single module of the plots, kept so that ``from gaitfit.plot.figures import
...`` still works; the plots live in :mod:`~gaitfit.plot.walker`, :mod:`~gaitfit.plot.fit`,
:mod:`~gaitfit.plot.thesis` and :mod:`~gaitfit.plot.scales`.  Import from
:mod:`gaitfit.plot` instead."""

from .common import SKELETON as SKELETON
from .fit import animate_fit as animate_fit
from .fit import plot_fit as plot_fit
from .fit import plot_residuals as plot_residuals
from .scales import plot_scales as plot_scales
from .scales import result_figure as result_figure
from .scales import save_result_plot as save_result_plot
from .thesis import plot_center_of_moment as plot_center_of_moment
from .thesis import plot_excursion_ellipses as plot_excursion_ellipses
from .thesis import plot_patterns as plot_patterns
from .thesis import plot_shoulder_hip_movement as plot_shoulder_hip_movement
from .walker import plot_trajectory as plot_trajectory
from .walker import side_view as side_view

__all__ = [
    "SKELETON",
    "side_view",
    "plot_trajectory",
    "plot_fit",
    "plot_residuals",
    "plot_excursion_ellipses",
    "plot_shoulder_hip_movement",
    "plot_center_of_moment",
    "plot_scales",
    "plot_patterns",
    "animate_fit",
    "result_figure",
    "save_result_plot",
]
