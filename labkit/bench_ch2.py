"""Bench items of thesis Ch. 2 (see labkit.bench)."""
from .bench import bench_item  # noqa: F401
