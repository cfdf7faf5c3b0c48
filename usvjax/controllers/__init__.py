"""Controllers of section V as pure (init, law) pairs: C1 (reconstruction), C2, C3, C4."""

from usvjax.controllers.base import Controller, ControllerOutput, tracking_errors
from usvjax.controllers.linear import LINEAR, LinearGains, LinearState, linear_gains
from usvjax.controllers.pid import PID, PIDGains, PIDState, pid_gains
from usvjax.controllers.smc import ASMC, DOB_SMC, SMCGains, SMCState, saturation, smc_gains

#: Every controller the package implements, by the paper's label.
CONTROLLERS: dict[str, Controller] = {"C1": LINEAR, "C2": PID, "C3": DOB_SMC, "C4": ASMC}

#: The four controllers of the paper's Tables 2 and 3, in its order.
PAPER_CONTROLLERS = ("C1", "C2", "C3", "C4")


def get_controller(name: str | Controller) -> Controller:
    """Look up a controller by its label ("C2", "C3", "C4"), passing a Controller through."""
    if isinstance(name, Controller):
        return name
    key = str(name).upper()
    if key in CONTROLLERS:
        return CONTROLLERS[key]
    raise ValueError(f"unknown controller {name!r}; choose one of {sorted(CONTROLLERS)}")


__all__ = [
    "ASMC", "CONTROLLERS", "Controller", "ControllerOutput", "DOB_SMC", "PAPER_CONTROLLERS",
    "LINEAR", "LinearGains", "LinearState", "linear_gains",
    "PID", "PIDGains", "PIDState", "SMCGains", "SMCState", "get_controller", "pid_gains",
    "saturation", "smc_gains", "tracking_errors",
]  # fmt: skip
