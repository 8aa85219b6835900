"""The project's exception tree.

Bad input raises one of these, with the offending value in the message. Normal outcomes
of a solve (infeasible, out of iterations) are *statuses* of an
:class:`allocation.Allocation`, not exceptions; :class:`NoSolution` is raised only when a
caller asked for it with ``fallback="raise"``.

::

    FootforceError
    ├── ConfigError        (ValueError)   a preset / TOML key, type or value
    ├── ModelError         (ValueError)   a leg model or a joint state
    │   └── UnreachableError               a foot target outside the leg's workspace
    ├── ProblemError       (ValueError)   an AllocationProblem's arrays
    ├── AllocatorNotFound  (LookupError)  an allocator name (lists the known ones)
    ├── SolverNotFound     (LookupError)  a solver name (lists the installed ones)
    ├── MissingDependency  (ImportError)  a third-party module a job needs does not import
    ├── ReportError        (OSError)      an output file or folder that cannot be written, a report of the wrong schema
    └── NoSolution         (RuntimeError) a failed solve with fallback="raise"
"""


class FootforceError(Exception):
    """Base of every error raised by footforce."""


class ConfigError(FootforceError, ValueError):
    """A configuration (preset or TOML file) has an unknown key, a wrong type or a bad value."""


class ModelError(FootforceError, ValueError):
    """A leg model parameter or a joint-space input is invalid."""


class UnreachableError(ModelError):
    """A Cartesian foot target lies outside the leg's workspace."""


class ProblemError(FootforceError, ValueError):
    """An allocation problem is malformed (shapes, non-finite values, bounds)."""


class AllocatorNotFound(FootforceError, LookupError):
    """No allocator is registered under the requested name."""

    def __str__(self) -> str:  # LookupError would repr() the message
        return str(self.args[0]) if self.args else ""


class SolverNotFound(FootforceError, LookupError):
    """The requested solver backend is unknown or not installed."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class MissingDependency(FootforceError, ImportError):
    """A third-party module a job needs does not import; the message names it and the
    ``pip install`` command (:func:`footforce._optional.require`)."""


class ReportError(FootforceError, OSError):
    """A report or output file cannot be written (unwritable folder) or read back (wrong schema)."""


class NoSolution(FootforceError, RuntimeError):
    """An allocation failed and the caller chose ``fallback="raise"``."""

    def __init__(self, message: str, allocation=None):
        super().__init__(message)
        self.allocation = allocation
