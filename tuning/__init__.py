"""Gradient-based gain tuning for usvjax (issue 5).

Not implemented yet: this package will hold the differentiable MIAC loss, the optax
tuner and the gradient-free baselines. Importing it is harmless; it exports nothing.
"""

__all__: list[str] = []
