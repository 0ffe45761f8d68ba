"""A periodic health check as a Drake publish event (issue #18: no Python callback per step), and
the compiled test that it runs on the common path (everything healthy).

:func:`knee_drake.build.simulation.simulate` used to run its health monitor as the Simulator's monitor,
a Python callback after every step that did a finite-state test each step and the full checks every
N steps. This system declares one periodic publish event at the checks' period instead, so Python
runs only at the checks. The check function and the root context it reads are set by ``simulate``
for the duration of one call (``None`` otherwise: the event then does nothing). A failed check
returns ``EventStatus.Failed``; Drake stops the simulator with the check's message.

:func:`health_kernel` is the checks' common path in one numba call over arrays the check already
holds (the plant state, the ligament strains, the contact reporter's output, the knee energy): it
only answers "all healthy" or "look closer"; the Python checks then decide and word the message."""

from __future__ import annotations

import math

import numba
import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

__all__ = ["HealthCheck", "health_kernel", "health_limits_array", "LIMIT_MARGIN"]

#: The compiled test flags a value already at (1 - LIMIT_MARGIN) of its limit, so that the Python
#: checks (the ones that decide, with their own arithmetic) see every case near a limit.
LIMIT_MARGIN = 1e-9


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


def health_limits_array(max_separation_m: float, max_strain: float, max_penetration_m: float,
                        energy_growth_J: float | None) -> np.ndarray:
    """The limits as :func:`health_kernel` reads them: [separation (m), strain (-), penetration (m),
    energy growth (J; +inf = off)], each lowered by :data:`LIMIT_MARGIN` (relative)."""
    growth = math.inf if energy_growth_J is None else float(energy_growth_J)
    lim = np.array([max_separation_m, max_strain, max_penetration_m, growth], dtype=float)
    return np.where(np.isfinite(lim), lim - LIMIT_MARGIN * np.abs(np.where(np.isfinite(lim), lim, 0.0)), lim)


@numba.njit(cache=True)
def health_kernel(x, q_sep, strain, n_strain, contact, stride, limits, energy, use_energy, energy_min):
    """0 when every check passes clearly, else the number of the first check to look at: 1 a
    non-finite state entry, 2 the energy rose more than the limit above ``energy_min[0]`` (the
    lowest energy since the input power became zero, NaN = none yet; updated here: set to
    ``energy`` when lower or unset, NaN when ``use_energy`` is false), 3 the tibia origin (``x[q_sep:
    q_sep + 3]``, m) farther than the separation limit, 5 a strain among the first ``n_strain``
    above the strain limit, 6 a penetration (``contact[1::stride]``, m) deeper than its limit.
    ``limits``: :func:`health_limits_array`. The order is the Python checks' order."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return 1
    if use_energy:
        low = energy_min[0]
        if math.isnan(low) or energy < low:
            energy_min[0] = energy
        elif not energy - low <= limits[3]:
            return 2
    else:
        energy_min[0] = math.nan
    d2 = 0.0
    for k in range(3):
        p = min(max(x[q_sep + k], -1e9), 1e9)
        d2 += p * p
    if math.sqrt(d2) > limits[0]:
        return 3
    for i in range(n_strain):
        if strain[i] > limits[1]:
            return 5
    for i in range(1, contact.shape[0], stride):
        if contact[i] > limits[2]:
            return 6
    return 0


def warm_up() -> None:
    """Compile (or load from numba's cache) :func:`health_kernel` for the arrays the check passes
    (the state and the reporter's output are read-only views)."""
    x = np.zeros(12)
    c = np.zeros(15)
    x.setflags(write=False)
    c.setflags(write=False)
    health_kernel(x, 3, np.zeros(2), 2, c, 5, health_limits_array(0.06, 0.25, 2e-3, 0.5), 0.0, True,
                  np.full(1, np.nan))
