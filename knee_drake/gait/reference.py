"""The reference motion of the tracking runs: subject01's IK on this model's coordinates, the
pelvis translations (vertical from the ground projection, horizontal from stance-foot odometry or
the treadmill belt) and the floor rules the scenario asks for (:mod:`knee_drake.gait.ground`).
SI units (s, m, rad). How the motion is imposed and why: docs/gait.md."""

from __future__ import annotations

import copy

import numpy as np
from pydrake.multibody.plant import MultibodyPlantConfig

from knee_drake.build.fullbody import PELVIS_COORDS
from knee_drake.config.gait import GAIT_FILE_KEYS
from knee_drake.errors import KneeDrakeError
from knee_drake.gait.ground import (FootKinematics, com_forward_rule, com_path_m, ground_rules, metatarsal_head_fraction,
                                    subtalar_level_in_stance, toes_flat_in_stance)
from knee_drake.gait.recording import (WALK_DIR, belt_speed, continuation_for, foot_load_weights, load_ik, recorded_com_forward_m,
                                       recorded_com_height_m, recorded_foot_pitch_deg, recorded_heel_down, recorded_heel_off_s,
                                       recorded_toe_clearance_mm)


def plant_config_for(scenario) -> MultibodyPlantConfig:
    """The scenario's plant config with point contact (foot spheres on the ground plane)."""
    cfg = copy.deepcopy(scenario.plant_config)
    cfg.contact_model = "point"
    return cfg


#: reference_motion results by (gait config, model fingerprint): the tracking and forward stages
#: of every ligament condition compute the same reference (~3 s CPU each on gait_acl).
_REFERENCE_CACHE: dict = {}
_REPORTS = ("last_com_forward", "last_double_support", "last_toes", "last_subtalar")


def _model_key(fb) -> tuple:
    """What the reference depends on in the model: its coordinates, default pose, foot spheres'
    lowest points and centre of mass there, and mass (a ligament condition changes none of them)."""
    plant = fb.plant
    ctx = plant.CreateDefaultContext()
    bottoms = fb.sphere_bottoms_world(ctx)
    return (tuple(fb.coordinates), plant.GetPositions(ctx).tobytes(),
            tuple((k, np.asarray(v, dtype=float).tobytes()) for k, v in sorted(bottoms.items())),
            np.asarray(plant.CalcCenterOfMassPositionInWorld(ctx, [fb.model])).tobytes(), fb.mass_kg(ctx))


def _files_key(cfg) -> tuple:
    """The trial files' (name, modification time, size): a rewritten file is a new reference."""
    out = []
    for k in GAIT_FILE_KEYS:
        path = WALK_DIR / getattr(cfg, k)
        try:
            st = path.stat()
            out.append((str(path), st.st_mtime_ns, st.st_size))
        except OSError:
            out.append((str(path), None, None))
    return tuple(out)


def reference_motion(fb, cfg):
    """Desired coordinates on this model on the IK time grid: (t (n,), Q (n, n_coords)) in the
    model's coordinate order (``fb.coordinates``), rad and m; the pelvis translations relative to
    the model's standing position, the vertical one from the ground projection. Computed once per
    (gait config, model fingerprint); every call returns its own arrays."""
    key = (repr(cfg), _model_key(fb), _files_key(cfg))
    hit = _REFERENCE_CACHE.get(key)
    if hit is None:
        t, Q, span = _reference_motion(fb, cfg)
        hit = (t, Q, span, {r: copy.deepcopy(getattr(reference_motion, r, None)) for r in _REPORTS})
        _REFERENCE_CACHE.clear()  # one entry: a run's conditions share it
        _REFERENCE_CACHE[key] = hit
    t, Q, span, reports = hit
    for r, v in reports.items():
        setattr(reference_motion, r, copy.deepcopy(v))
    return t.copy(), Q.copy(), span


def _reference_motion(fb, cfg):
    t0 = cfg.start_s if cfg.start_s is not None and cfg.start_s >= 0 else None
    table = load_ik(cfg, t_end=(t0 if t0 is not None else 0.0) + cfg.duration_s + 0.05)
    t = table.time
    t0 = t[0] if t0 is None else t0
    t1 = t0 + cfg.duration_s
    if t0 < t[0] - 1e-9 or t1 > t[-1] + 1e-9:
        raise KneeDrakeError(f"gait: start_s + duration_s = [{t0:g}, {t1:g}] s is outside the recorded "
                             f"trial [{t[0]:g}, {t[-1]:g}] s ({table.path}); gait.continuation: periodic "
                             f"continues the recording periodically")
    names = fb.coordinates
    missing = [n for n in names if n not in table]
    if missing:
        raise KneeDrakeError(f"{table.path}: no column for the model coordinates {missing}")
    Q = np.column_stack([table.radians(n) for n in names])
    scale = fb.data["subject01"]["pelvis_translation_scale"]
    itx, ity, itz = (names.index(c) for c in PELVIS_COORDS[:3])
    plant = fb.plant
    ctx = plant.CreateDefaultContext()
    pen = 1e-3 * cfg.ground_penetration_mm
    toes_report = None
    subtalar_report = None
    if cfg.subtalar == "level_in_stance":  # first: the toes rule compares toe and forefoot heights
        subtalar_report = subtalar_level_in_stance(fb, cfg, ctx, t, Q)
    if cfg.toes == "flat_in_stance":
        toes_report = toes_flat_in_stance(fb, cfg, ctx, t, Q)
    # Vertical pelvis translation: lowest foot sphere on the ground (minus the penetration).
    bottoms = []
    kin = FootKinematics(fb)
    for k in range(len(t)):
        Q[k, itx] = Q[k, ity] = Q[k, itz] = 0.0
        kin.set(ctx, Q[k])
        bottoms.append(kin.bottoms_dict(ctx))
        Q[k, ity] = -float(min(p[2] for p in bottoms[-1].values())) - pen  # fb.lowest_sphere_z
    ds_report = None
    if cfg.double_support == "loaded_feet_on_ground":
        clearance = 0.0
        if cfg.swing_clearance == "recorded":
            clearance = 1e-3 * recorded_toe_clearance_mm(cfg)["min_mm"]
        com_target = None
        if cfg.com_height == "recorded_grf":
            com_target = recorded_com_height_m(cfg, t, com_path_m(fb, ctx, names, Q)[:, 2])
        pitch_target = heel_down = None
        if cfg.foot_pitch == "recorded":
            heel_off = recorded_heel_off_s(cfg, metatarsal_head_fraction(fb)) if cfg.heel_off == "cop" else None
            pitch_target = recorded_foot_pitch_deg(cfg, t, heel_off=heel_off)
            heel_down = recorded_heel_down(cfg, t, heel_off) if heel_off is not None else None
        ds_report = ground_rules(fb, cfg, ctx, t, Q, pen, cfg.double_support_smooth_s, clearance,
                                  deflection=cfg.stance_deflection, com_target_m=com_target,
                                  pitch_target_deg=pitch_target,
                                  forefoot_on_floor=cfg.stance_support == "forefoot_on_floor", heel_down=heel_down)
        for k in range(len(t)):  # the odometry's anchors on the corrected poses
            kin.set(ctx, Q[k])
            bottoms[k] = kin.bottoms_dict(ctx)
    if cfg.pelvis_reference == "belt":
        # Treadmill -> overground: the recorded pelvis translation plus the belt's travel.
        belt = belt_speed(cfg)
        Q[:, itx] = scale * (table.radians("pelvis_tx") - np.interp(t0, t, table.radians("pelvis_tx")) + belt * (t - t0))
        Q[:, itz] = scale * (table.radians("pelvis_tz") - np.interp(t0, t, table.radians("pelvis_tz")))
    else:
        # Stance-foot odometry: the pelvis moves so that the loaded feet do not slide. Each foot's
        # anchor is its lowest sphere; the pelvis velocity is minus the anchors' velocities
        # relative to the pelvis, weighted by the recorded vertical GRF of each foot.
        w = foot_load_weights(cfg, t)
        vel = np.zeros((len(t), 3))
        for k in range(len(t) - 1):
            num = np.zeros(3)
            den = 0.0
            for side, wk in (("r", w[k, 0] + w[k + 1, 0]), ("l", w[k, 1] + w[k + 1, 1])):
                keys = [n for n in bottoms[k] if f"_{side}_" in n]
                anchor = min(keys, key=lambda n: bottoms[k][n][2])
                num += wk * (bottoms[k + 1][anchor] - bottoms[k][anchor]) / (t[k + 1] - t[k])
                den += wk
            vel[k] = -num / den if den > 0 else (vel[k - 1] if k else 0.0)
        vel[-1] = vel[-2]
        # Integrate on the IK grid (world x forward, -y lateral = OpenSim +z).
        p = np.zeros((len(t), 3))
        p[1:] = np.cumsum(0.5 * (vel[1:] + vel[:-1]) * np.diff(t)[:, None], axis=0)
        k0 = np.searchsorted(t, t0)
        p -= p[min(k0, len(t) - 1)]
        Q[:, itx] = p[:, 0]
        Q[:, itz] = -p[:, 1]
    fwd_report = None
    if cfg.com_forward == "recorded_grf":
        x_ref = com_path_m(fb, ctx, names, Q)[:, 0]
        fwd_report = com_forward_rule(fb, cfg, ctx, t, Q, recorded_com_forward_m(cfg, t, x_ref),
                                       cfg.double_support_smooth_s)
    reference_motion.last_com_forward = fwd_report
    reference_motion.last_double_support = ds_report
    reference_motion.last_toes = toes_report
    reference_motion.last_subtalar = subtalar_report
    return t, Q, (t0, t1)


def reference_motion_description(cfg) -> dict:
    """What the reference motion is made of: recorded IK window, periodic continuation (if any),
    double-support rule (for the run summaries)."""
    pc = continuation_for(cfg)
    return {"continuation": pc.describe() if pc is not None else "none (recorded IK only)",
            "toes": cfg.toes, "toes_report": getattr(reference_motion, "last_toes", None),
            "subtalar": cfg.subtalar, "subtalar_report": getattr(reference_motion, "last_subtalar", None),
            "com_forward": cfg.com_forward, "com_forward_report": getattr(reference_motion, "last_com_forward", None),
            "double_support": cfg.double_support,
            "double_support_report": getattr(reference_motion, "last_double_support", None)}
