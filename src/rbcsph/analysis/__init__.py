"""Post-processing of the paper's two cases: measurements, comparisons with experiment, figures.

- :mod:`rbcsph.analysis.dam_break`: surge front and residual column of the 3-D dam break, the
  Martin & Moyce (1952) reference tables, the comparison metrics and the dam-break figures.
- :mod:`rbcsph.analysis.hydrostatic`: pressure errors of the still-water reservoir and the
  Fig. 10-like pressure figures.
- :mod:`rbcsph.analysis.probes`: when a probe is wet, its lowest reading and its noise about a moving
  average (the wall-pressure targets).
- :mod:`rbcsph.analysis.budget`: the figure of a recorded force budget (:mod:`rbcsph.diagnostics.budget_recorder`).

Pure NumPy/SciPy/matplotlib (object API, Agg): nothing here needs the solver.
"""

from rbcsph.analysis.dam_break import (
    column_height,
    compare_with_experiment,
    front_position,
    load_reference,
    make_animation,
    plot_front_height,
    plot_resolution_study,
    plot_side_views,
)
from rbcsph.analysis.hydrostatic import (
    hydrostatic_pressure,
    plot_pressure_fields,
    plot_pressure_vs_depth,
    pressure_errors,
)
from rbcsph.analysis.probes import moving_average, probe_statistics

__all__ = [
    "moving_average",
    "probe_statistics",
    "column_height",
    "compare_with_experiment",
    "front_position",
    "hydrostatic_pressure",
    "load_reference",
    "make_animation",
    "plot_front_height",
    "plot_pressure_fields",
    "plot_pressure_vs_depth",
    "plot_resolution_study",
    "plot_side_views",
    "pressure_errors",
]
