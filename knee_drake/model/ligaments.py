"""The ligament force law (thesis Eq. 3.2; Wismans/Blankevoort, OpenSim ``Blankevoort1991Ligament``
with transition strain 2·eps1) as pure vectorised numpy functions, SI units (m, N, s)::

    eps = (L - L0) / L0
    F = 0                          for eps <= 0
    F = K1 (L - L0)^2              for 0 < eps <= 2 eps1
    F = K2 (L - (1 + eps1) L0)     for eps > 2 eps1,   K2 = 4 K1 eps1 L0 (C1 continuity)

The ligament model is in three layers (docs/architecture.md): this law; the element sets
(:mod:`knee_drake.model.ligament_set`), surgery edits (:mod:`knee_drake.model.ligament_edits`) and
the one resolve order (:mod:`knee_drake.model.ligament_resolve`); the Drake system
(:mod:`knee_drake.systems.ligaments`). The law moves to ``knee_drake/laws/ligament.py`` with the
compiled kernel (branch ``speed``).
"""

import numpy as np

__all__ = [
    "DEFAULT_EPS1",
    "blankevoort_force",
    "blankevoort_energy",
    "strain",
    "k1_from_k2",
    "k2_from_k1",
    "k2_from_linear_stiffness",
    "damping_force",
]

DEFAULT_EPS1 = 0.03

# ---------------------------------------------------------------------------
# Pure force law (vectorised numpy)
# ---------------------------------------------------------------------------


def strain(length_m, slack_length_m):
    """Engineering strain (L - L0)/L0 (dimensionless); broadcasts over arrays."""
    length = np.asarray(length_m, dtype=float)
    slack = np.asarray(slack_length_m, dtype=float)
    return (length - slack) / slack


def _as_arrays(*values):
    """The law's arguments as float arrays (they broadcast against each other)."""
    return tuple(np.asarray(v, dtype=float) for v in values)


def blankevoort_force(length_m, slack_length_m, k1_N_per_m2, k2_N_per_m, eps1=DEFAULT_EPS1):
    """Elastic tension (N) of Eq. 3.2 for bundle length(s) ``length_m`` (m).

    ``k1_N_per_m2`` is K1 (N/m²) of the toe region, ``k2_N_per_m`` is K2 (N/m) of the
    linear region, ``eps1`` half the transition strain. Zero in compression/slack.
    All arguments broadcast; returns a float for scalar input, else an array.
    """
    length, slack, k1, k2, eps1 = _as_arrays(length_m, slack_length_m, k1_N_per_m2, k2_N_per_m, eps1)
    stretch = length - slack
    eps = stretch / slack
    toe = k1 * stretch**2
    linear = k2 * (length - (1.0 + eps1) * slack)
    force = np.where(eps <= 0.0, 0.0, np.where(eps <= 2.0 * eps1, toe, linear))
    return force[()] if force.ndim == 0 else force


def blankevoort_energy(length_m, slack_length_m, k1_N_per_m2, k2_N_per_m, eps1=DEFAULT_EPS1):
    """Elastic strain energy (J) stored in a bundle at length(s) ``length_m``: the integral of
    :func:`blankevoort_force` from the slack length L0 to L::

        E = 0                                                   eps <= 0
        E = K1 (L - L0)^3 / 3                                   0 < eps <= 2 eps1
        E = K1 (2 eps1 L0)^3 / 3
            + K2/2 [(L - (1 + eps1) L0)^2 - (eps1 L0)^2]        eps > 2 eps1

    Same arguments and broadcasting as :func:`blankevoort_force`; C1 where K2 = 4 K1 eps1 L0."""
    length, slack, k1, k2, eps1 = _as_arrays(length_m, slack_length_m, k1_N_per_m2, k2_N_per_m, eps1)
    stretch = length - slack
    eps = stretch / slack
    toe_end = 2.0 * eps1 * slack
    toe = k1 * np.clip(stretch, 0.0, None) ** 3 / 3.0
    linear = (k1 * toe_end**3 / 3.0
              + 0.5 * k2 * ((length - (1.0 + eps1) * slack) ** 2 - (eps1 * slack) ** 2))
    energy = np.where(eps <= 0.0, 0.0, np.where(eps <= 2.0 * eps1, toe, linear))
    return energy[()] if energy.ndim == 0 else energy


def k1_from_k2(k2_N_per_m, slack_length_m, eps1=DEFAULT_EPS1):
    """K1 (N/m²) making the law C1-continuous: K1 = K2 / (4 eps1 L0)."""
    return np.asarray(k2_N_per_m, float) / (4.0 * eps1 * np.asarray(slack_length_m, float))


def k2_from_k1(k1_N_per_m2, slack_length_m, eps1=DEFAULT_EPS1):
    """K2 (N/m) from K1 (N/m²): K2 = 4 K1 eps1 L0."""
    return 4.0 * np.asarray(k1_N_per_m2, float) * eps1 * np.asarray(slack_length_m, float)


def k2_from_linear_stiffness(k_N_per_strain, slack_length_m):
    """K2 (N/m) from OpenSim's linear stiffness k (N per unit strain): K2 = k / L0."""
    return np.asarray(k_N_per_strain, float) / np.asarray(slack_length_m, float)


def damping_force(strain, lengthening_rate_m_per_s, c_N_s_per_m):
    """Damping tension (N) = c·dL/dt, only while taut (strain > 0) and lengthening.

    Never compressive: zero when slack or shortening.
    """
    eps = np.asarray(strain, dtype=float)
    rate = np.asarray(lengthening_rate_m_per_s, dtype=float)
    c = np.asarray(c_N_s_per_m, dtype=float)
    force = np.where((eps > 0.0) & (rate > 0.0), c * rate, 0.0)
    return force[()] if force.ndim == 0 else force
