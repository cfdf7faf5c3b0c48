"""Controllers by name: the paper's C1-C4, and any a package registers.

Add one with :func:`register_controller`, or from a separate package through the
``usvjax.controllers`` entry-point group (``examples/custom_controller``).
"""

from usvjax.controllers.base import Controller, ControllerOutput, tracking_errors
from usvjax.controllers.linear import LINEAR, LinearGains, LinearState, linear_gains
from usvjax.controllers.pid import PID, PIDGains, PIDState, pid_gains
from usvjax.controllers.smc import ASMC, DOB_SMC, SMCGains, SMCState, saturation, smc_gains
from usvjax.registry import Registry

#: Every registered controller, by name (entry points load on first use).
CONTROLLERS: Registry[Controller] = Registry("controller", "usvjax.controllers", Controller)


def register_controller(controller: Controller, *, replace: bool = False) -> Controller:
    """Make ``controller`` available by its name to every tool (CLI, tables, tuning).

    Args:
        controller: the :class:`Controller`.
        replace: allow replacing a controller of the same name.

    Returns:
        ``controller``.
    """
    return CONTROLLERS.register(controller.name, controller, replace=replace)


def get_controller(name: str | Controller) -> Controller:
    """The registered controller named ``name`` (case-insensitive); a Controller passes.

    Args:
        name: a registered name or a :class:`Controller`.

    Raises:
        ValueError: an unknown name, with the registered ones.
    """
    return CONTROLLERS.lookup(name)


def controller_color(name: str) -> str | None:
    """The figure colour a controller declares (None: matplotlib's next)."""
    controller = CONTROLLERS.get(name)
    return None if controller is None else controller.color


def paper_controllers() -> tuple[str, ...]:
    """The names of the registered controllers with a row in the paper's tables, in order."""
    rows = sorted((c.paper_row, name) for name, c in CONTROLLERS.items() if c.paper_row)
    return tuple(name for _, name in rows)


for _c in (LINEAR, PID, DOB_SMC, ASMC):
    register_controller(_c)
del _c

__all__ = [
    "ASMC", "CONTROLLERS", "Controller", "controller_color", "ControllerOutput", "DOB_SMC",
    "LINEAR", "LinearGains", "LinearState", "PID", "PIDGains", "PIDState", "SMCGains",
    "SMCState", "get_controller", "linear_gains", "paper_controllers", "pid_gains",
    "register_controller", "saturation", "smc_gains", "tracking_errors",
]  # fmt: skip
