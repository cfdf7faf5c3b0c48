"""Vessel types (:class:`~usvjax.vessels.base.Vessel`): CyberShip II's form
(:class:`usvjax.vessel.VesselParams`, presets ``cybership2``, ``paper_table1``,
``otter``) and the Otter with cross-flow drag (:mod:`usvjax.vessels.otter_hull`)."""

from usvjax.vessels.base import Vessel

__all__ = ["Vessel"]
