"""Test helper: the spherical knee with one Lenhart fibre as its only ligament (wrapped elements
are checked on it by tests/test_wrap_ellipsoid.py and tests/test_wrap_cylinder.py)."""


def single_fibre_knee(fibre: str, wrapping: str, joint_angles_rad):
    """(knee, plant context, ligament context, diagram — keep it while using the contexts): the ``lenhart_fibres`` knee with every fibre but
    ``fibre`` (e.g. "MCLs1") removed, ``wrapping`` as knee.ligaments.wrapping, and the knee joint at
    ``joint_angles_rad`` = [internal rotation, adduction, flexion] (knee_drake.model.kinematics order)."""
    from pydrake.systems.framework import DiagramBuilder

    from knee_drake.data.anatomy import load_anatomy
    from knee_drake.build.knee import add_knee
    from knee_drake.model.ligament_edits import LigamentEdit
    from knee_drake.model.ligament_set import ligament_set
    from knee_drake.app.scenarios import load_scenario

    s = load_scenario("scenarios/passive_flexion_fibres.yaml", [f"knee.ligaments.wrapping={wrapping}"])
    fibres, _ = ligament_set(load_anatomy(s.knee.anatomy), "lenhart_fibres")
    s.knee.ligaments.edits = [LigamentEdit(bundle=b.name, remove=True) for b in fibres if b.name != fibre]
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    plant_ctx = knee.plant.GetMyContextFromRoot(ctx)
    knee.joint.set_angles(plant_ctx, list(joint_angles_rad))
    assert knee.ligaments.bundle_names == [fibre]
    return knee, plant_ctx, knee.ligaments.GetMyContextFromRoot(ctx), diagram
