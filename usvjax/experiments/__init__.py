"""What a command runs: :mod:`~usvjax.experiments.reproduce` (the paper's comparison),
:mod:`~usvjax.experiments.scenario_run` (a scenario file), the sweeps
(:mod:`~usvjax.experiments.sweep`, its store, records, summary and plots;
:mod:`~usvjax.experiments.variation`; :mod:`~usvjax.experiments.path_sweep`), result
files (:mod:`~usvjax.experiments.runfiles`), figures (:mod:`~usvjax.experiments.plots`)
and the thread pool of independent runs (:mod:`~usvjax.experiments.concurrent`)."""
