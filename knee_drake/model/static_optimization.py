"""Static optimization: muscle activations (and reserve torques) that produce required joint
moments, as a quadratic program solved by a solver shipped in pydrake (DAQP by default, OSQP as an
option). SI: N·m, N, m.

    minimise    Σ a_i² + w Σ ρ_j²
    subject to  Σ_i R_ji (a_i F_act,i + F_pas,i) + ρ_j T_res = τ_j     (each coordinate j)
                0 ≤ a_i ≤ 1

with R_ji the moment arm of muscle i about coordinate j (m), F_act,i = F_max f_L f_V cos α the
tendon force at full activation minus the passive part (N), F_pas,i = F_max f_P cos α (N; a rigid
tendon gives both from the musculotendon length and speed: ``laws.muscle``), ρ_j the dimensionless
reserve of coordinate j, T_res its torque at ρ = 1 (N·m) and w its weight. The program is built once
per size and its coefficients updated at each solve (no re-allocation per control step).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import DaqpSolver, MathematicalProgram, OsqpSolver

from knee_drake.errors import KneeDrakeError
from knee_drake.laws.muscle import (MuscleParams, active_force_length, force_velocity, passive_force_length,
                                    rigid_tendon_state)

__all__ = ["StaticOptimizer", "SOResult", "muscle_force_capacity"]


@dataclass
class SOResult:
    """Solution: activations (n_muscles,), reserves ρ (n_coords,), reserve torques ρ·T_res (N·m),
    muscle tendon forces a·F_act + F_pas (N), solver name, solve time (s), success flag."""

    activation: np.ndarray
    reserve: np.ndarray
    reserve_torque_Nm: np.ndarray
    muscle_force_N: np.ndarray
    solver: str
    solve_time_s: float
    success: bool


def muscle_force_capacity(params: list[MuscleParams], mt_length_m, mt_speed_m_s=None):
    """Rigid-tendon force at full activation without the passive part, and the passive force (N),
    each (n_muscles,), for musculotendon lengths (m) and lengthening speeds (m/s)."""
    L = np.asarray(mt_length_m, float)
    V = np.zeros_like(L) if mt_speed_m_s is None else np.asarray(mt_speed_m_s, float)
    act, pas = np.empty(len(params)), np.empty(len(params))
    for i, p in enumerate(params):
        ln, vn, cos_a = rigid_tendon_state(p, L[i], V[i])
        act[i] = p.max_isometric_force_N * active_force_length(ln, p.curves) * force_velocity(vn, p.curves) * cos_a
        pas[i] = p.max_isometric_force_N * passive_force_length(ln, p.curves) * cos_a
    return act, pas


class StaticOptimizer:
    """Quadratic program of the module docstring for ``n_muscles`` and ``n_coords``, reserve torque
    at ρ = 1 ``reserve_torque_Nm`` (N·m, scalar or per coordinate) and reserve weight
    ``reserve_weight`` (w). ``solver``: "daqp" or "osqp". ``min_activation`` (scalar or per muscle,
    default 0): the activations' lower bound."""

    def __init__(self, n_muscles: int, n_coords: int, reserve_torque_Nm=1.0, reserve_weight: float = 1000.0,
                 solver: str = "daqp", min_activation=0.0):
        if n_muscles < 1 or n_coords < 1:
            raise KneeDrakeError(f"static optimization: need at least one muscle and one coordinate, got "
                                 f"{n_muscles}, {n_coords}")
        if not reserve_weight > 0:
            raise KneeDrakeError(f"static optimization: reserve_weight must be positive, got {reserve_weight}")
        self.T_res = np.broadcast_to(np.asarray(reserve_torque_Nm, float), (n_coords,)).copy()
        if np.any(self.T_res <= 0):
            raise KneeDrakeError(f"static optimization: reserve_torque_Nm must be positive, got {reserve_torque_Nm}")
        if solver not in ("daqp", "osqp"):
            raise KneeDrakeError(f"static optimization: solver must be 'daqp' or 'osqp', got {solver!r}")
        self.n, self.m, self.w = n_muscles, n_coords, float(reserve_weight)
        self.prog = MathematicalProgram()
        self.a = self.prog.NewContinuousVariables(n_muscles, "a")
        self.rho = self.prog.NewContinuousVariables(n_coords, "rho")
        x = np.concatenate([self.a, self.rho])
        Q = 2.0 * np.diag(np.concatenate([np.ones(n_muscles), self.w * np.ones(n_coords)]))
        self.prog.AddQuadraticCost(Q, np.zeros(n_muscles + n_coords), x, is_convex=True)
        # lower bound: the muscle model's minimum activation (Millard 2012 in lenhart2015.osim: 0.01)
        self.a_min = np.broadcast_to(np.asarray(min_activation, float), (n_muscles,)).copy()
        if np.any(self.a_min < 0) or np.any(self.a_min >= 1):
            raise KneeDrakeError(f"static optimization: min_activation must be in [0, 1), got {min_activation}")
        self.prog.AddBoundingBoxConstraint(self.a_min, np.ones(n_muscles), self.a)
        self._eq = self.prog.AddLinearEqualityConstraint(np.zeros((n_coords, n_muscles + n_coords)),
                                                         np.zeros(n_coords), x)
        self.solver_name = solver
        self.solver = DaqpSolver() if solver == "daqp" else OsqpSolver()
        self._x = x

    def solve(self, moment_arms_m, active_force_N, passive_force_N, required_torque_Nm) -> SOResult:
        """Activations for moment arms R (n_coords, n_muscles; m), full-activation active forces and
        passive forces (n_muscles,; N) and the required generalised forces τ (n_coords,; N·m)."""
        R = np.asarray(moment_arms_m, float).reshape(self.m, self.n)
        Fa = np.asarray(active_force_N, float).reshape(self.n)
        Fp = np.asarray(passive_force_N, float).reshape(self.n)
        tau = np.asarray(required_torque_Nm, float).reshape(self.m)
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(Fa)) and np.all(np.isfinite(tau))):
            raise KneeDrakeError("static optimization: moment arms, forces and required torques must be finite")
        A = np.hstack([R * Fa[None, :], np.diag(self.T_res)])
        b = tau - R @ Fp
        self._eq.evaluator().UpdateCoefficients(A, b)
        t0 = time.perf_counter()
        res = self.solver.Solve(self.prog)
        dt = time.perf_counter() - t0
        x = res.GetSolution(self._x)
        a, rho = np.clip(x[:self.n], self.a_min, 1.0), x[self.n:]
        return SOResult(a, rho, rho * self.T_res, a * Fa + Fp, self.solver_name, dt, bool(res.is_success()))
