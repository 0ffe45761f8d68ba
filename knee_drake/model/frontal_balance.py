"""Frontal-plane moment balance on the tibia: why one tibiofemoral compartment carries more load.

With two condyle contacts, the medial/lateral split follows from the moments of every other load on
the tibia about the axis that lies in the plateau, perpendicular to the line joining the two
centres of pressure (``u`` = y_T × (c_lateral − c_medial), anterior-pointing), through their
midpoint O. If the contact forces act along the tibial long axis and the tibia is in quasi-static
equilibrium::

    F_medial − F_lateral = 2 ΣM / d

with d the distance between the centres of pressure and ΣM the moments of the other loads about
(O, u). For the right knee (+z lateral) a positive moment about the anterior axis turns the distal
tibia medially (a **varus** moment) and loads the medial compartment. Loads counted: the ligament
bundles, the patellar tendon elements, the tibia's weight. What ``split_predicted_N`` leaves of
``split_measured_N`` is the inertia of the swinging tibia, the joint damping, a rig torque if one
holds the knee, and the in-plane components of the inclined plateau contact forces.

Works on logged data (SI in, N·m and N out; the plant is used for body poses only), so it can be
run over a whole exercise after the fact. :mod:`knee_drake.build.equilibrium` gives the same loads as
wrenches at one context (the test cross-checks the two).
"""

from __future__ import annotations

import numpy as np

#: Groups reported in the summary (bundle names as in the anatomy's ligament table).
GROUPS = {"MCL": ("aMCL", "dMCL", "oMCL"), "LCL": ("LCL",), "cruciates": ("aACL", "pACL", "aPCL", "pPCL"),
          "posterior_capsule": ("pCAPm", "pCAPl", "OPL", "APL")}


def _moment_about(u, O, r, F):
    """Moment (N·m) of force F (N, (n,3)) at r (m, (n,3)) about the axis (O, u) ((n,3) each)."""
    return np.einsum("ni,ni->n", u, np.cross(r - O, F))


def tibia_frontal_balance(knee, states, contact, ligament_force_N, tendon_force_N=None) -> dict:
    """Per sample, the frontal moments (N·m, + = varus) on the tibia about (O, u) of: each ligament
    bundle, the patellar tendon (sum of its elements), the tibia's weight; the split they predict
    and the measured one.

    ``states``: (n, nx) plant states; ``contact``: (n, 15) ContactReporter log (per compartment
    |F| N, depth m, CoP world m); ``ligament_force_N``: (n, nb) bundle tensions (N);
    ``tendon_force_N``: (n, 6) tendon tensions (PT first), or None without a patella.
    Returns arrays (n,): ``moment_<bundle>_N_m``, ``moment_PT_N_m``, ``moment_gravity_N_m``,
    ``moment_sum_N_m``, ``cop_distance_mm``, ``split_predicted_N`` (2ΣM/d), ``split_measured_N``
    (F_medial − F_lateral) and, with a patella, ``pt_lateral_offset_mm`` (the PT tibial attachments'
    centroid from O along the contact line, + lateral). NaN where a compartment has no contact."""
    plant = knee.plant
    ctx = plant.CreateDefaultContext()
    nq = plant.num_positions()
    n = len(states)
    g_W = plant.gravity_field().gravity_vector()
    tibia = knee.tibia
    m_tibia = tibia.default_mass()
    com_T = tibia.default_com()
    names = list(knee.ligaments.bundle_names)
    bundles = {b.name: b for b in knee.bundles}
    R_T = np.zeros((n, 3, 3))
    p_T = np.zeros((n, 3))
    R_F = np.zeros((n, 3, 3))
    p_F = np.zeros((n, 3))
    R_P = np.zeros((n, 3, 3))
    p_P = np.zeros((n, 3))
    for i, x in enumerate(states):
        plant.SetPositions(ctx, x[:nq])
        X = tibia.EvalPoseInWorld(ctx)
        R_T[i], p_T[i] = X.rotation().matrix(), X.translation()
        X = knee.femur.EvalPoseInWorld(ctx)
        R_F[i], p_F[i] = X.rotation().matrix(), X.translation()
        if knee.patella is not None:
            X = knee.patella.EvalPoseInWorld(ctx)
            R_P[i], p_P[i] = X.rotation().matrix(), X.translation()

    def on_tibia(p_B):
        return p_T + np.einsum("nij,j->ni", R_T, np.asarray(p_B, float))

    c_med = contact[:, 2:5]
    c_lat = contact[:, 7:10]
    y_T = R_T[:, :, 1]
    line = c_lat - c_med
    line = line - np.einsum("ni,ni->n", line, y_T)[:, None] * y_T  # in the plateau plane
    d = np.linalg.norm(line, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        e_lat = line / d[:, None]
    u = np.cross(y_T, e_lat)
    O = 0.5 * (c_med + c_lat)
    out = {}
    total = np.zeros(n)
    for j, name in enumerate(names):
        b = bundles[name]
        if (b.body_a, b.body_b) != ("femur", "tibia"):  # meniscal ligaments (knee.menisci)
            continue
        r = on_tibia(b.p_b_m)
        other = p_F + np.einsum("nij,j->ni", R_F, b.p_a_m)
        dirn = other - r
        dirn /= np.linalg.norm(dirn, axis=1, keepdims=True)
        m = _moment_about(u, O, r, ligament_force_N[:, j, None] * dirn)
        out[f"moment_{name}_N_m"] = m
        total += m
    if tendon_force_N is not None and knee.patella_handles is not None:
        data = knee.patella_handles.data
        m_pt = np.zeros(n)
        for k in range(3):
            r = on_tibia(data.pt_tibia_m[k])
            other = p_P + np.einsum("nij,j->ni", R_P, data.pt_patella_m[k])
            dirn = other - r
            dirn /= np.linalg.norm(dirn, axis=1, keepdims=True)
            m_pt += _moment_about(u, O, r, tendon_force_N[:, k, None] * dirn)
        out["moment_PT_N_m"] = m_pt
        total += m_pt
        centroid = on_tibia(np.mean(data.pt_tibia_m, axis=0))
        out["pt_lateral_offset_mm"] = 1e3 * np.einsum("ni,ni->n", centroid - O, e_lat)
    m_g = _moment_about(u, O, on_tibia(com_T), np.broadcast_to(m_tibia * g_W, (n, 3)))
    out["moment_gravity_N_m"] = m_g
    total += m_g
    out["moment_sum_N_m"] = total
    out["cop_distance_mm"] = 1e3 * d
    with np.errstate(invalid="ignore", divide="ignore"):
        out["split_predicted_N"] = 2.0 * total / d
    out["split_measured_N"] = contact[:, 0] - contact[:, 5]
    return out


def group_moments(balance: dict) -> dict:
    """Sum the per-bundle moments into :data:`GROUPS` (same shapes, N·m)."""
    out = {}
    for g, members in GROUPS.items():
        cols = [balance[f"moment_{b}_N_m"] for b in members if f"moment_{b}_N_m" in balance]
        if cols:
            out[g] = np.sum(cols, axis=0)
    return out
