"""Phase portraits (:func:`plot_phase`): the sets, ``{W <= l}``, trajectories and a witness
on two chosen states (:func:`parse_axes`), sliced through the others."""

from .axes import FORMATS, check_output, parse_axes
from .phase import caption, phase_figure, plot_phase

__all__ = ["FORMATS", "caption", "check_output", "parse_axes", "phase_figure", "plot_phase"]
