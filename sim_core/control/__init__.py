"""Controllers behind one interface (SPEC §7): the simple-operation PIDs for every mode but
directional drilling, and a directional controller chosen by name from `DIRECTIONAL_CONTROLLERS`
("pid" here; MPC and NMPC register themselves in their own modules)."""

from __future__ import annotations

from collections.abc import Callable

from sim_core.config import Scenario, ScenarioError
from sim_core.control.base import ControlContext, ControlOutput, DirectionalController
from sim_core.control.directional_pid import DirectionalPID
from sim_core.control.simple import SimpleOperations
from sim_core.model import ModelParams, ParamStore

Factory = Callable[[Scenario, ModelParams, SimpleOperations], DirectionalController]

DIRECTIONAL_CONTROLLERS: dict[str, Factory] = {"pid": DirectionalPID}


def register_controller(name: str, factory: Factory) -> None:
    """Make a directional controller available as `controller.kind: name`."""
    DIRECTIONAL_CONTROLLERS[name] = factory


def _load_optional(kind: str) -> None:
    # MPC/NMPC live in their own modules (sim_core.control.<kind>); importing one registers it.
    if kind in DIRECTIONAL_CONTROLLERS:
        return
    mod = f"sim_core.control.{kind}"
    try:
        __import__(mod)
    except ModuleNotFoundError as exc:
        if exc.name != mod:
            raise


def available_controllers() -> list[str]:
    """Names usable as `controller.kind` (modules that fail to import are left out)."""
    from typing import get_args

    from sim_core.config import ControllerConfig

    for kind in get_args(ControllerConfig.model_fields["kind"].annotation):
        try:
            _load_optional(kind)
        except Exception:  # noqa: BLE001 - a broken optional controller must not hide the others
            continue
    return sorted(DIRECTIONAL_CONTROLLERS)


def make_directional(
    sc: Scenario, params: ParamStore | ModelParams, simple: SimpleOperations
) -> DirectionalController:
    """The directional controller the scenario names."""
    kind = sc.controller.kind
    _load_optional(kind)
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
