"""The short exception hierarchy of the planner core.

Every request the core cannot honour raises one of these with a message that says why; callers (the
CLI, the nodes) turn it into a one-line error or a REJECTED status.
"""


class IrfGaitError(Exception):
    """Base of every error the planner core raises on purpose."""


class ConfigError(IrfGaitError):
    """A setting is missing, of the wrong type or out of range."""


class InvalidRequestError(IrfGaitError):
    """A walk request cannot be planned as asked (bad numbers, a radius too tight for the feet)."""


class InfeasibleError(IrfGaitError):
    """The MPC's QP has no solution: the support polygon cannot carry the requested motion."""


class RequestError(IrfGaitError):
    """A walk request that is refused before it changes anything (the reason is the message)."""


class StalePlanError(RequestError):
    """A walk planned beside the control cycle no longer fits the walk as it is now (it changed, or
    passed the change's first new step meanwhile): plan it again from now."""
