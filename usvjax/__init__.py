"""usvjax: a differentiable JAX simulator and gain tuner for unmanned surface vessels.

The system is the CyberShip II model ship with the controllers, disturbances and
trajectories of "Adaptive Sliding Mode Control Design for Nonlinear Unmanned Surface
Vessel Using RBFNN and Disturbance-Observer"; docs/design.md resolves the paper's garbled
parts. usvjax never flips ``jax_enable_x64``: enable it yourself for float64 (the CLI does).
"""

from usvjax import otter as otter  # registers the "otter" vessel preset
from usvjax._version import __version__ as __version__
from usvjax.backend import PLAIN, StepContext, jit
from usvjax.backend.cache import enable_compilation_cache
from usvjax.batching import batch_rollouts
from usvjax.closed_loop import History, LoopState, StepOutput
from usvjax.controllers import (
    ASMC,
    CONTROLLERS,
    DOB_SMC,
    LINEAR,
    PID,
    Controller,
    ControllerOutput,
    LinearGains,
    PIDGains,
    SMCGains,
    get_controller,
    linear_gains,
    pid_gains,
    register_controller,
    smc_gains,
)
from usvjax.disturbances import (
    DisturbanceParams,
    disturbance,
    environmental_force,
    modelling_uncertainty,
)
from usvjax.linear_model import LinearModel, linearise
from usvjax.metrics import AXES, Metrics, miac
from usvjax.modes import Continuous, Sampled, check_grid
from usvjax.path_following import GuidanceSpec, follow_path, path_of
from usvjax.rollout import Rollout, make_rollout
from usvjax.scenario import load_scenario
from usvjax.scenario_run import run_scenario
from usvjax.sea_variation import SeaVariation
from usvjax.simulation import SimulationResult, initial_state, simulate
from usvjax.stability import StepSizeError, check_step_size, closed_loop_eigenvalues
from usvjax.sweep import SweepConfig, run_sweep, sensitivity
from usvjax.trajectories import (
    SET1,
    SET2,
    TRAJECTORIES,
    Reference,
    Trajectory,
    get_trajectory,
    register_trajectory,
)
from usvjax.variation import VariationSpec, sample
from usvjax.vec3 import Vec3
from usvjax.vessel import (
    PRESETS,
    VesselParams,
    cybership2,
    earth_frame_matrices,
    make_vessel,
    paper_table1,
    register_vessel,
    with_nonlinear_damping,
)
from usvjax.waterjet import waterjet_allocation, waterjet_force
from usvjax.waypoints import waypoint_trajectory

__all__ = [
    "ASMC", "AXES", "CONTROLLERS", "DOB_SMC", "PID", "PRESETS", "SET1", "SET2", "TRAJECTORIES",
    "Controller", "ControllerOutput", "DisturbanceParams", "History", "LoopState", "Metrics",
    "PIDGains", "Reference", "SMCGains", "SimulationResult", "StepSizeError", "Trajectory",
    "VesselParams", "check_step_size", "closed_loop_eigenvalues", "cybership2", "disturbance",
    "earth_frame_matrices", "environmental_force", "get_controller", "get_trajectory",
    "initial_state", "make_rollout", "miac", "modelling_uncertainty", "paper_table1",
    "pid_gains", "simulate", "smc_gains", "make_vessel", "with_nonlinear_damping", "LINEAR",
    "LinearGains", "LinearModel", "linear_gains", "linearise", "waterjet_allocation",
    "waterjet_force", "SweepConfig", "run_sweep", "sensitivity", "VariationSpec", "sample",
    "SeaVariation",
    "Vec3", "batch_rollouts", "jit", "PLAIN", "StepContext", "StepOutput", "Continuous",
    "Sampled", "Rollout", "check_grid", "register_controller", "register_trajectory",
    "register_vessel", "waypoint_trajectory", "GuidanceSpec", "follow_path", "path_of",
    "load_scenario", "run_scenario", "enable_compilation_cache",
]  # fmt: skip
