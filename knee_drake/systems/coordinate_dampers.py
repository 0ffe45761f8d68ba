"""lenhart2015.osim's per-coordinate dampers (``knee.coordinate_dampers: lenhart``) as Drake primitives.

The .osim puts a SpringGeneralizedForce (stiffness 0) on each coordinate of its knee_r and pf_r
CustomJoints: generalized force -c_i qdot_i on coordinate i (values: ``sdf/lenhart2015/coordinate_dampers.yaml``,
read from the .osim by ``tools/derive_coordinate_dampers.py``). Our femur->tibia and femur->patella
joints are ``RpyFloatingJoint``s whose positions are those coordinates (:mod:`knee_drake.model.knee_r_coordinates`:
roll, pitch, yaw = knee_rot_r, knee_add_r, knee_flex_r and pf_tilt_r, pf_rot_r, pf_flex_r; the
translation is the child origin in the femur frame, rotated by the joint frames'
``JCS_FRAME_ROTATION``), but their velocities are the angular velocity w and the translational
velocity of the child origin, both in the femoral joint frame, not the coordinate rates.

- **Translations.** qdot_t = R_J v (R_J constant), and the file's three translational values are
  equal, so -c qdot_t maps to the generalized force -c v exactly: the joint's own translational
  damping, which SAP takes implicitly.
- **Rotations.** With w = E(p, y) qdot_rpy (Drake's RPY: R = Rz(y) Ry(p) Rx(r)), the generalized force
  of -C qdot_rpy on w is tau = -E^-T C E^-1 w = -G w (power -qdot^T C qdot). G is not isotropic
  (knee_flex_r 0.1, knee_add_r / knee_rot_r 5), so it is split: the joint's isotropic angular damping
  d = max(C) (implicit in SAP) plus an explicit +(d I - G) w from a ``SymbolicVectorSystem``
  (C++; no Python per step). At p = 0, G's eigenvalues are C's, so the explicit part only gives
  damping back (for one DOF the step is then stable for any step size: flexion_drive's analysis);
  away from p = 0 G's largest eigenvalue exceeds max(C) by about max(C) tan² p (0.04 N·m·s/rad on
  the knee at 5° of adduction), an explicit share tan² p of the implicit one along that direction.
- The explicit part uses the extrapolated velocity 2 w_n - w_(n-1) (the previous state from a
  ``DiscreteTimeDelay``), as :class:`knee_drake.systems.flexion_drive.FlexionDrive` does: O(h²)
  instead of an added inertia (d - c) h on the lightly damped coordinate.

- **Menisci** (smith2019.osim, ``knee.menisci: true``): each meniscus CustomJoint is tibia_proximal_r ->
  meniscus with knee_r's SpatialTransform, so its coordinates are Drake RPY of R_J^T R_TM R_J
  (roll, pitch, yaw = rot, add, flex; R_J = ``JCS_FRAME_ROTATION``), while our meniscus joint's
  frames are the body frames (its rpy are those of R_TM itself). :class:`CoordinateDampers` takes
  that R_J per joint: pitch and yaw of the .osim coordinates from R_J^T R(rpy) R_J, w' = R_J^T w,
  tau = d w - R_J G(p', y') R_J^T w. The meniscus joints' implicit share (1 N·m·s/rad, 10 N·s/m) is
  already their joint damping (``menisci.yaml``, the same .osim values; the builder checks it).

Units: rad, m, s; N·m·s/rad, N·s/m.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from pydrake.multibody.tree import RpyFloatingJoint
from pydrake.symbolic import MakeVectorVariable, cos, sin, sqrt, tan
from pydrake.systems.primitives import DiscreteTimeDelay, MatrixGain, Multiplexer, SymbolicVectorSystem

from knee_drake.config.knee import COORDINATE_DAMPER_SETS
from knee_drake.errors import KneeDrakeError
from knee_drake.paths import SDF_ROOT

__all__ = ["COORDINATE_DAMPER_SETS", "DATA_FILE", "JOINT_COORDINATES", "MENISCUS_JOINTS", "CoordinateDampers", "JointDampers",
           "add_joint_damping", "load_coordinate_dampers", "rpy_damping_matrix"]

DATA_FILE = SDF_ROOT / "lenhart2015" / "coordinate_dampers.yaml"

#: Per .osim joint: the coordinates that are our RpyFloatingJoint's roll, pitch, yaw, then the three
#: translations (model.knee_r_coordinates: knee_r / pf_r = R(-z, q1) R(x, q2) R(y, q3) in
#: femur_distal_r, which the JCS joint frames turn into Rz(yaw) Ry(pitch) Rx(roll)).
JOINT_COORDINATES = {
    "knee_r": (("knee_rot_r", "knee_add_r", "knee_flex_r"), ("knee_tx_r", "knee_ty_r", "knee_tz_r")),
    "pf_r": (("pf_tilt_r", "pf_rot_r", "pf_flex_r"), ("pf_tx_r", "pf_ty_r", "pf_tz_r")),
    **{f"meniscus_{s}_r": ((f"meniscus_{s}_rot_r", f"meniscus_{s}_add_r", f"meniscus_{s}_flex_r"),
                           tuple(f"meniscus_{s}_t{a}_r" for a in "xyz")) for s in ("medial", "lateral")},
}
#: The smith2019.osim meniscus joints per knee_drake.model.menisci side.
MENISCUS_JOINTS = {"medial": "meniscus_medial_r", "lateral": "meniscus_lateral_r"}


@dataclass(frozen=True)
class JointDampers:
    """One joint's dampers: ``rpy`` (3,) N·m·s/rad on roll, pitch, yaw; ``translation`` N·s/m (isotropic);
    ``isotropic`` N·m·s/rad, the implicit share on the angular velocity (max of ``rpy``)."""

    osim_joint: str
    rpy: tuple
    translation: float

    @property
    def isotropic(self) -> float:
        return float(max(self.rpy))


def load_coordinate_dampers(path: str | Path | None = None) -> dict:
    """{"knee_r", "pf_r", "meniscus_medial_r", "meniscus_lateral_r": JointDampers} from
    ``coordinate_dampers.yaml``. Raises
    KneeDrakeError for a missing file or value, a negative one, or unequal translational values."""
    p = Path(path) if path else DATA_FILE
    if not p.is_file():
        raise KneeDrakeError(f"knee.coordinate_dampers: {p} not found (tools/derive_coordinate_dampers.py)")
    raw = yaml.safe_load(p.read_text()) or {}
    out = {}
    for joint, (rot, trans) in JOINT_COORDINATES.items():
        values = raw.get(joint) or {}
        try:
            c = {name: float(values[name]) for name in rot + trans}
        except (KeyError, TypeError, ValueError) as e:
            raise KneeDrakeError(f"{p}: {joint}: missing or non-numeric damper {e}") from None
        if any(not np.isfinite(v) or v < 0 for v in c.values()):
            raise KneeDrakeError(f"{p}: {joint}: dampers must be finite and >= 0, got {c}")
        t = [c[name] for name in trans]
        if max(t) != min(t):
            # unequal values would need the frame rotation (R_J^T diag R_J), not modelled here
            raise KneeDrakeError(f"{p}: {joint}: translational dampers must be equal (isotropic), got {t}")
        out[joint] = JointDampers(joint, tuple(c[name] for name in rot), t[0])
    return out


def rpy_damping_matrix(c_rpy, pitch: float, yaw: float) -> np.ndarray:
    """G (3,3) N·m·s/rad with tau = -G w the generalized force on an RpyFloatingJoint's angular velocity
    w (joint frame) of the dampers -c_rpy * (roll, pitch, yaw) rates, at ``pitch``, ``yaw`` rad."""
    cp, sp, cy, sy = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    E_inv = np.array([[cy / cp, sy / cp, 0.0], [-sy, cy, 0.0], [cy * sp / cp, sy * sp / cp, 1.0]])
    return E_inv.T @ np.diag(np.asarray(c_rpy, float)) @ E_inv


def add_joint_damping(joint, dampers: JointDampers) -> None:
    """Before ``Finalize``: add the dampers' implicit share to ``joint``'s (an RpyFloatingJoint) damping:
    ``dampers.isotropic`` on the three angular velocities, ``dampers.translation`` on the three
    translational ones."""
    if not isinstance(joint, RpyFloatingJoint):
        raise KneeDrakeError(f"knee.coordinate_dampers: joint {joint.name()!r} is a {type(joint).__name__}, "
                             "not the RpyFloatingJoint the dampers are defined on")
    damping = np.array(joint.default_damping_vector(), dtype=float)
    damping[:3] += dampers.isotropic
    damping[3:] += dampers.translation
    joint.set_default_damping_vector(damping)


def _rpy_matrix_symbolic(r, p, y) -> list:
    """Rz(y) Ry(p) Rx(r) as nested lists of symbolic expressions (Drake's RollPitchYaw)."""
    cr, sr, cp, sp, cy, sy = cos(r), sin(r), cos(p), sin(p), cos(y), sin(y)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr]]


class CoordinateDampers:
    """The explicit share of the dampers of several joints: a generalized force (plant.num_velocities(),)
    +(d I - G(p, y)) (2 w_n - w_(n-1)) on each joint's angular velocities (module docstring), 0 elsewhere.
    ``joints``: [(RpyFloatingJoint, JointDampers)] or [(RpyFloatingJoint, JointDampers, R_J (3,3))], their
    implicit share already added (:func:`add_joint_damping`); R_J: the .osim coordinates are the RPY of
    R_J^T R R_J (R: the joint's rotation), the law acts on R_J^T w (menisci; default identity). Connect the plant state with :meth:`connect_state`; the output is
    :meth:`get_output_port`. ``extrapolate`` False (or a continuous plant): w_n alone. The delay starts
    at 0: a run that starts with non-zero joint velocities should :meth:`set_previous_state` first."""

    def __init__(self, builder, plant, joints, name: str = "coordinate_dampers", extrapolate: bool = True):
        nq, nv = plant.num_positions(), plant.num_velocities()
        nx = nq + nv
        self.joints = list(joints)
        self.delay = None
        extrapolate = extrapolate and plant.time_step() > 0
        n_in = 2 * nx if extrapolate else nx
        # select ([roll,] pitch, yaw, w_ext (3)) of each joint from [x_n; x_(n-1)]; roll only with R_J
        self.joints = [tuple(j) if len(j) == 3 else (j[0], j[1], None) for j in self.joints]
        rows = [6 if R_J is not None else 5 for _, _, R_J in self.joints]
        select = np.zeros((sum(rows), n_in))
        scatter = np.zeros((nv, 3 * len(self.joints)))
        outputs, z_all = [], []
        r = 0
        for k, (joint, d, R_J) in enumerate(self.joints):
            if not isinstance(joint, RpyFloatingJoint):
                raise KneeDrakeError(f"knee.coordinate_dampers: joint {joint.name()!r} is not an RpyFloatingJoint")
            q0, v0 = joint.position_start(), joint.velocity_start()
            angles = [0, 1, 2] if R_J is not None else [1, 2]
            for a, i in enumerate(angles):
                select[r + a, q0 + i] = 1.0
            n_a = len(angles)
            for i in range(3):
                select[r + n_a + i, nq + v0 + i] = 2.0 if extrapolate else 1.0
                if extrapolate:
                    select[r + n_a + i, nx + nq + v0 + i] = -1.0
                scatter[v0 + i, 3 * k + i] = 1.0
            r += rows[k]
            z = MakeVectorVariable(rows[k], f"z{k}")
            w_joint = list(z[n_a:])
            if R_J is None:
                p, y = z[0], z[1]
                cp, cy, sy, tp = cos(p), cos(y), sin(y), tan(p)
                w = w_joint
            else:
                # the .osim coordinates' pitch, yaw from M = R_J^T Rz(y) Ry(p) Rx(r) R_J (Drake RPY of M)
                Rj = np.asarray(R_J, float)
                R = _rpy_matrix_symbolic(z[0], z[1], z[2])
                M = [[sum(Rj[a, i] * R[a][b] * Rj[b, j] for a in range(3) for b in range(3) if Rj[a, i] and Rj[b, j])
                      for j in range(3)] for i in range(3)]
                cp = sqrt(M[0][0] * M[0][0] + M[1][0] * M[1][0])
                cy, sy, tp = M[0][0] / cp, M[1][0] / cp, -M[2][0] / cp
                w = [sum(Rj[a, i] * w_joint[a] for a in range(3) if Rj[a, i]) for i in range(3)]  # R_J^T w
            E_inv = [[cy / cp, sy / cp, 0.0], [-sy, cy, 0.0], [cy * tp, sy * tp, 1.0]]
            qdot = [sum(E_inv[a][b] * w[b] for b in range(3)) for a in range(3)]  # rpy rates
            # tau = d w - E^-T C E^-1 w, written out (no numpy object arrays); R_J tau' for a rotated joint
            tau = [d.isotropic * w[b] - sum(E_inv[a][b] * d.rpy[a] * qdot[a] for a in range(3)) for b in range(3)]
            if R_J is not None:
                tau = [sum(Rj[i, a] * tau[a] for a in range(3) if Rj[i, a]) for i in range(3)]
            outputs += tau
            z_all += list(z)
        if extrapolate:
            self.delay = builder.AddNamedSystem(f"{name}_previous_state", DiscreteTimeDelay(plant.time_step(), 1, nx))
            self.mux = builder.AddNamedSystem(f"{name}_input", Multiplexer([nx, nx]))
        self.select = builder.AddNamedSystem(f"{name}_select", MatrixGain(select))
        self.law = builder.AddNamedSystem(name, SymbolicVectorSystem(input=z_all, output=outputs))
        self.scatter = builder.AddNamedSystem(f"{name}_tau", MatrixGain(scatter))
        if extrapolate:
            builder.Connect(self.mux.get_output_port(), self.select.get_input_port())
            builder.Connect(self.delay.get_output_port(), self.mux.get_input_port(1))
        builder.Connect(self.select.get_output_port(), self.law.get_input_port())
        builder.Connect(self.law.get_output_port(), self.scatter.get_input_port())

    def connect_state(self, builder, state_port) -> None:
        """Connect the plant's state output (and its one-step delay)."""
        if self.delay is None:
            builder.Connect(state_port, self.select.get_input_port())
            return
        builder.Connect(state_port, self.mux.get_input_port(0))
        builder.Connect(state_port, self.delay.get_input_port())

    def get_output_port(self):
        """The explicit share, a generalized force (plant.num_velocities(),) N·m on the joints' angular velocities."""
        return self.scatter.get_output_port()

    def set_previous_state(self, root_context, x) -> None:
        """Set the delay's stored previous plant state (e.g. = the initial state, so w_(n-1) = w_n)."""
        if self.delay is not None:
            state = self.delay.GetMyContextFromRoot(root_context).get_mutable_discrete_state(0)
            x = np.asarray(x, float)
            state.SetFromVector(np.tile(x, state.size() // x.size))  # its buffer holds the delayed copies
