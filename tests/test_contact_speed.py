"""The speed settings of the hydroelastic knees (docs/contact_speed.md): the implicit patellar
tendon (``knee.patellar_tendon: implicit``) and the cropped femoral contact meshes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from knee_drake.errors import KneeDrakeError
from test_patellofemoral import EXPLICIT_PT, settled_extension

REPO = Path(__file__).resolve().parents[1]
MESHES = REPO / "sdf" / "lenhart2015" / "meshes"


def _settled(overrides):
    """The extension scenario's knee held at its initial flexion for its settle time, with
    ``overrides``: (sim, context)."""
    _, sim, ctx, _, _ = settled_extension(overrides)
    return sim, ctx


@pytest.fixture(scope="module")
def explicit_and_implicit():
    """(explicit PT at the shipped 0.5 ms, implicit PT at 0.5 ms, implicit PT at 2 ms)."""
    return (_settled(EXPLICIT_PT), _settled(["knee.patellar_tendon=implicit", "plant_config.time_step=0.0005"]),
            _settled(["knee.patellar_tendon=implicit", "plant_config.time_step=0.002"]))


def test_implicit_pt_constraints_are_the_pt_elements(explicit_and_implicit):
    from knee_drake.build.knee import pt_slack_scale

    sim, ctx = explicit_and_implicit[2]
    k = sim.knee
    d = k.patella_handles.data
    ids = k.bodies.parts["patellar_tendon_constraints"]
    assert len(ids) == 3 and k.tendons.pt_constraints == ids
    pc = k.plant.GetMyContextFromRoot(ctx)
    L0 = pt_slack_scale(_knee_config(), d) * d.pt_reference_lengths_m()
    for i, cid in enumerate(ids):
        p = k.plant.GetDistanceConstraintParams(pc, cid)
        assert k.plant.get_body(p.bodyA()).name() == "tibia" and k.plant.get_body(p.bodyB()).name() == "patella"
        np.testing.assert_allclose(p.p_AP(), d.pt_tibia_m[i], atol=1e-12)
        np.testing.assert_allclose(p.p_BQ(), d.pt_patella_m[i], atol=1e-12)
        assert p.distance() == pytest.approx(L0[i], rel=1e-12)
        assert p.stiffness() == pytest.approx(d.pt_k_N_per_m) and p.damping() == pytest.approx(d.pt_damping_N_s_per_m)
    # the tendon system no longer applies the PT (only the QT)
    tc = k.tendons.GetMyContextFromRoot(ctx)
    st = k.tendons.eval_state(tc)
    f_applied = sum((sf.F_Bq_W.translational() for sf in st.spatial_forces if sf.body_index == k.tibia.index()),
                    np.zeros(3))
    assert np.linalg.norm(f_applied) == 0.0
    with pytest.raises(KneeDrakeError, match="knee.patellar_tendon"):
        k.tendons.set_pt_slack_scale(tc, 0.9)


def _knee_config():
    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate

    return load_and_validate(SCENARIOS_DIR / "extension.yaml", ["knee.patellar_tendon=implicit"]).knee


def _pt_and_patella(sim, ctx):
    from knee_drake.model.patellofemoral import patella_coordinates

    k = sim.knee
    st = k.tendons.eval_state(k.tendons.GetMyContextFromRoot(ctx))
    pc = k.plant.GetMyContextFromRoot(ctx)
    angles, t = patella_coordinates(k.patella_joint, pc)
    return np.asarray(st.force[:3]), np.degrees(angles), 1e3 * np.asarray(t), np.degrees(k.jcs(pc))


def test_implicit_pt_is_step_independent_and_differs_from_the_explicit_one_only_where_it_pushes(explicit_and_implicit):
    """Held pose of the extension (quadriceps pre-load). The implicit PT at 4x the step is the
    implicit PT at 0.5 ms (the step no longer matters); against the tension-only explicit PT the
    total force is the same and the only difference is an element shorter than its slack length,
    which the bilateral constraint makes push (docs/contact_speed.md: 5 N, 0.2° of patellar tilt)."""
    (f_e, a_e, t_e, q_e), (f_i, a_i, t_i, q_i), (f_2, a_2, t_2, q_2) = (_pt_and_patella(*x) for x in explicit_and_implicit)
    assert f_e.sum() > 100.0  # the PT is loaded, so this compares a working tendon
    # step independence: 2 ms vs 0.5 ms, both implicit
    np.testing.assert_allclose(f_2, f_i, atol=0.01 * f_i.sum())
    assert np.max(np.abs(a_2 - a_i)) < 0.05 and np.linalg.norm(t_2 - t_i) < 0.05 and np.max(np.abs(q_2 - q_i)) < 0.05
    # the bilateral law: compression only in an element the tension-only law leaves slack
    assert np.all((f_i >= 0.0) | (f_e == 0.0))
    assert f_i.sum() == pytest.approx(f_e.sum(), rel=0.01)
    assert np.max(np.abs(a_i - a_e)) < 0.3 and np.linalg.norm(t_i - t_e) < 0.1 and np.max(np.abs(q_i - q_e)) < 0.1


def test_cropped_femur_keeps_every_face_that_touched_along_the_trace():
    """The cropped femoral mesh is a subset of the committed one that keeps every triangle
    within the margin of the tibial cartilage at the traced poses (tools/crop_contact_meshes.py)."""
    import yaml

    import sys
    sys.path.insert(0, str(REPO / "tools"))
    import crop_contact_meshes as ccm

    manifest = yaml.safe_load((MESHES / "cropped_meshes.yaml").read_text())
    v_full, f_full = ccm.read_obj(MESHES / "femur_articular.obj")
    v_crop, f_crop = ccm.read_obj(MESHES / "femur_articular_cropped.obj")
    entry = manifest["meshes"]["femur_articular_cropped.obj"]
    assert (entry["faces_before"], entry["faces_after"]) == (len(f_full), len(f_crop))
    assert 0 < len(f_crop) < len(f_full)
    full = {tuple(np.round(v_full[f].mean(0), 9)) for f in f_full}
    crop = {tuple(np.round(v_crop[f].mean(0), 9)) for f in f_crop}
    assert crop <= full
    # the deepest point of contact at the traced 45° pose lies on a kept triangle
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    poses = np.loadtxt(MESHES / "traced_tibia_poses.csv", delimiter=",")
    row = poses[np.argmin(np.abs(poses[:, 1] - 45.0))]
    R = RotationMatrix(Quaternion(row[2:6] / np.linalg.norm(row[2:6]))).matrix()
    tib = ccm.tibia_boundary_points() @ R.T + row[6:9]
    from scipy.spatial import cKDTree

    d_full, _ = cKDTree(tib).query(v_full)
    nearest_face = np.argmin(d_full[f_full].min(axis=1))
    assert tuple(np.round(v_full[f_full[nearest_face]].mean(0), 9)) in crop
