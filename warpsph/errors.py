"""Exceptions raised for problems the user can fix (bad input, unusable set-up)."""


class WarpsphError(Exception):
    """A user-facing error: the CLI prints its message and exits non-zero, without a traceback."""


class SimulationFailure(WarpsphError):
    """The run produced a non-physical state (NaN, non-positive density/pressure, tiny time step)."""
