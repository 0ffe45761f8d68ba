"""Health check 'patella_seat' of a walk with the detailed knee's patella (issue 17; docs/gait.md
"Round 7"): the patella has left the trochlear groove when the patellar tendon pulls hard and
the patellofemoral contact carries (almost) nothing.

Why this rule: a seated patella is held by the PF contact against the resultant of the patellar
tendon and the quadriceps lines, so the contact grows with the tendon force. In every completed
muscle walk logged so far (gait_muscles intact, bundles and fibres, marker and CoP heel-off)
PF contact / PT >= 0.48 whenever PT > 300 N; where the walk failed (heel_off: cop) the contact
was 0-1 N under 2.7-3.1 kN of PT for 100 ms before the contact solver gave up ("factorization
not ready") half a second later. With the limits below the check stops such a run at its cause,
with a message naming it, and is ten times away from every completed walk.
"""

from __future__ import annotations

import math

import numpy as np

#: The check looks only when the patellar tendon (its elements' summed tension) exceeds this (N).
PATELLA_SEAT_MIN_TENDON_N = 1000.0
#: ... and fails when the PF contact force is below this fraction of that tension.
PATELLA_SEAT_MIN_CONTACT_RATIO = 0.05


def patella_seat_failure(pf_contact_N: float, patellar_tendon_N: float, t_s: float,
                         min_tendon_N: float = PATELLA_SEAT_MIN_TENDON_N,
                         min_ratio: float = PATELLA_SEAT_MIN_CONTACT_RATIO) -> str | None:
    """The 'patella_seat' message if the patella has left the groove at time ``t_s`` (s): the
    patellar tendon pulls more than ``min_tendon_N`` (N) while the PF contact force
    ``pf_contact_N`` (N) is below ``min_ratio`` of it; else None. A non-finite force fails."""
    f, pt = float(pf_contact_N), float(patellar_tendon_N)
    if not (math.isfinite(f) and math.isfinite(pt)):
        return f"monitor 'patella_seat': non-finite PF contact ({f}) or patellar tendon ({pt}) force at t = {t_s:.4f} s"
    if pt > min_tendon_N and f < min_ratio * pt:
        return (f"monitor 'patella_seat': the patella left the trochlear groove at t = {t_s:.4f} s: "
                f"PF contact {f:.0f} N under a patellar tendon force of {pt:.0f} N (a seated patella "
                f"carries >= {min_ratio:.0%} of it when the tendon pulls > {min_tendon_N:.0f} N; "
                f"docs/gait.md 'Round 7')")
    return None


def patella_seat_check(fb):
    """``check(root_context) -> str | None`` (:func:`patella_seat_failure` on the knee's contact
    reporter and tendon outputs), or None when ``fb``'s knee has no patella."""
    from knee_drake.model.patellofemoral import QT_NAMES
    from knee_drake.systems.contact import COMPARTMENTS, PER_COMPARTMENT

    knee = getattr(fb, "knee", None)
    if knee is None or getattr(knee, "patella", None) is None or getattr(knee, "tendons", None) is None:
        return None
    reporter, tendons = knee.contact_reporter, knee.tendons
    i_pf = COMPARTMENTS.index("patellofemoral") * PER_COMPARTMENT
    # the patellar tendon's elements (the thesis's 3 or Lenhart's PT1-6), not the quadriceps tendon's
    pt_rows = np.array([n not in QT_NAMES for n in tendons.names], bool)

    def check(root_context):
        c = reporter.get_output_port().Eval(reporter.GetMyContextFromRoot(root_context))
        tf = np.asarray(tendons.GetOutputPort("force").Eval(tendons.GetMyContextFromRoot(root_context)))
        pt = float(np.sum(tf[pt_rows]))
        return patella_seat_failure(float(c[i_pf]), pt, root_context.get_time())

    return check
