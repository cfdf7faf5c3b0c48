"""Vessel types (:class:`~usvjax.vessels.base.Vessel`): CyberShip II's 3-DOF form
(:mod:`~usvjax.vessels.hull`, :class:`~usvjax.vessels.hull.VesselParams`, presets
``cybership2``, ``paper_table1`` and ``otter`` (:mod:`~usvjax.vessels.otter`)), the Otter
with cross-flow drag (:mod:`~usvjax.vessels.otter_hull`), the water-jet map (11)
(:mod:`~usvjax.vessels.waterjet`) and the linearisation (13)-(19)
(:mod:`~usvjax.vessels.linear_model`)."""

from usvjax.vessels.base import Vessel

__all__ = ["Vessel"]
