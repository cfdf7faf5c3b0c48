"""The one closed loop and how it runs: :mod:`~usvjax.simulation.closed_loop` (plant (7),
law, elements), :mod:`~usvjax.simulation.integrator` (RK4), :mod:`~usvjax.simulation.modes`
(continuous and sampled), :mod:`~usvjax.simulation.rollout` (the scan),
:mod:`~usvjax.simulation.metrics` (MIAC (48)), :mod:`~usvjax.simulation.stability` (the
step-size check), :mod:`~usvjax.simulation.batching` (vmap and sharding) and
:mod:`~usvjax.simulation.simulate` (the validated single run, ``usvjax.simulate``)."""
