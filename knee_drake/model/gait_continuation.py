"""Periodic continuation of a recorded gait trial beyond its inverse-kinematics window.

subject01_walk1's IK covers 0.4–1.6 s (1.2 s), but one right gait cycle (right heel strike to the
next, from the measured GRF: 0.618 s → 1.853 s) lasts T = 1.235 s: the recorded window is 35 ms
short of one full cycle, so no forward run on the recorded motion alone can go from one right
heel strike to the next. The continuation makes the reference periodic with the measured period:

- ``t <= t_a`` (``t_a`` = IK end − ``blend_s``): the recorded IK, unchanged;
- ``t`` in ``[t_a, t_b]`` with ``t_b`` = IK start + ``blend_s`` + T: a quintic Hermite bridge per
  coordinate from the recorded value, rate and acceleration at ``t_a`` to those of the recorded
  motion one period earlier at ``t_b − T`` (C² at both seams); it covers the 35 ms the IK does not
  have plus ``blend_s`` of recorded data on each side;
- ``t >= t_b``: the recorded IK one period earlier, q(t − T), and so on periodically (the bridge
  repeats every T).

So beyond ``t_a`` nothing is new data: it is the recorded cycle replayed with a smooth seam.
:func:`source_time` maps a trial time onto the recorded time whose ground reaction force belongs
with the continued kinematics (for the GRF-weighted stance-foot odometry and the stance-timed
muscle tone); the *measured* GRF used for comparison is always the real recording.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.interpolate import CubicSpline

from knee_drake.errors import KneeDrakeError
from knee_drake.data.gait_data import Table


def _quintic(t, ta, tb, ya, yb):
    """Quintic Hermite on [ta, tb] through ya = (q, q', q'') at ta and yb at tb (per column)."""
    h = tb - ta
    s = (np.asarray(t) - ta) / h
    q0, v0, a0 = ya[0], ya[1] * h, ya[2] * h * h
    q1, v1, a1 = yb[0], yb[1] * h, yb[2] * h * h
    s = s[:, None]
    h00 = 1 - 10 * s**3 + 15 * s**4 - 6 * s**5
    h10 = s - 6 * s**3 + 8 * s**4 - 3 * s**5
    h20 = 0.5 * s**2 - 1.5 * s**3 + 1.5 * s**4 - 0.5 * s**5
    h01 = 10 * s**3 - 15 * s**4 + 6 * s**5
    h11 = -4 * s**3 + 7 * s**4 - 3 * s**5
    h21 = 0.5 * s**3 - s**4 + 0.5 * s**5
    return h00 * q0 + h10 * v0 + h20 * a0 + h01 * q1 + h11 * v1 + h21 * a1


@dataclasses.dataclass(frozen=True)
class PeriodicContinuation:
    """The continuation's parameters (s): recorded IK window [t_first, t_last], period, blend."""

    t_first: float
    t_last: float
    period_s: float
    blend_s: float

    @property
    def t_a(self) -> float:
        return self.t_last - self.blend_s

    @property
    def t_b(self) -> float:
        return self.t_first + self.blend_s + self.period_s

    def source_time(self, t):
        """Recorded time (s) whose data trial time ``t`` (s) replays: ``t`` itself up to ``t_a``;
        beyond it the phase tau = t_a + ((t − t_a) mod T), which is a recorded time inside the
        bridge [t_a, t_b) (the GRF file runs past the IK, so the force there is recorded) and
        tau − T after it (the replayed recorded cycle)."""
        t = np.asarray(t, float)
        tau = np.where(t <= self.t_a, t, self.t_a + np.mod(t - self.t_a, self.period_s))
        return np.where(tau >= self.t_b, tau - self.period_s, tau)

    def describe(self) -> dict:
        return {"method": "periodic continuation (knee_drake.model.gait_continuation)",
                "recorded_ik_s": [self.t_first, self.t_last], "period_s": self.period_s,
                "recorded_unchanged_until_s": self.t_a,
                "bridge_s": [self.t_a, self.t_b],
                "bridge_note": ("quintic Hermite from the recorded state at the first time to the recorded "
                                "state one period earlier at the second (C2 seams); repeats every period"),
                "replayed_after_s": self.t_b,
                "replay": "q(t) = q(t - k T) of the recorded IK"}


def continue_periodically(table: Table, period_s: float, t_end: float, blend_s: float = 0.05):
    """The IK ``table`` continued to ``t_end`` (s) with period ``period_s`` (s) (module docstring).
    Returns (extended Table on the recorded sample interval, :class:`PeriodicContinuation`).
    Raises if the recording is longer than a period plus the blends (then no continuation is needed
    to cover a cycle) or too short for the blend windows."""
    t = table.time
    t_first, t_last = float(t[0]), float(t[-1])
    span = t_last - t_first
    if not period_s > 0:
        raise KneeDrakeError(f"gait continuation: period {period_s!r} s must be > 0")
    if blend_s <= 0 or 2 * blend_s >= span:
        raise KneeDrakeError(f"gait.continuation_blend_s: {blend_s!r} s must be > 0 and < half the recorded "
                             f"window ({span:g} s)")
    if span - 2 * blend_s > period_s:
        raise KneeDrakeError(f"gait continuation: the recorded window ({span:g} s) already holds more than one "
                             f"period ({period_s:g} s) plus the blends; use the recorded motion")
    pc = PeriodicContinuation(t_first, t_last, float(period_s), float(blend_s))
    dt = float(np.median(np.diff(t)))
    n_new = max(0, int(np.floor((t_end - t_last) / dt + 1e-9)))
    t_out = np.concatenate([t, t_last + dt * np.arange(1, n_new + 1)])
    spl = CubicSpline(t, table.data[:, 1:], axis=0)
    d1, d2 = spl.derivative(1), spl.derivative(2)
    ya = (spl(pc.t_a), d1(pc.t_a), d2(pc.t_a))
    tb0 = pc.t_b - pc.period_s
    yb = (spl(tb0), d1(tb0), d2(tb0))
    # Periodic phase of each output time (in [t_a, t_a + T) beyond t_a).
    out = np.empty((len(t_out), table.data.shape[1]))
    out[:, 0] = t_out
    tau = np.where(t_out <= pc.t_a, t_out, pc.t_a + np.mod(t_out - pc.t_a, pc.period_s))
    rec = t_out <= pc.t_a
    bridge = ~rec & (tau < pc.t_b)
    replay = ~rec & ~bridge
    out[rec, 1:] = spl(t_out[rec])  # (the recorded samples themselves: the spline interpolates them)
    if bridge.any():
        out[bridge, 1:] = _quintic(tau[bridge], pc.t_a, pc.t_b, ya, yb)
    if replay.any():
        out[replay, 1:] = spl(tau[replay] - pc.period_s)
    ext = dataclasses.replace(table, data=out, path=f"{table.path} (periodic continuation to {t_end:g} s)")
    return ext, pc
