"""The public API of paths x(s) (:mod:`~labkit.paths.geometry`), timing laws (3.30)-(3.33) and the task file."""
from labkit.paths.geometry import Arc, CartesianPath, Circle, Ellipse, Line, Spline, from_spec, thesis_line
from labkit.paths.taskfile import dump_task_file, load_task_file
from labkit.paths.timing import TimingLaw, bang_bang, desired, trapezoid

__all__ = [
    "CartesianPath", "Line", "Arc", "Circle", "Ellipse", "Spline", "from_spec", "load_task_file",
    "dump_task_file", "TimingLaw", "trapezoid", "bang_bang", "desired", "thesis_line",
]
