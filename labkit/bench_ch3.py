"""Bench items of thesis Ch. 3 (see labkit.bench)."""
from .bench import bench_item  # noqa: F401
