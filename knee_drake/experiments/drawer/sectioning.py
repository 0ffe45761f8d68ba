"""The ACL's share of the anterior restraining force by sequential sectioning (Butler, Noyes &
Grood 1980): the displacement-controlled sub-tests' summary per flexion angle. Forces in N,
displacements in mm. The protocol and the measured shares: docs/drawer_findings.md."""

from __future__ import annotations


#: The ACL's share of the anterior restraining force at a fixed anterior drawer displacement,
#: Butler, Noyes & Grood 1980 (J Bone Joint Surg Am 62:259), as quoted in the issue brief
#: (mean over their specimens; the paper reports the 90° and 30° positions).
BUTLER_ACL_SHARE = {30.0: 0.87, 90.0: 0.86}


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
