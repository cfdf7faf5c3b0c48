"""Tests and doctests compare numbers in float64 (the library never flips this flag)."""

import jax

jax.config.update("jax_enable_x64", True)
