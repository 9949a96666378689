"""The emulator's fault kinds and their schedule (see emulator.py for what each does)."""

from __future__ import annotations

# sensor faults: once come, they stay (a shifted load cell, a drifting inclinometer)
SENSOR_FAULTS = ("wob_bias", "inc_drift")
FAULTS = (
    "dropout",
    "nan",
    "out_of_range",
    "stuck",
    "duplicate",
    "out_of_order",
    "disconnect",
    *SENSOR_FAULTS,
)


class FaultPlan:
    """The enabled fault kinds in turn, one every `every` samples (the first at sample `every`)."""

    def __init__(self, kinds: list[str] | tuple[str, ...], every: int = 50):
        unknown = sorted(set(kinds) - set(FAULTS))
        if unknown:
            raise ValueError(f"--fault: unknown kind(s) {unknown}; known: {', '.join(FAULTS)}")
        if every < 2:
            raise ValueError("--fault-every: must be at least 2 samples")
        self.kinds = tuple(kinds)
        self.every = every

    def at(self, k: int) -> str | None:
        if not self.kinds or k == 0 or k % self.every:
            return None
        return self.kinds[(k // self.every - 1) % len(self.kinds)]
