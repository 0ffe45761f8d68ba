"""Meshcat drawing systems: the ligament bundles as cylinders coloured by tension (moved here from
:mod:`knee_drake.build.visualization`, which adds them to a diagram; behaviour unchanged)."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

__all__ = ["BUNDLE_RADIUS_M", "FULL_RED_N", "LigamentVisualizer"]

#: Bundle radius drawn (m) and the force (N) at which a bundle is drawn fully red.
BUNDLE_RADIUS_M = 1.2e-3
FULL_RED_N = 150.0


class LigamentVisualizer(LeafSystem):
    """Draws each bundle as a cylinder between its attachments, scaled to its length and coloured
    from grey (slack) to red (``FULL_RED_N``); during a Meshcat recording the poses are recorded."""

    def __init__(self, meshcat: Meshcat, plant, bundles, ligament_system, period_s: float = 1 / 30,
                 prefix: str = "ligaments"):
        super().__init__()
        self._meshcat = meshcat
        self._prefix = prefix
        self._names = [b.name for b in bundles]
        self._ia = [int(plant.GetBodyByName(b.body_a).index()) for b in bundles]
        self._ib = [int(plant.GetBodyByName(b.body_b).index()) for b in bundles]
        self._pa = [np.asarray(b.p_a_m) for b in bundles]
        self._pb = [np.asarray(b.p_b_m) for b in bundles]
        self._force = self.DeclareVectorInputPort("force", len(self._names))
        self._poses = self.DeclareAbstractInputPort("body_poses", ligament_system.GetInputPort("body_poses").Allocate())
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        for name in self._names:
            meshcat.SetObject(f"{prefix}/{name}", Cylinder(BUNDLE_RADIUS_M, 1.0), Rgba(0.7, 0.7, 0.7, 1.0))

    def _publish(self, context):
        poses = self._poses.Eval(context)
        force = self._force.Eval(context)
        t = context.get_time()
        for i, name in enumerate(self._names):
            pa = poses[self._ia[i]].multiply(self._pa[i])
            pb = poses[self._ib[i]].multiply(self._pb[i])
            d = pb - pa
            length = float(np.linalg.norm(d))
            if length < 1e-9:
                continue
            z = d / length
            R = _rotation_z_to(z)
            X = RigidTransform(R, (pa + pb) / 2)
            path = f"{self._prefix}/{name}"
            self._meshcat.SetTransform(path, X, t)
            self._meshcat.SetProperty(path, "scale", [1.0, 1.0, length], t)
            red = min(1.0, max(0.0, force[i] / FULL_RED_N))
            self._meshcat.SetProperty(path, "color", [0.7 + 0.3 * red, 0.7 * (1 - red), 0.7 * (1 - red), 1.0], t)


def _rotation_z_to(z: np.ndarray) -> RotationMatrix:
    """A rotation whose z axis is the unit vector ``z``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RotationMatrix(np.column_stack([x, y, z]))
