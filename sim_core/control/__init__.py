"""Controllers behind one interface (SPEC §7): the simple-operation PIDs for every mode but
directional drilling, and a directional controller chosen by name from `DIRECTIONAL_CONTROLLERS`
("pid", "mpc", "nmpc"; another module adds one with `register_controller`)."""

from __future__ import annotations

from collections.abc import Callable

from sim_core.config import Scenario, ScenarioError
from sim_core.control.base import ControlContext, ControlOutput, DirectionalController
from sim_core.control.directional_pid import DirectionalPID
from sim_core.control.mpc import LinearMPC
from sim_core.control.nmpc import NMPC
from sim_core.control.simple import SimpleOperations
from sim_core.model import ModelParams, ParamStore

Factory = Callable[[Scenario, ModelParams, SimpleOperations], DirectionalController]

DIRECTIONAL_CONTROLLERS: dict[str, Factory] = {
    "pid": DirectionalPID,
    "mpc": LinearMPC,
    "nmpc": NMPC,
}


def register_controller(name: str, factory: Factory) -> None:
    """Make a directional controller available as `controller.kind: name`."""
    DIRECTIONAL_CONTROLLERS[name] = factory


def available_controllers() -> list[str]:
    """Names usable as `controller.kind`."""
    return sorted(DIRECTIONAL_CONTROLLERS)


def make_directional(
    sc: Scenario, params: ParamStore | ModelParams, simple: SimpleOperations
) -> DirectionalController:
    """The directional controller the scenario names."""
    kind = sc.controller.kind
    if kind not in DIRECTIONAL_CONTROLLERS:
        raise ScenarioError(
            f"controller.kind: '{kind}' is not available (have: {', '.join(sorted(DIRECTIONAL_CONTROLLERS))})"
        )
    return DIRECTIONAL_CONTROLLERS[kind](sc, params, simple)


__all__ = [
    "ControlContext",
    "ControlOutput",
    "DIRECTIONAL_CONTROLLERS",
    "DirectionalController",
    "available_controllers",
    "SimpleOperations",
    "make_directional",
    "register_controller",
]
