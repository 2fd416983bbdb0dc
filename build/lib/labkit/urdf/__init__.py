"""The built-in robots as URDF files: package data (``labkit.urdf``), written by ``python -m labkit.model.urdfgen``."""
