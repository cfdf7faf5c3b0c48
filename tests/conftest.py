import os
import sys

# the independent NumPy loop lives in benchmarks/ (it is also the benchmark's baseline)
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
