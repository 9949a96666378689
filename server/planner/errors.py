"""The planner's one error for user mistakes."""


class PlanError(Exception):
    """A plan that cannot start: the message names the field or flag at fault (e.g. "--ray: …")."""
