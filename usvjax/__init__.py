"""usvjax: a differentiable JAX simulator and gain tuner for unmanned surface vessels.

The system is the CyberShip II model ship with the controllers, disturbances and
trajectories of "Adaptive Sliding Mode Control Design for Nonlinear Unmanned Surface
Vessel Using RBFNN and Disturbance-Observer"; docs/design.md resolves the paper's garbled
parts. usvjax never flips ``jax_enable_x64``: enable it yourself for float64 (the CLI does).
"""

from usvjax._version import __version__ as __version__
from usvjax.backend import PLAIN, StepContext, jit
from usvjax.backend.cache import enable_compilation_cache
from usvjax.backend.heap import settle_heap
from usvjax.config.scenario import load_scenario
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
from usvjax.elements.disturbances import environmental_force, modelling_uncertainty
from usvjax.elements.plant import DisturbanceParams, disturbance
from usvjax.elements.sea_variation import SeaVariation
from usvjax.experiments.scenario_run import run_scenario
from usvjax.experiments.sweep import SweepConfig, run_sweep, sensitivity
from usvjax.experiments.variation import VariationSpec, sample
from usvjax.guidance.laws import register_guidance_law
from usvjax.guidance.path_following import GuidanceSpec, follow_path, path_of
from usvjax.guidance.trajectories import (
    SET1,
    SET2,
    TRAJECTORIES,
    Reference,
    Trajectory,
    get_trajectory,
    register_trajectory,
)
from usvjax.guidance.waypoints import waypoint_trajectory
from usvjax.simulation.batching import batch_rollouts
from usvjax.simulation.closed_loop import History, LoopState, StepOutput
from usvjax.simulation.metrics import AXES, Metrics, miac
from usvjax.simulation.modes import Continuous, Sampled, check_grid
from usvjax.simulation.rollout import Rollout, make_rollout
from usvjax.simulation.simulate import SimulationResult, initial_state, simulate
from usvjax.simulation.stability import StepSizeError, check_step_size, closed_loop_eigenvalues
from usvjax.vec3 import Vec3
from usvjax.vessels import otter as otter  # registers the "otter" vessel preset
from usvjax.vessels.hull import (
    PRESETS,
    VesselParams,
    cybership2,
    make_vessel,
    paper_table1,
    register_vessel,
    with_nonlinear_damping,
)
from usvjax.vessels.linear_model import LinearModel, linearise
from usvjax.vessels.matrices import earth_frame_matrices
from usvjax.vessels.waterjet import waterjet_allocation, waterjet_force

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
    "register_guidance_law",
    "load_scenario", "run_scenario", "enable_compilation_cache", "settle_heap",
]  # fmt: skip
