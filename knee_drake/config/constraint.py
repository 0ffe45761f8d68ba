"""The ``constraint`` section (experiment ``constraint_trace``: the M2 mechanism traced by
:mod:`knee_drake.model.constraint_model`) with its schema validation."""

import dataclasses as dc

from knee_drake.config.schema import Problems

#: Mechanism structures (``constraint.reference``).
REFERENCES = ("thesis_4link", "surface_contact", "mesh_isometric", "sancisi2017")
#: Optional 5th constraints (``constraint.fifth_link``): "" = none.
FIFTH_LINKS = ("", "pACL", "pPCL", "dMCL")
CONDYLE_METHODS = ("table_3_1", "envelope")


@dc.dataclass
class ConstraintConfig:
    """M2 constraint-based model: the mechanism traced by ``constraint_trace`` (see
    ``knee_drake.model.constraint_model``)."""

    # thesis_4link: isometric aACL, aPCL, aMCL, dMCL links + minimum energy (the thesis's);
    # surface_contact: aACL, aPCL, aMCL links + Table 3.1 points on the real femoral surface;
    # mesh_isometric / sancisi2017: the thesis's links with fibres isometric along another reference.
    reference: str = "thesis_4link"
    # Condyles traced from the path: table_3_1 (the thesis's) | envelope (plateau-plane envelope).
    condyle_method: str = "table_3_1"
    # Optional 5th link: "" (none) | pACL | pPCL | dMCL (over-constrains: expected to lock).
    fifth_link: str = ""
    max_flexion_deg: float = 90.0
    step_deg: float = 1.0


def validate_constraint(c: ConstraintConfig, problems: Problems, key: str = "constraint") -> None:
    """Schema checks of ``constraint`` (enums; max flexion 10-120 deg, step 0.1-5 deg)."""
    problems.enum(f"{key}.reference", c.reference, REFERENCES)
    problems.enum(f"{key}.fifth_link", c.fifth_link, FIFTH_LINKS)
    problems.enum(f"{key}.condyle_method", c.condyle_method, CONDYLE_METHODS)
    problems.number(f"{key}.max_flexion_deg", c.max_flexion_deg, lo_hi=(10.0, 120.0))
    problems.number(f"{key}.step_deg", c.step_deg, lo_hi=(0.1, 5.0))
