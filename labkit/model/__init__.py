"""The robots as models: :mod:`~labkit.model.robot` (``load(name)``: a Pinocchio :class:`Robot`),
:mod:`~labkit.model.urdfgen` (the URDFs from the thesis' DH tables), :mod:`~labkit.model.robotfile`
(your own arm), :mod:`~labkit.model.data` (the URDFs as package data)."""
