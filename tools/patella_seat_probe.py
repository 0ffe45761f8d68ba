"""The patella's seat in the muscle walk (issue 17; docs/gait.md "Round 7"): what pushes it out of
the groove, which restraint is missing.

    python tools/patella_seat_probe.py SCENARIO --out PREFIX [--set key=value ...]
        [--partner lenhart_cartilage] [--period 0.002]

Runs ``benchmarks/gait_events.py`` (the scenario's intact condition, events, the state every
10 ms) with one more log, every ``--period`` s: the forces on the patella by element group, in
the knee's femur frame (x anterior, y superior, z lateral for the right knee; N, m):
PF contact (hydroelastic, force on the patella, its centroid, the area-weighted face normal
pointing into the patella, the contact area), the quadriceps lines (the muscles ending on the
patella), the patellar tendon, the PF ligaments (``knee.patellofemoral_ligaments``), and each
group's moment about the patella origin; the patella origin and its rotation (femur frame).
Columns ``seat_*`` in PREFIX.npz beside gait_events' own.

``--partner lenhart_cartilage`` (a probe only, until a knee option exists): the patella touches
Lenhart's whole femoral cartilage (the .osim's pf_contact partner, sdf/lenhart2015/meshes) instead
of our trochlea layer, as ``tools/jam_audit_sensitivity.py patch_patella_partner`` does for the
knee-alone rigs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

GROUPS = ("contact", "quadriceps", "pt", "pfl")
COLUMNS = ([f"seat_contact_{c}_N" for c in "xyz"] + [f"seat_contact_centre_{c}_m" for c in "xyz"]
           + [f"seat_contact_normal_{c}" for c in "xyz"] + ["seat_contact_area_m2"]
           + [f"seat_{g}_{c}_N" for g in GROUPS[1:] for c in "xyz"]
           + [f"seat_{g}_moment_{c}_N_m" for g in GROUPS for c in "xyz"]
           + [f"seat_patella_origin_{c}_m" for c in "xyz"] + [f"seat_patella_rotvec_{c}_rad" for c in "xyz"])


def patella_seat_system(plant, knee, n_lists):
    """LeafSystem: inputs contact_results, body_poses, then ``n_lists`` spatial-force lists
    (quadriceps muscles, tendons, PF ligaments; None entries are skipped); output the
    :data:`COLUMNS` vector."""
    from pydrake.common.value import AbstractValue
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.plant import ContactResults, ExternallyAppliedSpatialForce
    from pydrake.systems.framework import BasicVector, LeafSystem

    ip, ifem = knee.patella.index(), knee.femur.index()
    pat_geoms = set(plant.GetCollisionGeometriesForBody(knee.patella))

    class PatellaSeat(LeafSystem):
        def __init__(self):
            super().__init__()
            self.cr = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
            self.poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
            self.lists = [self.DeclareAbstractInputPort(f"forces{i}", AbstractValue.Make([ExternallyAppliedSpatialForce()]))
                          for i in range(n_lists)]
            self.DeclareVectorOutputPort("seat", BasicVector(len(COLUMNS)), self.calc)

        def calc(self, context, output):
            poses = self.poses.Eval(context)
            X_WP, X_WF = poses[int(ip)], poses[int(ifem)]
            R_FW = X_WF.rotation().inverse()
            p_WPo = X_WP.translation()
            out = np.zeros(len(COLUMNS))
            # contact
            f_c, m_c = np.zeros(3), np.zeros(3)
            centre, normal, area = np.zeros(3), np.zeros(3), 0.0
            res = self.cr.Eval(context)
            for i in range(res.num_hydroelastic_contacts()):
                info = res.hydroelastic_contact_info(i)
                s = info.contact_surface()
                if s.id_M() in pat_geoms or s.id_N() in pat_geoms:
                    F = info.F_Ac_W()  # on the body of geometry M, at the centroid
                    sign = 1.0 if s.id_M() in pat_geoms else -1.0
                    f = sign * F.translational()
                    c = s.centroid()
                    m_c += sign * F.rotational() + np.cross(c - p_WPo, f)
                    f_c += f
                    n = np.zeros(3)
                    for k in range(s.num_faces()):
                        n += s.area(k) * s.face_normal(k)  # out of N into M
                    a = s.total_area()
                    normal += sign * n
                    centre += a * c
                    area += a
            for i in range(res.num_point_pair_contacts()):
                info = res.point_pair_contact_info(i)
                if int(info.bodyA_index()) == int(ip) or int(info.bodyB_index()) == int(ip):
                    sign = 1.0 if int(info.bodyB_index()) == int(ip) else -1.0  # f_Bc_W is on B
                    f = sign * info.contact_force()
                    f_c += f
                    m_c += np.cross(info.contact_point() - p_WPo, f)
            out[0:3] = R_FW @ f_c
            if area > 0:
                out[3:6] = X_WF.inverse() @ (centre / area)
                nn = np.linalg.norm(normal)
                out[6:9] = R_FW @ (normal / nn if nn > 0 else normal)
            out[9] = area
            moments = [m_c]
            for g, port in zip(GROUPS[1:], self.lists):
                f, m = np.zeros(3), np.zeros(3)
                for e in port.Eval(context):
                    if int(e.body_index) != int(ip):
                        continue
                    fw = e.F_Bq_W.translational()
                    p_Wq = X_WP @ np.asarray(e.p_BoBq_B)
                    f += fw
                    m += e.F_Bq_W.rotational() + np.cross(p_Wq - p_WPo, fw)
                j = 10 + 3 * GROUPS[1:].index(g)
                out[j:j + 3] = R_FW @ f
                moments.append(m)
            for k, m in enumerate(moments):
                out[19 + 3 * k:22 + 3 * k] = R_FW @ m
            X_FP = X_WF.inverse() @ X_WP
            out[31:34] = X_FP.translation()
            aa = X_FP.rotation().ToAngleAxis()
            out[34:37] = aa.axis() * aa.angle()
            output.SetFromVector(out)

    return PatellaSeat()


def seat_instrument(inner, period_s):
    """A run_tracking instrument: ``inner``'s logs plus the patella seat log."""
    def instrument(builder, fb, info):
        from pydrake.systems.primitives import LogVectorOutput

        logs = inner(builder, fb, info) if inner is not None else {}
        plant, knee = fb.plant, fb.knee
        sources = [builder.GetSubsystemByName("muscles").GetOutputPort("spatial_forces"),
                   knee.tendons.GetOutputPort("spatial_forces")]
        pfl = knee.systems.get("patellofemoral_ligaments")
        if pfl is not None:
            sources.append(pfl.GetOutputPort("spatial_forces"))
        seat = builder.AddNamedSystem("patella_seat", patella_seat_system(plant, knee, len(sources)))
        builder.Connect(plant.get_contact_results_output_port(), seat.GetInputPort("contact_results"))
        builder.Connect(plant.get_body_poses_output_port(), seat.GetInputPort("body_poses"))
        for i, port in enumerate(sources):
            builder.Connect(port, seat.GetInputPort(f"forces{i}"))
        logs["patella_seat"] = (LogVectorOutput(seat.get_output_port(0), builder, period_s), list(COLUMNS))
        return logs
    return instrument


def patch_lenhart_cartilage() -> None:
    """Probe: the gait knee's patella touches Lenhart's whole femoral cartilage, not the trochlea."""
    from pydrake.geometry import (AddContactMaterial, AddRigidHydroelasticProperties, CollisionFilterDeclaration,
                                  GeometrySet, Mesh, ProximityProperties)
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import CoulombFriction

    import knee_drake.gait.muscle_walk as mw
    from knee_drake.experiments import jam_audit

    obj = jam_audit.lenhart_cartilage_obj(REPO / "sdf" / "lenhart2015" / "meshes" / "lenhart2015-R-femur-cartilage.stl",
                                          Path(tempfile.mkdtemp()) / "lenhart_femur_cartilage.obj")
    original = mw.add_detailed_body
    ids = {}

    def add_body(builder, scenario, gain_scale, n_extra, before_finalize=None):
        def before(plant, model, knee_bodies):
            props = ProximityProperties()
            AddRigidHydroelasticProperties(0.002, props)
            AddContactMaterial(dissipation=1.0, point_stiffness=1e7, friction=CoulombFriction(0.0, 0.0), properties=props)
            ids["id"] = plant.RegisterCollisionGeometry(knee_bodies.femur, RigidTransform(), Mesh(obj),
                                                        "patellofemoral_lenhart_cartilage", props)
            if before_finalize is not None:
                before_finalize(plant, model, knee_bodies)

        fb = original(builder, scenario, gain_scale, n_extra, before_finalize=before)
        knee = fb.knee
        sg = knee.scene_graph
        pat = GeometrySet(fb.plant.GetCollisionGeometriesForBody(knee.patella))
        partner = GeometrySet([ids["id"]])
        every = GeometrySet(list(sg.model_inspector().GetAllGeometryIds()))
        mgr = sg.collision_filter_manager()
        mgr.Apply(CollisionFilterDeclaration().ExcludeBetween(pat, GeometrySet([knee.patella_handles.trochlea_id])))
        mgr.Apply(CollisionFilterDeclaration().ExcludeBetween(partner, every))
        mgr.Apply(CollisionFilterDeclaration().AllowBetween(pat, partner))
        return fb

    mw.add_detailed_body = add_body


def patch_patella_modulus(scale: float) -> None:
    """Probe only (a causality check, never a setting): the patella cartilage's hydroelastic
    modulus times ``scale`` (its pressure field's shape, zero on the whole layer boundary, unchanged)."""
    from pydrake.geometry import RoleAssign

    import knee_drake.gait.muscle_walk as mw

    original = mw.add_detailed_body

    def add_body(builder, scenario, gain_scale, n_extra, before_finalize=None):
        def before(plant, model, knee_bodies):
            sg = builder.GetMutableSubsystemByName("scene_graph")
            patella = knee_bodies.parts["patella"][0].patella
            inspector = sg.model_inspector()
            for gid in plant.GetCollisionGeometriesForBody(patella):
                props = inspector.GetProximityProperties(gid)
                if props is not None and props.HasProperty("hydroelastic", "hydroelastic_modulus"):
                    new = props.__class__(props)
                    e = props.GetProperty("hydroelastic", "hydroelastic_modulus")
                    new.UpdateProperty("hydroelastic", "hydroelastic_modulus", scale * e)
                    sg.AssignRole(plant.get_source_id(), gid, new, RoleAssign.kReplace)
                    print(f"patella geometry {inspector.GetName(gid)}: E_h {e:.4g} -> {scale * e:.4g} Pa", flush=True)
            if before_finalize is not None:
                before_finalize(plant, model, knee_bodies)

        return original(builder, scenario, gain_scale, n_extra, before_finalize=before)

    mw.add_detailed_body = add_body


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--partner", choices=("trochlea", "lenhart_cartilage"), default="trochlea")
    ap.add_argument("--period", type=float, default=0.002)
    ap.add_argument("--patella-modulus-scale", type=float, default=None, help="probe only: see patch_patella_modulus")
    args = ap.parse_args(argv)
    import gait_events

    import knee_drake.gait.detailed_knee as dk
    if args.partner == "lenhart_cartilage":
        patch_lenhart_cartilage()
    if args.patella_modulus_scale is not None:
        patch_patella_modulus(args.patella_modulus_scale)
    dk.knee_loads_instrument = seat_instrument(dk.knee_loads_instrument, args.period)
    sys.argv = [sys.argv[0], args.scenario, "--out", args.out] + [a for s in args.set for a in ("--set", s)]
    gait_events.main()
    return 0


if __name__ == "__main__":
    sys.exit(main())
