"""The project's own error type: every user error (bad scenario, bad data, a
diverging simulation) is raised as :class:`KneeDrakeError` with a message that names
the field or the cause. The CLI prints these without a traceback."""


class KneeDrakeError(Exception):
    """A user-facing error. ``problems`` lists several findings reported together."""

    def __init__(self, message: str, problems: list[str] | None = None):
        self.problems = list(problems or [])
        if self.problems:
            message = message + "\n" + "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(message)


class SimulationFailed(KneeDrakeError):
    """A health monitor tripped or the integrator failed. ``partial`` holds what was
    computed before the failure (time series dict), so the run folder can keep it."""

    def __init__(self, message: str, partial=None):
        super().__init__(message)
        self.partial = partial
