"""A periodic health check as a Drake publish event (issue #18: no Python callback per step).

:func:`knee_drake.build.simulation.simulate` used to run its health monitor as the Simulator's monitor,
a Python callback after every step that did a finite-state test each step and the full checks every
N steps. This system declares one periodic publish event at the checks' period instead, so Python
runs only at the checks. The check function and the root context it reads are set by ``simulate``
for the duration of one call (``None`` otherwise: the event then does nothing). A failed check
returns ``EventStatus.Failed``; Drake stops the simulator with the check's message."""

from __future__ import annotations

from pydrake.systems.framework import EventStatus, LeafSystem

__all__ = ["HealthCheck"]


class HealthCheck(LeafSystem):
    """Calls ``check(root_context) -> EventStatus`` every ``period_s`` of simulated time (s)."""

    def __init__(self, period_s: float):
        super().__init__()
        self.period_s = float(period_s)
        self.check = None
        self.root_context = None
        #: No check before this time (s): the first check comes a full period after the start of a
        #: simulation phase, as the per-step monitor's did (the start state is the caller's pose).
        self.start_after_s = 0.0
        self.DeclarePeriodicPublishEvent(self.period_s, 0.0, self._publish)

    def _publish(self, context):
        if self.check is None or self.root_context is None or context.get_time() < self.start_after_s:
            return EventStatus.DidNothing()
        return self.check(self.root_context)
