"""Exceptions raised by the solvers.

``InputError`` names the offending parameter; ``DivergenceError`` and
``NotConvergedError`` carry the run statistics so a caller can see how far it got.
"""


class InputError(ValueError):
    """A parameter is outside the range where the method is defined."""

    def __init__(self, parameter: str, message: str):
        self.parameter = parameter
        super().__init__(f"{parameter}: {message}")


class DivergenceError(RuntimeError):
    """A dynamic run blew up (non-finite state or runaway energy)."""

    def __init__(self, message: str, stats=None):
        self.stats = stats
        super().__init__(message)


class NotConvergedError(RuntimeError):
    """A static solve did not meet its convergence criterion within its budget."""

    def __init__(self, message: str, stats=None):
        self.stats = stats
        super().__init__(message)
