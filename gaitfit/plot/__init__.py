"""Figures: the walker, the fit, the residuals, the motion and form scales (matplotlib)."""

from .figures import SKELETON as SKELETON
from .figures import animate_fit as animate_fit
from .figures import plot_center_of_moment as plot_center_of_moment
from .figures import plot_excursion_ellipses as plot_excursion_ellipses
from .figures import plot_fit as plot_fit
from .figures import plot_patterns as plot_patterns
from .figures import plot_residuals as plot_residuals
from .figures import plot_scales as plot_scales
from .figures import plot_shoulder_hip_movement as plot_shoulder_hip_movement
from .figures import plot_trajectory as plot_trajectory
from .figures import result_figure as result_figure
from .figures import save_result_plot as save_result_plot
from .figures import side_view as side_view
