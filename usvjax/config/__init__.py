"""Scenario files and gain files, parsed and validated once at the edge:
:mod:`~usvjax.config.scenario` (the TOML, one table per module:
:mod:`~usvjax.config.trajectory`, :mod:`~usvjax.config.actuators`,
:mod:`~usvjax.config.sensors`, :mod:`~usvjax.config.environment` (the current, the sea,
the wind), :mod:`~usvjax.config.guidance`; registered elements' tables by their own
kinds, :mod:`usvjax.elements`) and :mod:`~usvjax.config.gains`."""
