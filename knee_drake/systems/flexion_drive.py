"""The flexion rig's PD hold as Drake primitives (issue #18: no Python on the stepping path).

:class:`knee_drake.systems.loading.FlexionDriver` computes, in a Python callback each step,
tau = -kp (q - target(t)) - kd v on the flexion coordinate, or 0 while the schedule is "free". The
same law is a time-varying affine map of the plant state, so one ``TrajectoryAffineSystem`` with no
state evaluates it in C++: y = D(t) x + y0(t), where D(t) holds -kp and -kd (0 in free phases) in
the flexion row and y0(t) = kp target(t) (0 in free phases). D is piecewise constant, y0 piecewise
linear (a :class:`~knee_drake.systems.loading.FlexionSchedule` ramp, clamped at its end angle, is linear
on pieces). Units: rad, s, N·m, N·m/rad, N·m·s/rad.

The schedule's phases own their end times (``t <= t_end``) while a Drake piecewise polynomial's
segment owns its start, so every break is placed at ``nextafter(t_end)``: for every time t the
phase selected is the schedule's. The torques equal the Python driver's to round-off
(tests/test_flexion_drive.py).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.primitives import MatrixGain, TrajectoryAffineSystem
from pydrake.trajectories import PiecewisePolynomial

from knee_drake.errors import KneeDrakeError

__all__ = ["FlexionDrive", "NarrowPhase", "schedule_pieces"]

#: Where the last phase's piece ends (s): it continues after the schedule, as FlexionSchedule does.
_T_LAST = 1e12


#: Drake's piecewise polynomials need breaks further apart than this (s); a schedule with a phase
#: this short (e.g. a hold ending at t = 0) is left to the Python FlexionDriver.
_MIN_PIECE_S = 1e-9


class NarrowPhase(ValueError):
    """A schedule phase too short for a piecewise polynomial (see ``_MIN_PIECE_S``)."""


def schedule_pieces(schedule) -> list[tuple[float, float, float | None, float]]:
    """The schedule as pieces (t_begin s, t_end s, target at t_begin rad or None = free, rate
    rad/s) covering [0, _T_LAST), each owning [t_begin, t_end)."""
    phases = list(schedule.phases)
    if not phases:
        raise KneeDrakeError("flexion schedule: no phases")
    pieces = []
    begin = 0.0
    t_start = 0.0  # the phase's own start time (FlexionSchedule._starts)
    for i, (t_end, kind, value) in enumerate(phases):
        end = max(_T_LAST, 2.0 * begin + 1.0) if i == len(phases) - 1 else float(np.nextafter(float(t_end), math.inf))
        if end > begin:
            if end - begin < _MIN_PIECE_S:
                raise NarrowPhase(f"flexion schedule: phase {i} lasts {end - begin:.3g} s")
            if kind == "hold":
                pieces.append((begin, end, float(value), 0.0))
            elif kind == "ramp":
                start, rate, stop = (float(v) for v in value)
                if rate == 0.0:
                    pieces.append((begin, end, min(start, stop), 0.0))
                else:
                    t_stop = t_start + (stop - start) / rate
                    # A ramp reaching its end angle within _MIN_PIECE_S of the piece's ends (usually
                    # by design, at the phase end, up to rounding) is not split there: the clamp
                    # moves by < 1 ns of schedule time, far below any time step.
                    if t_stop <= begin + _MIN_PIECE_S:
                        pieces.append((begin, end, stop, 0.0))
                    elif t_stop >= end - _MIN_PIECE_S:
                        pieces.append((begin, end, start + rate * (begin - t_start), rate))
                    else:
                        pieces.append((begin, t_stop, start + rate * (begin - t_start), rate))
                        pieces.append((t_stop, end, stop, 0.0))
            elif kind == "free":
                pieces.append((begin, end, None, 0.0))
            else:
                raise KneeDrakeError(f"flexion schedule: unknown phase kind {kind!r}")
        begin = max(begin, end)
        t_start = float(t_end)
    return pieces


class FlexionDrive:
    """The flexion PD hold of ``schedule`` (a :class:`knee_drake.systems.loading.FlexionSchedule`) as two
    Drake systems added to ``builder``: ``system`` (input: the plant state; output: the plant's
    applied generalized force, non-zero on the flexion velocity ``flexion_v_index`` only) and
    ``torque_gain`` (its flexion entry, N·m, for logging). Same ports as ``FlexionDriver``:
    ``get_input_port()``, ``get_output_port(0)`` (generalized force), ``get_output_port(1)``."""

    def __init__(self, builder, plant, flexion_q_index: int, flexion_v_index: int, schedule, kp: float, kd: float,
                 name: str = "flexion_driver"):
        nq, nv = plant.num_positions(), plant.num_velocities()
        nx = nq + nv
        pieces = schedule_pieces(schedule)
        D_segments, y_segments = [], []
        for begin, end, target, rate in pieces:
            D = np.zeros((nv, nx))
            y_begin = np.zeros((nv, 1))
            y_end = np.zeros((nv, 1))
            if target is not None:
                D[flexion_v_index, flexion_q_index] = -kp
                D[flexion_v_index, nq + flexion_v_index] = -kd
                y_begin[flexion_v_index, 0] = kp * target
                y_end[flexion_v_index, 0] = kp * (target + rate * (end - begin))
            D_segments.append(PiecewisePolynomial.ZeroOrderHold([begin, end], [D, D]))
            y_segments.append(PiecewisePolynomial.FirstOrderHold([begin, end], [y_begin, y_end]) if rate
                              else PiecewisePolynomial.ZeroOrderHold([begin, end], [y_begin, y_begin]))
        D_traj, y_traj = D_segments[0], y_segments[0]
        for d, y in zip(D_segments[1:], y_segments[1:]):
            D_traj.ConcatenateInTime(d)
            y_traj.ConcatenateInTime(y)
        zero = lambda m, n: PiecewisePolynomial(np.zeros((m, n)))  # noqa: E731
        self.system = builder.AddNamedSystem(name, TrajectoryAffineSystem(
            zero(0, 0), zero(0, nx), zero(0, 1), zero(nv, 0), D_traj, y_traj, 0.0))
        select = np.zeros((1, nv))
        select[0, flexion_v_index] = 1.0
        self.torque_gain = builder.AddNamedSystem(f"{name}_torque", MatrixGain(select))
        builder.Connect(self.system.get_output_port(), self.torque_gain.get_input_port())

    def get_input_port(self):
        return self.system.get_input_port()

    def get_output_port(self, index: int):
        return self.system.get_output_port() if index == 0 else self.torque_gain.get_output_port()

    def torque_from_root(self, root_context) -> float:
        """The flexion torque (N·m) at the diagram context ``root_context``."""
        return float(self.torque_gain.get_output_port().Eval(self.torque_gain.GetMyContextFromRoot(root_context))[0])
