"""The muscle-driven walk's Meshcat replay (knee_drake.gait.muscle_replay), built without a browser:
the drawn pieces follow each muscle's path (from its origin point, through a wrap's tangent points,
the drawn length = the path length where nothing wraps, the chord short of the arc where it wraps),
the colours run grey -> red with activation, and the recorded HTML holds every muscle's lines."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate


@pytest.fixture(scope="module")
def body():
    from knee_drake.gait.detailed_knee import add_detailed_body
    from knee_drake.gait.muscle_walk import mapped_muscle_paths, muscle_body_frames
    from knee_drake.systems.muscles import MuscleSystem

    sc = load_and_validate(SCENARIOS_DIR / "gait_muscles.yaml", [])
    fb = add_detailed_body(DiagramBuilder(), sc, 1.0, 2)
    ms = MuscleSystem(fb.plant, mapped_muscle_paths(), muscle_body_frames(fb))
    return sc, fb, ms


def test_drawn_pieces_follow_the_muscle_paths(body):
    from knee_drake.gait.muscle_replay import muscle_segments

    sc, fb, ms = body
    plant = fb.plant
    pc = plant.CreateDefaultContext()
    fb.init_context(pc)
    wrapped_seen = 0
    for flex, hip in ((5.0, 0.0), (60.0, 30.0), (90.0, -10.0)):
        fb.set_coordinates(pc, {"knee_angle_r": -np.radians(flex), "hip_flexion_r": np.radians(hip)})
        segs = muscle_segments(ms, plant, pc)
        _, L = ms._moment_arms_compiled(plant, pc)  # the kernel's lengths at this pose (same wrap hints)
        origins = [p[0] for p in ms.polylines(plant, pc)]
        assert len(segs) == len(ms.muscle_names)
        for m, seg in enumerate(segs):
            ok = np.all(np.isfinite(seg), axis=(1, 2))
            drawn = float(np.sum(np.linalg.norm(seg[ok, 1] - seg[ok, 0], axis=1)))
            np.testing.assert_allclose(seg[0, 0], origins[m], atol=1e-12)
            np.testing.assert_allclose(seg[ok][1:, 0], seg[ok][:-1, 1], atol=1e-12)  # a connected line
            w = ms._cp.m_wrap[m]
            if w >= 0 and ms._cp.seg_wrap[w] >= 0:
                wrapped_seen += 1
                assert drawn <= L[m] + 1e-9, (ms.muscle_names[m], drawn, L[m])  # the chord cuts the arc
                assert drawn > 0.9 * L[m]
            else:
                assert drawn == pytest.approx(L[m], abs=1e-9), ms.muscle_names[m]
    assert wrapped_seen > 10


def test_activation_colours_run_grey_to_red():
    from knee_drake.gait.muscle_replay import activation_rgba

    c = activation_rgba([0.0, 0.5, 1.0, 2.0, -1.0])
    assert c.shape == (5, 4)
    np.testing.assert_allclose(c[0], c[4])  # clipped below
    np.testing.assert_allclose(c[2], c[3])  # clipped above
    assert c[2, 0] > c[1, 0] > c[0, 0] * 0.99 and c[2, 1] < c[1, 1] < c[0, 1]  # redder, less green
    np.testing.assert_allclose(c[0, :3], c[0, 0])  # grey at 0


def test_replay_html_holds_every_muscle(body):
    from knee_drake.gait.muscle_replay import muscle_walk_replay

    sc, fb, ms = body
    plant = fb.plant
    pc = plant.CreateDefaultContext()
    fb.init_context(pc)
    x0 = plant.GetPositionsAndVelocities(pc).copy()
    fb.set_coordinates(pc, {"knee_angle_r": -np.radians(40.0)})
    x1 = plant.GetPositionsAndVelocities(pc).copy()
    n = len(ms.muscle_names)
    html = muscle_walk_replay(sc, np.array([0.0, 0.05]), np.vstack([x0, x1]), np.vstack([np.zeros(n), np.ones(n)]))
    assert "<html" in html[:2000].lower()
    # the scene and its animation are embedded as base64 msgpack commands
    blob = b"".join(base64.b64decode(m) for m in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)",
                                                            html))
    for name in ms.muscle_names:
        assert f"muscles/{name}/0".encode() in blob, name
    assert b"animation" in blob  # the recording (the two frames), not only the last pose
    assert b"body/" in blob  # the bones (MeshcatVisualizer prefix)
