"""Articular contact law: the thesis's contact law mapped onto Drake (pure functions, SI).

Thesis Eq. 3.3–3.6 (ADAMS IMPACT): ``Fn = k g + STEP(g, 0, 0, dmax, cmax) dg/dt`` with
k = 10 000 N/mm, dmax = 1 mm, cmax = 100 N·s/mm, frictionless. Drake's SAP solver models compliant
point contact as ``Fn = k g + (tau_d k) dg/dt`` (linear Kelvin–Voigt, ``drake:relaxation_time``
tau_d). Beyond dmax the ADAMS damping is the constant cmax, so the equivalent is
``tau_d = cmax / k = 1e5 N·s/m / 1e7 N/m = 0.01 s``. (Below 1 mm of penetration ADAMS ramps the
damping up from zero; SAP's is constant. At the ~0.01–0.03 mm penetrations of these loads the
damping force is negligible either way.)

Measured (tests/test_opensim_export.py): both geometries of a pair carry these k and tau_d, and Drake
combines a pair's stiffnesses in series and sums its relaxation times, so the condyle–plateau pair of
the spherical knee acts with k/2 = 5e6 N/m and c = (2 tau_d)(k/2) = 1e5 N·s/m: the thesis's damping,
half its stiffness (not changed here; benchmarks/opensim_comparison.md).
"""

from __future__ import annotations

import numpy as np

#: ADAMS IMPACT parameters of the thesis (SI).
THESIS_CONTACT_STIFFNESS_N_PER_M = 10_000.0 * 1e3  # 10 000 N/mm
THESIS_CONTACT_DMAX_M = 1e-3  # 1 mm
THESIS_CONTACT_CMAX_N_S_PER_M = 100.0 * 1e3  # 100 N·s/mm


def sap_relaxation_time(stiffness_N_per_m: float = THESIS_CONTACT_STIFFNESS_N_PER_M,
                        damping_N_s_per_m: float = THESIS_CONTACT_CMAX_N_S_PER_M) -> float:
    """Drake SAP relaxation time (s) equivalent to a linear contact damping c at stiffness k."""
    return damping_N_s_per_m / stiffness_N_per_m


def impact_force(penetration_m, rate_m_per_s, k=THESIS_CONTACT_STIFFNESS_N_PER_M,
                 dmax=THESIS_CONTACT_DMAX_M, cmax=THESIS_CONTACT_CMAX_N_S_PER_M):
    """The ADAMS IMPACT normal force (N) of the thesis, for reference and tests.

    ``STEP`` is ADAMS's cubic step from 0 at g=0 to cmax at g=dmax; no force when separated."""
    g = np.asarray(penetration_m, dtype=float)
    s = np.clip(g / dmax, 0.0, 1.0)
    c = cmax * s * s * (3.0 - 2.0 * s)
    return np.where(g > 0.0, k * g + c * np.asarray(rate_m_per_s, dtype=float), 0.0)
