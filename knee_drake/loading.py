"""Applied loads and drivers: how an experiment holds or moves the knee.

``FlexionDriver`` is the examiner's (or the quasi-static rig's) hand on the flexion coordinate: a
PD torque about the femoral flexion axis towards a scheduled target angle, or nothing at all when
the schedule says the knee is free. The other five coordinates are never driven.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydrake.systems.framework import LeafSystem

#: Default PD gains of the flexion hold: stiff enough to hold the tibia (~7 N·m of gravity torque
#: at 0°) within ~0.2°, well inside the explicit-stability limit at a 1 ms step (the knee's flexion
#: inertia is ~0.19 kg·m²).
DEFAULT_KP_N_M_PER_RAD = 2000.0
DEFAULT_KD_N_M_S_PER_RAD = 40.0


class FlexionSchedule:
    """Piecewise schedule of the flexion target (rad) over time (s).

    ``phases`` is a list of ``(t_end_s, kind, value)``: ``("hold", angle_rad)`` holds an angle,
    ``("ramp", (from_rad, rate_rad_per_s, to_rad))`` moves the target at a constant rate,
    ``("free", None)`` applies no torque. After the last phase the last one continues."""

    def __init__(self, phases: list[tuple[float, str, object]]):
        self.phases = list(phases)
        self._starts = [0.0] + [p[0] for p in self.phases[:-1]]

    def __call__(self, t: float) -> float | None:
        last = len(self.phases) - 1
        for i, (t_end, kind, value) in enumerate(self.phases):
            if t <= t_end or i == last:  # closed on the right: a phase owns its end time
                if kind == "hold":
                    return float(value)
                if kind == "ramp":
                    start, rate, stop = value
                    target = start + rate * (t - self._starts[i])
                    return float(min(target, stop) if rate >= 0 else max(target, stop))
                return None
        return None


class FlexionDriver(LeafSystem):
    """PD torque (N·m) about the femoral flexion axis towards ``schedule(t)``; zero when the
    schedule returns None. Input: plant state; output: the plant's applied generalized force
    (only the flexion entry is non-zero) and the torque itself (for logging)."""

    def __init__(self, plant, flexion_q_index: int, flexion_v_index: int,
                 schedule: Callable[[float], float | None],
                 kp: float = DEFAULT_KP_N_M_PER_RAD, kd: float = DEFAULT_KD_N_M_S_PER_RAD):
        super().__init__()
        self._nq = plant.num_positions()
        self._nv = plant.num_velocities()
        self._iq = flexion_q_index
        self._iv = flexion_v_index
        self._schedule = schedule
        self._kp = float(kp)
        self._kd = float(kd)
        self._state = self.DeclareVectorInputPort("state", self._nq + self._nv)
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc_tau)
        self.DeclareVectorOutputPort("torque", 1, self._calc_torque)

    def torque(self, context) -> float:
        target = self._schedule(context.get_time())
        if target is None:
            return 0.0
        x = self._state.Eval(context)
        return -self._kp * (x[self._iq] - target) - self._kd * x[self._nq + self._iv]

    def _calc_tau(self, context, output):
        tau = np.zeros(self._nv)
        tau[self._iv] = self.torque(context)
        output.SetFromVector(tau)

    def _calc_torque(self, context, output):
        output.SetFromVector([self.torque(context)])
