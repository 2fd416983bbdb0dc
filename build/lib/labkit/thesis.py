"""The thesis' numbers in one place: every parameter set and every printed result that labkit's
tasks, scenarios, bench and tests use, each with the table, figure or equation it comes from
(K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sapienza 2018).

Nothing here is computed: these are the values as printed (units converted to SI only where
the thesis prints another unit, and said so). Where labkit's reading of a value differs from the
thesis' units (PGV's δ per sample of Δs), the conversion lives with the code that reads it.
"""
from __future__ import annotations

# -- Chapter 2: time-optimal motion along a Cartesian path -----------------------------------------

# -- Chapter 3: stable torque optimization ----------------------------------------------------------
