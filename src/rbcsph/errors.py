"""Exceptions with messages meant for users (the CLI prints them on one line and exits 2)."""


class RbcsphError(Exception):
    """Base class: a problem the user can fix (bad input, unstable settings, a failed run)."""


class InputError(RbcsphError, ValueError):
    """Bad input: a value out of range, a particle outside the domain, a malformed case file."""


class CollisionError(RbcsphError):
    """The collision engine reached its bound on passes for a particle (the step breaks the method)."""


class SimulationError(RbcsphError):
    """A run that cannot go on: a NaN, a blow-up, a particle lost. Says where and when."""


class CaseWarning(UserWarning):
    """A case that runs but was measured to fail, or whose physics is far from any fluid: issued (with
    :mod:`warnings`) when the case is checked; the CLI prints it as one line ``warning: ...`` on stderr."""
