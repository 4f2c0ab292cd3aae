"""Figures: the walker, the fit, the residuals, the motion and form scales (matplotlib)."""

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
    "animate_fit",
    "plot_fit",
    "plot_residuals",
    "plot_scales",
    "result_figure",
    "save_result_plot",
    "plot_center_of_moment",
    "plot_excursion_ellipses",
    "plot_patterns",
    "plot_shoulder_hip_movement",
    "plot_trajectory",
    "side_view",
]
