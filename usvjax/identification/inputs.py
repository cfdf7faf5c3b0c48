"""Input models: what a log's actuator columns do to the hull, ``tau = f(inputs)``.

``tau``: the inputs are the body-frame force and moment themselves (a vessel whose
thrusters log what they deliver). ``propeller_rudder``: shaft speed n [rps] and rudder
angle delta [rad] of a vessel that models its own propeller and rudder (the MMG family,
:mod:`usvjax.vessels.mmg`; ``force`` is None: the vessel turns them into forces).
``otter_propellers``: the Otter's two fixed propellers at shaft speeds n1 (port), n2
(starboard) [rad/s], PythonVehicleSimulator's thrust curve
(:func:`~usvjax.vessels.otter_hull.propeller_force`): surge and yaw only, no sway force;
its coefficients ``k_pos``, ``k_neg`` [N s^2] (ahead, astern) may be fitted.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

from usvjax.vec3 import Vec3
from usvjax.vessels.otter_hull import PROPELLERS, propeller_force

__all__ = ["InputModel", "INPUT_MODELS", "get_input_model", "check_pairing"]


class InputModel(NamedTuple):
    """``force(u, c) -> Vec3`` of the inputs ``u`` (a ``(k,)`` array) under the model's
    coefficients ``c`` (a dict, defaults :attr:`coefficients`: what a fit may free
    beside the vessel's), and the inputs' names; ``force`` None for inputs the vessel
    itself turns into forces."""

    name: str
    columns: tuple[str, ...]
    force: Callable
    coefficients: dict = {}

    def structure(self) -> InputModel:
        """The model without its coefficients, which the fit's and the prediction's
        programs take as arguments: what those are compiled for (hashable)."""
        return self._replace(coefficients=None)


INPUT_MODELS = {
    "tau": InputModel("tau", ("X", "Y", "N"), lambda u, c: Vec3(u[0], u[1], u[2])),
    "otter_propellers": InputModel(
        "otter_propellers",
        ("n1", "n2"),
        lambda u, c: propeller_force(u[0], u[1], c["k_pos"], c["k_neg"]),
        {"k_pos": PROPELLERS["k_pos"], "k_neg": PROPELLERS["k_neg"]},
    ),  # fmt: skip
    "propeller_rudder": InputModel("propeller_rudder", ("n", "delta"), None),
    "propeller_rudder_wind": InputModel(
        "propeller_rudder_wind", ("n", "delta", "U_A", "gamma_A"), None
    ),  # fmt: skip
}


def check_pairing(vessel, model: InputModel, where: str) -> None:
    """Refuse an input model the vessel cannot take, naming ``where``."""
    own = hasattr(vessel, "driven_acceleration")
    if own and model.force is not None:
        raise ValueError(f"{where}: this vessel models its own propeller and rudder: inputs "
                         "must be 'propeller_rudder'")  # fmt: skip
    if not own and model.force is None:
        raise ValueError(f"{where}: inputs {model.name!r} need a vessel with a propeller and "
                         "rudder model ([vessel] family = 'mmg')")  # fmt: skip


def get_input_model(name: str) -> InputModel:
    """The input model named ``name``.

    Raises:
        ValueError: an unknown name, with the known ones.
    """
    if name not in INPUT_MODELS:
        raise ValueError(f"unknown input model {name!r}; choose one of {sorted(INPUT_MODELS)}")
    return INPUT_MODELS[name]
