"""Tests compare numbers in float64 (the library itself never flips this flag)."""

import os
import sys

import jax

jax.config.update("jax_enable_x64", True)
sys.path.insert(0, os.path.dirname(__file__))  # for numpy_reference
