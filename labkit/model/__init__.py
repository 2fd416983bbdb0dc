"""The robots as models: :mod:`~labkit.model.robot` (``load(name)`` → a :class:`Robot` from its URDF
through Pinocchio, frozen joints locked: fk, J, J̇q̇, M, S, g and the limits), :mod:`~labkit.model.urdfgen`
(the URDFs generated from the thesis' DH tables and public inertial data),
:mod:`~labkit.model.robotfile` (a TOML robot file for your own arm) and :mod:`~labkit.model.data`
(where the URDFs live as package data)."""
