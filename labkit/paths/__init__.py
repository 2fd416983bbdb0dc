"""The public API of Cartesian paths x(s) (:mod:`~labkit.paths.geometry`), the Ch. 3 timing laws
(3.30)-(3.33) (:mod:`~labkit.paths.timing`) and the TOML task file (:mod:`~labkit.paths.taskfile`)."""
from labkit.paths.geometry import Arc, CartesianPath, Circle, Ellipse, Line, Spline, from_spec, thesis_line
from labkit.paths.taskfile import dump_task_file, load_task_file
from labkit.paths.timing import TimingLaw, bang_bang, desired, trapezoid

__all__ = [
    "CartesianPath", "Line", "Arc", "Circle", "Ellipse", "Spline", "from_spec", "load_task_file",
    "dump_task_file", "TimingLaw", "trapezoid", "bang_bang", "desired", "thesis_line",
]
