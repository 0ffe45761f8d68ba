"""The scenario's Drake sections, Drake's own config structs embedded as in Drake's
``examples/hardware_sim``: ``plant_config`` (``MultibodyPlantConfig``) and ``simulator_config``
(``SimulatorConfig``), SI, with the project's defaults and schema validation."""

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from knee_drake.config.schema import Problems

#: Largest plant time step (s): the plant is discrete (SAP at 1e-3 s is the tested choice).
MAX_TIME_STEP_S = 0.01


def default_plant_config() -> MultibodyPlantConfig:
    """The scenario's default plant: discrete, 1 ms, SAP, adjacent-body collision filters off."""
    # adjacent_bodies_collision_filters=True (Drake's default) silently removes the
    # femur-tibia contact once a joint connects them (MISSION.md §7).
    return MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap",
                                adjacent_bodies_collision_filters=False)


def default_simulator_config() -> SimulatorConfig:
    """The scenario's default simulator: as fast as possible (no real-time pacing)."""
    return SimulatorConfig(target_realtime_rate=0.0)


def validate_plant_config(p: MultibodyPlantConfig, problems: Problems, key: str = "plant_config") -> None:
    """Schema checks of ``plant_config``: a discrete time step (0, MAX_TIME_STEP_S] s, Drake's
    enum names, and adjacent-body collision filters off."""
    if not (isinstance(p.time_step, (int, float)) and 0 < p.time_step <= MAX_TIME_STEP_S):
        problems.bad(f"{key}.time_step", f"must be > 0 and <= {MAX_TIME_STEP_S:g} s (a discrete "
                                         f"plant; SAP at 1e-3 is the tested choice), got "
                                         f"{p.time_step!r}")
    problems.number(f"{key}.penetration_allowance", p.penetration_allowance, gt=0)
    problems.number(f"{key}.stiction_tolerance", p.stiction_tolerance, gt=0)
    problems.enum(f"{key}.discrete_contact_approximation", p.discrete_contact_approximation,
                  ("sap", "similar", "lagged"))
    problems.enum(f"{key}.contact_model", p.contact_model,
                  ("point", "hydroelastic", "hydroelastic_with_fallback"))
    problems.enum(f"{key}.contact_surface_representation", p.contact_surface_representation,
                  ("polygon", "triangle"))
    if p.adjacent_bodies_collision_filters:
        problems.bad(f"{key}.adjacent_bodies_collision_filters",
                     "must be false: true silently removes the femur-tibia contact once a joint "
                     "connects them")


def validate_simulator_config(sc: SimulatorConfig, problems: Problems, key: str = "simulator_config") -> None:
    """Schema checks of ``simulator_config``: a known integration scheme; step s, accuracy,
    real-time rate and start time s in range."""
    problems.enum(f"{key}.integration_scheme", sc.integration_scheme, list(GetIntegrationSchemes()))
    problems.number(f"{key}.max_step_size", sc.max_step_size, gt=0)
    problems.number(f"{key}.accuracy", sc.accuracy, gt=0)
    problems.number(f"{key}.target_realtime_rate", sc.target_realtime_rate, ge=0)
    problems.number(f"{key}.start_time", sc.start_time, ge=0)
