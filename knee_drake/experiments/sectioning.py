"""Sequential sectioning (Butler, Noyes & Grood 1980): each ligament's share of the restraining
force at a fixed anterior displacement.

The literature's measure of "the ACL carries most of the anterior drawer load" is not the ACL's
tension over the applied force in a force-controlled test (in the intact knee a 100 N drawer is
shared by the ACL, the other bundles, the articular contact and, with the foot held, the ankle).
Butler et al. (J Bone Joint Surg Am 1980; 62:259) drove the tibia to a *fixed* anterior
displacement (displacement control), cut one structure, and drove it to the same displacement
again: the drop of the restraining force is that structure's share (ACL ≈ 86 % at 90°, ≈ 87 % at
30° flexion, the values quoted in BUTLER_ACL_SHARE). The share is thus
``(F_intact(d0) - F_cut(d0)) / F_intact(d0)``: how much of the knee's resistance at d0 is lost
with the ligament.

Protocol here (``drawer.sectioning``, after the force-controlled sub-tests of a battery):

1. d0 = the translation of the load point (tibial tuberosity) along the tibia's anterior axis
   in the intact knee's 100 N force-controlled sub-test at that angle.
2. Each knee listed in ``drawer.sectioning`` (``no_acl``; ``intact`` too for the check of step 4)
   is set up as in the force test (same rig, same settling), then the hand is replaced by
   :class:`DisplacementDrawer`: a servo that drives the load point's displacement along a fixed
   axis to d0 over ``ramp_s`` and holds it for ``hold_s``. Its force at the hold is the knee's
   restraining force F(d0). The origin and axis (``drawer.sectioning_zero``):

   * ``intact`` (default, Butler's protocol): the intact knee's unloaded load point and anterior
     axis. A cut knee need not rest where the intact one did: between the tight ACL of one
     side and the tight structures of the other lies a neutral zone in which the rest pose
     depends on the path (measured here: the no-ACL knee's rest differs from the intact one by
     several mm and degrees at 30°). In a sectioning experiment the specimen stays clamped in
     the machine while a ligament is cut and is driven from the same origin; here, with the
     foot hold, the ankle is tied at the pose where the intact knee's ankle was tied.
   * ``own``: each knee's own unloaded pose (origin and axis), as the force tests measure.
3. ACL share = 1 − F_no_acl(d0) / F_intact(d0), with F_intact(d0) = the intact knee's measured
   servo force when it is run, else the 100 N that produced d0.
4. Checks: the intact knee driven to d0 needs the 100 N that produced d0 (path independence of
   the static state: the protocol measures what the force test applied); the tibia's force
   balance at the hold closes with the servo force as the ``applied`` group; the achieved
   displacement equals d0 (the integral term removes the servo's steady-state error).

Measured (``scenarios/drawer_anterior.yaml``: foot hold, supine with gravity, intact zero; at
0/30/60/90°): ACL share by sectioning 0.76 / 0.51 / 0.63 / 1.02 (Butler: 0.87 at 30°, 0.86 at
90°); the force test's direct measures in the intact knee: ACL tension / load 1.12 / 0.65 / 0.72
/ 1.43 (> 1: the ACL is inclined to the drawer axis, only its anterior component, ~0.75 of the
tension, restrains), change of that component / load 0.74 / 0.48 / 0.56 / 0.82. Protocol check:
the intact knee driven to d0 needs 100.0 / 100.3 / 100.0 / 99.9 N, force balance closed to
< 1e-6 of the largest force. Why the share is low at 30-60°: the leg's weight. At 30° the
unloaded tibia sags posteriorly onto the aPCL (31 N at rest); of the no-ACL knee's 49.5 N at d0
the aPCL's unloading supplies 34 %, the aMCL 23 %, the dMCL 26 %. With the weight carried
(``support_limb_weight: true``) the share is 1.07 / 0.98 / 1.00 / 1.07. Why > 1 at 90°: the
ACL is pretensioned at rest at 90° (aACL 25 N, pACL 10 N, balanced by the PCL); cut, the tibia
comes to rest 1.19 mm anterior of the intact zero, beyond d0 = 1.06 mm, so holding it at d0 takes
−2.4 N. From each knee's own rest (``sectioning_zero: own``) the shares are 0.76 / 0.51 / 0.63 /
0.87 (weight carried: 0.97 / 0.98 / 0.94 / 0.99).

The servo (PID on the load point's displacement, world-fixed direction):
``F = kp e + ki ∫e dt − kd v``, e = d_target − d. kp = 2e4 N/m: with the ~1 kg effective mass of
the tibia at the tuberosity ω√(kp/m) ≈ 140 rad/s, ω·dt = 0.14 at 1 ms, explicit-stable as the
foot hold's 1e5 N/m is; kd = 200 N·s/m ≈ 0.7 of critical (2 × 0.7 × √(2e4 × 1)); ki = kp / 0.1 s:
the integral removes the steady-state error with a 0.1 s time constant, ten of which fit in the
1 s hold. None of these were tuned to a result: any gains that hold d0 to < 0.01 mm at rest give
the same static force.
"""

from __future__ import annotations

import numpy as np

from knee_drake.systems.loading import TibialLoad

#: The ACL's share of the anterior restraining force at a fixed anterior drawer displacement,
#: Butler, Noyes & Grood 1980 (J Bone Joint Surg Am 62:259), as quoted in the issue brief
#: (mean over their specimens; the paper reports the 90° and 30° positions).
BUTLER_ACL_SHARE = {30.0: 0.87, 90.0: 0.86}
#: Servo gains (see the module docstring for their derivation).
SERVO_KP_N_PER_M = 2.0e4
SERVO_KD_N_S_PER_M = 200.0
SERVO_INTEGRAL_TIME_S = 0.02


class DisplacementDrawer(TibialLoad):
    """A displacement-controlled drawer: a servo force at ``point_T_m`` (tibia frame, m) along a
    world-fixed direction that drives the point's displacement along that direction from a zero
    position. Disengaged (zero force) until :meth:`engage` sets the zero, the direction and the
    ramp of the target. Same ports and logging as :class:`~knee_drake.systems.loading.TibialLoad`
    (``load`` = [force along the direction x ``sign`` N, 0, force_x_W, force_y_W, force_z_W])
    plus the input ``body_spatial_velocities``. ``weight_support``: as in ``TibialLoad``."""

    def __init__(self, plant, tibia, point_T_m, period_s: float, sign: float = 1.0,
                 kp=SERVO_KP_N_PER_M, kd=SERVO_KD_N_S_PER_M, integral_time_s=SERVO_INTEGRAL_TIME_S,
                 weight_support: bool = False):
        # weight_support as in TibialLoad: the same rig as the force test it is compared with.
        super().__init__(plant, tibia, point_T_m, weight_support=weight_support)
        from pydrake.common.value import AbstractValue
        from pydrake.multibody.math import SpatialVelocity
        from pydrake.systems.framework import BasicVector

        if not period_s > 0:
            raise ValueError("DisplacementDrawer needs a discrete plant (plant_config.time_step > 0)")
        self._sign = float(sign)
        self._kp, self._kd, self._ki = float(kp), float(kd), float(kp) / float(integral_time_s)
        self._dt = float(period_s)
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        # [integral of the error (N)]
        self._integral = self.DeclareDiscreteState(1)
        # [engaged 0/1, p0_W (3, m), n_W (3), d_start m, d_end m, t_start s, t_end s]
        self._param = self.DeclareNumericParameter(BasicVector(np.zeros(11)))
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

    def get_body_spatial_velocities_input_port(self):
        return self._velocities

    def engage(self, context, X_WT, d_end_m: float, t_start_s: float, t_end_s: float,
               p0_W=None, n_W=None):
        """Start the servo with the tibia at pose ``X_WT`` (RigidTransform). The displacement is
        measured from ``p0_W`` (world, m; default: the load point now) along ``n_W`` (default:
        the tibia's anterior axis now, times ``sign``); the target ramps linearly from the
        displacement now to ``d_end_m`` between ``t_start_s`` and ``t_end_s``, then holds."""
        p_now = X_WT.multiply(self._point)
        n = self._sign * X_WT.rotation().matrix()[:, 0] if n_W is None else np.asarray(n_W, dtype=float)
        n = n / np.linalg.norm(n)
        p0 = p_now if p0_W is None else np.asarray(p0_W, dtype=float)
        d_start = float(n @ (p_now - p0))
        context.get_mutable_numeric_parameter(0).SetFromVector(
            np.r_[1.0, p0, n, d_start, float(d_end_m), float(t_start_s), float(t_end_s)])
        context.get_mutable_discrete_state(0).SetFromVector([0.0])
        return d_start

    @staticmethod
    def _target(prm, t):
        d0, d1, t0, t1 = prm[7:11]
        return float(d0 + (d1 - d0) * min(1.0, max(0.0, (t - t0) / (t1 - t0)))) if t1 > t0 else float(d1)

    def _error(self, context):
        """(engaged, target m, displacement m, point velocity along the direction m/s,
        direction, X_WT)."""
        prm = context.get_numeric_parameter(0).get_value()
        X_WT = self._poses.Eval(context)[self._tibia_i]
        if prm[0] < 0.5:
            return False, 0.0, 0.0, 0.0, None, X_WT
        p0, n = prm[1:4], prm[4:7]
        R = X_WT.rotation().matrix()
        r_W = R @ self._point
        d = float(n @ (X_WT.translation() + r_W - p0))
        V = self._velocities.Eval(context)[self._tibia_i]
        w, v = V.rotational(), V.translational()
        v_p = v + np.array([w[1] * r_W[2] - w[2] * r_W[1], w[2] * r_W[0] - w[0] * r_W[2],
                            w[0] * r_W[1] - w[1] * r_W[0]])  # v + w x r
        return True, self._target(prm, context.get_time()), d, float(n @ v_p), n, X_WT

    def displacement_m(self, context) -> float:
        """The load point's displacement from the zero along the servo direction now (m; 0
        before engage)."""
        return self._error(context)[2]

    def _update(self, context, discrete_state):
        on, target, d, _, _, _ = self._error(context)
        i = context.get_discrete_state(0).get_value()[0]
        discrete_state.get_mutable_vector(0).SetFromVector([i + self._ki * self._dt * (target - d) if on else 0.0])

    def _hand(self, context):
        on, target, d, v, n, X_WT = self._error(context)
        if not on:
            return 0.0, 0.0, np.zeros(3), np.zeros(3), X_WT
        f_mag = self._kp * (target - d) - self._kd * v + context.get_discrete_state(0).get_value()[0]
        # Reported with the load's sign convention (+ = along the tibia's +x).
        return self._sign * f_mag, 0.0, f_mag * n, np.zeros(3), X_WT


def share_summary(force_rows: list[dict], sect_rows: list[dict], load_N: float) -> dict:
    """Per flexion angle: d0, the restraining force of every sectioned knee at d0, the ACL's
    share by sectioning (Butler's measure) beside Butler's value, the direct ratio of the intact
    knee's ACL force to the applied load, and the protocol checks."""
    out = {}
    for a in sorted({r["flexion_deg"] for r in sect_rows}):
        intact_f = next(r for r in force_rows if r["condition"] == "intact" and r["flexion_deg"] == a
                        and r["axial_torque_N_m"] == 0.0)
        at = {r["condition"]: r for r in sect_rows if r["flexion_deg"] == a}
        f_intact_meas = at["intact"]["restraining_force_N"] if "intact" in at else None
        f_ref = f_intact_meas if f_intact_meas is not None else float(load_N)
        acl_tension = sum(intact_f["bundle_forces_N"].get(n, 0.0) for n in ("aACL", "pACL"))
        entry = {
            "target_translation_mm": at[next(iter(at))]["target_translation_mm"],
            "restraining_force_N": {c: r["restraining_force_N"] for c, r in at.items()},
            "intact_force_at_d0_N": f_ref,
            "intact_force_at_d0_source": "measured (intact knee driven to d0)" if f_intact_meas is not None
            else "the force-controlled load that produced d0",
            "zero": at[next(iter(at))]["sectioning_zero"],
            # The servo's displacement from the zero (+ = load direction): each knee's rest
            # (clamped) before the ramp, and at the hold (= the target).
            "rest_offset_from_zero_mm": {c: r["servo_displacement_start_mm"] for c, r in at.items()},
            "achieved_displacement_mm": {c: r["servo_displacement_at_hold_mm"] for c, r in at.items()},
            "equilibrium_relative_force": {c: r["equilibrium_loaded"]["relative_force"] for c, r in at.items()},
            # The direct measure of a force-controlled test: the intact ACL's tension at 100 N over
            # the load, and (the drawer's own measure) the change of its component opposing the load.
            "acl_force_over_load_intact": acl_tension / float(load_N),
            "acl_load_share_component_intact": intact_f["acl_load_share"],
            "butler_acl_share": BUTLER_ACL_SHARE.get(float(a)),
        }
        if "no_acl" in at:
            entry["acl_share_sectioning"] = 1.0 - at["no_acl"]["restraining_force_N"] / f_ref
        if f_intact_meas is not None:
            # Protocol check: the intact knee at d0 needs the load that produced d0.
            entry["intact_force_at_d0_over_load"] = f_intact_meas / float(load_N)
        out[f"{a:g}"] = entry
    return out
