"""Meshcat replay of the muscle-driven walk (issue #17 item 3): the full body's bones and every
Lenhart muscle's path drawn as lines (thin cylinders, one per straight piece; a wrap's arc drawn as
the chord between its tangent points) coloured by activation, grey at 0 to red at 1, recorded into
a self-contained offline HTML (``replay.html``, as the knee experiments' replays,
:mod:`knee_drake.build.visualization`).

The replay is built after the run from the logged plant states and activations (the output
sample period, resampled to ``FRAME_PERIOD_S``) on a second copy of the same full body, so the
simulation carries no visualizer. SI inside (m, s)."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, MeshcatVisualizer, MeshcatVisualizerParams, Rgba, Role
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from knee_drake.build.visualization import _rotation_z_to, finish_replay, make_meshcat
from knee_drake.gait.detailed_knee import add_detailed_body
from knee_drake.gait.muscle_walk import MUSCLE_FORCE_INPUTS, MuscleKnee, mapped_muscle_paths, muscle_body_frames
from knee_drake.systems.muscles import MuscleSystem

__all__ = ["RecordingMuscleKnee", "activation_rgba", "muscle_segments", "muscle_walk_replay", "FRAME_PERIOD_S"]

#: Drawn muscle radius (m) and the replay's frame period (s).
MUSCLE_RADIUS_M = 3.0e-3
FRAME_PERIOD_S = 1.0 / 30.0
_GREY = np.array([0.65, 0.65, 0.65, 1.0])
_RED = np.array([0.85, 0.05, 0.05, 1.0])
_HIDDEN_SCALE = [1e-9, 1e-9, 1e-9]
#: Camera (world frame, m): from the right of the body (its -y side, the right leg's), at the
#: initial pelvis position lowered to the knees, so the right leg's muscles fill the view.
CAMERA_OFFSET_M = (0.25, -1.3, 0.0)
CAMERA_TARGET_BELOW_PELVIS_M = 0.45


def activation_rgba(a) -> np.ndarray:
    """Colour (n, 4) of activations ``a`` (clipped to [0, 1]): grey at 0, red at 1, linear."""
    a = np.clip(np.asarray(a, float), 0.0, 1.0)[..., None]
    return (1.0 - a) * _GREY + a * _RED


def muscle_segments(ms: MuscleSystem, plant, plant_context) -> list[np.ndarray]:
    """Per muscle the drawn pieces (n_slots, 2, 3; world, m) at the plant's state: piece i from
    polyline point i to i + 1 (:meth:`MuscleSystem.polylines`), the unused slots of an unwrapped
    path NaN (n_slots = the most points its path can have, minus one)."""
    out = []
    for pts, n_max in zip(ms.polylines(plant, plant_context), ms.max_polyline_points()):
        seg = np.full((n_max - 1, 2, 3), np.nan)
        seg[:len(pts) - 1, 0] = pts[:-1]
        seg[:len(pts) - 1, 1] = pts[1:]
        out.append(seg)
    return out


def _frames(times, n_period):
    """Indices of the logged samples drawn: every sample at least ``n_period`` s after the last drawn."""
    keep, last = [], -np.inf
    for k, t in enumerate(times):
        if t - last >= n_period - 1e-9:
            keep.append(k)
            last = t
    return keep


def muscle_walk_replay(scenario, times, X, activation, frame_period_s: float = FRAME_PERIOD_S,
                       meshcat=None) -> str:
    """The offline Meshcat replay (HTML text) of one muscle-driven walk: ``times`` (s), plant
    states ``X`` (n, nx) and muscle activations ``activation`` (n, n_muscles, the MuscleSystem's
    order) as logged by the run of ``scenario``; frames every ``frame_period_s``."""
    meshcat = meshcat or make_meshcat()
    builder = DiagramBuilder()
    fb = add_detailed_body(builder, scenario, 1.0, MUSCLE_FORCE_INPUTS)
    plant = fb.plant
    MeshcatVisualizer.AddToBuilder(builder, fb.scene_graph, meshcat,
                                   MeshcatVisualizerParams(role=Role.kIllustration, prefix="body"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    fb.init_context(pc)
    ms = MuscleSystem(plant, mapped_muscle_paths(), muscle_body_frames(fb))  # geometry only, not in the diagram
    names = ms.muscle_names
    if activation.shape[1] != len(names):
        raise ValueError(f"muscle replay: {activation.shape[1]} activation columns for {len(names)} muscles")
    n_slots = [n - 1 for n in ms.max_polyline_points()]
    for m, name in enumerate(names):
        for i in range(n_slots[m]):
            meshcat.SetObject(f"muscles/{name}/{i}", Cylinder(MUSCLE_RADIUS_M, 1.0), Rgba(*_GREY))
    meshcat.SetProperty("/Background", "visible", False)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.StartRecording(set_visualizations_while_recording=False)
    nq = plant.num_positions()
    for k in _frames(np.asarray(times, float), frame_period_s):
        t = float(times[k])
        context.SetTime(t)
        plant.SetPositions(pc, X[k, :nq])
        diagram.ForcedPublish(context)
        rgba = activation_rgba(activation[k])
        for m, seg in enumerate(muscle_segments(ms, plant, pc)):
            for i in range(n_slots[m]):
                path = f"muscles/{names[m]}/{i}"
                a, b = seg[i]
                d = b - a
                length = float(np.linalg.norm(d)) if np.all(np.isfinite(d)) else 0.0
                if length < 1e-9:
                    meshcat.SetProperty(path, "scale", _HIDDEN_SCALE, t)
                    continue
                meshcat.SetTransform(path, RigidTransform(_rotation_z_to(d / length), (a + b) / 2), t)
                meshcat.SetProperty(path, "scale", [1.0, 1.0, length], t)
                meshcat.SetProperty(path, "color", list(rgba[m]), t)
    plant.SetPositions(pc, X[0, :nq])
    p = plant.GetBodyByName("pelvis", fb.model).EvalPoseInWorld(pc).translation() - [0.0, 0.0,
                                                                                      CAMERA_TARGET_BELOW_PELVIS_M]
    meshcat.SetCameraPose(list(p + np.asarray(CAMERA_OFFSET_M)), list(p))
    return finish_replay(meshcat)


class RecordingMuscleKnee(MuscleKnee):
    """:class:`MuscleKnee` that keeps its run's logged states and activations for the replay
    (``replay_data`` = (times s, X (n, nx), activations (n, n_muscles)))."""

    replay_data = None

    def results(self, fb, X, times, table, context, joint_power):
        out = super().results(fb, X, times, table, context, joint_power)
        A = self.logs["activation"].FindLog(context).data().T
        self.replay_data = (np.asarray(times, float).copy(), np.asarray(X, float).copy(), np.asarray(A, float).copy())
        return out
