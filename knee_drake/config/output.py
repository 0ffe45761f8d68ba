"""The ``output`` (what the run folder receives) and ``health`` (run-time monitor limits)
sections with their schema validation."""

import dataclasses as dc

from knee_drake.config.schema import Problems


@dc.dataclass
class OutputConfig:
    """What the run folder receives."""

    # Period of the logged time series (s).
    sample_period_s: float = 0.01
    # Record a self-contained Meshcat replay (replay.html).
    meshcat_html: bool = False
    plots: bool = True


@dc.dataclass
class HealthConfig:
    """Limits of the run-time health monitors (``knee_drake.build.simulation.HealthLimits``); a run
    whose monitor trips stops with STATUS ``FAILED: monitor '<name>': ...`` and keeps its
    partial time series."""

    # Monitor 'penetration': deepest allowed condyle-plateau penetration (mm).
    max_penetration_mm: float = 2.0
    # Monitor 'ligament_strain': largest allowed bundle strain (rupture; dimensionless); the
    # meniscal ligaments (knee.menisci) are not checked (see monitor 'meniscus').
    max_strain: float = 0.25
    # Monitor 'separation': largest tibia-origin distance from the femur's (mm; dislocation).
    max_separation_mm: float = 60.0
    # Monitor 'energy_growth': allowed rise (J) of the knee's mechanical energy while no
    # external work is done (flexion driver free, no extra loads); null disables it.
    energy_growth_J: float | None = 0.5
    # Monitor 'meniscus' (knee.menisci): a meniscus centre farther than this from its settled
    # position on the tibia has been squeezed out of its compartment (mm; the normal excursion
    # in weight-bearing flexion is <~10 mm, Vedi et al. 1999) ...
    max_meniscus_displacement_mm: float = 15.0
    # ... and one faster than this relative to the tibia is flying off (m/s).
    max_meniscus_speed_m_per_s: float = 1.0


def validate_output(o: OutputConfig, problems: Problems, key: str = "output") -> None:
    """Schema checks of ``output``: sample period s > 0."""
    problems.number(f"{key}.sample_period_s", o.sample_period_s, gt=0)


def validate_health(h: HealthConfig, problems: Problems, key: str = "health") -> None:
    """Schema checks of ``health``: every limit > 0 (mm, strain, mm, mm, m/s, J)."""
    problems.number(f"{key}.max_penetration_mm", h.max_penetration_mm, gt=0)
    problems.number(f"{key}.max_strain", h.max_strain, gt=0)
    problems.number(f"{key}.max_separation_mm", h.max_separation_mm, gt=0)
    problems.number(f"{key}.max_meniscus_displacement_mm", h.max_meniscus_displacement_mm, gt=0)
    problems.number(f"{key}.max_meniscus_speed_m_per_s", h.max_meniscus_speed_m_per_s, gt=0)
    if h.energy_growth_J is not None:
        problems.number(f"{key}.energy_growth_J", h.energy_growth_J, gt=0)
