"""labkit: optimal redundancy control of robot manipulators (after Al Khudir, 2018)."""

__version__ = "0.1.0"
