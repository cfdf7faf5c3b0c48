"""Plant elements (:mod:`usvjax.elements.base`): forces of the sea and the ship beside
d_m (44)-(46) and d_s (47), transforms of the command and of the measurement, actuator
dynamics with a state of their own, one module per kind, registered in :data:`ELEMENTS`."""

from usvjax.elements.base import (
    BUILT_IN_TABLES,
    ELEMENTS,
    SECTIONS,
    CommandElement,
    ElementContext,
    ElementKind,
    ForceElement,
    MeasurementElement,
    PlantInputs,
    StateElement,
    check_elements,
    element_tables,
    elements_from_environment,
    elements_of_section,
    get_element,
    plant_force_elements,
    register_element,
)

__all__ = [
    "ELEMENTS", "SECTIONS", "CommandElement", "ElementContext", "ElementKind",
    "ForceElement", "MeasurementElement", "StateElement", "PlantInputs", "check_elements",
    "get_element",
    "plant_force_elements", "register_element", "BUILT_IN_TABLES", "element_tables",
    "elements_from_environment", "elements_of_section",
]  # fmt: skip
