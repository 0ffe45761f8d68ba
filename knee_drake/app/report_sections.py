"""The report's sections: per experiment, its title, introduction and the thesis's figures,
described from the thesis text (Akalan §3-4), each naming our figure that sits beside it
(:mod:`knee_drake.app.report` lays them out). A new experiment needs a section here
(tests/test_report.py checks that every registered experiment has one)."""

from __future__ import annotations

from dataclasses import dataclass

# ---------------------------------------------------------------------------
# The thesis's figures (descriptions written from the thesis text, Akalan §3-4)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ThesisFigure:
    number: str
    caption: str  # the thesis's caption, shortened
    description: str  # what the figure shows and what the thesis concludes from it
    #: Which of our figures sits beside it: ("overlay", kind) drawn by knee_drake.app.report from all
    #: runs of the experiment, or ("run", png stem) from each run folder.
    ours: tuple[str, str] | None = None


@dataclass(frozen=True)
class Section:
    experiment: str
    title: str
    intro: str
    figures: tuple[ThesisFigure, ...] = ()


SECTIONS: tuple[Section, ...] = (
    Section(
        "passive_flexion", "E1/E2 — Passive flexion under gravity, ligament isometry (§3.1–3.2, §4.1)",
        "Supine, femur fixed horizontal, the tibia (6 DOF) falls by gravity from 0° to ~90° "
        "(gravity mode) or is driven slowly (quasi-static mode) with its five other coordinates free. "
        "The thesis reports JCS rotations, the translation of the reference point (tibial attachment of "
        "the pACL) and the medial/lateral contact forces against flexion, for its spherical reference "
        "model (M1) and its constraint-based model (M2).",
        (
            ThesisFigure(
                "3.3", "Relative ligament length during knee flexion (adapted from Abdel-Rahman & Hefzy)",
                "Relative length L/L0 of every bundle of the reference model from 0° to ~120° of passive "
                "flexion, which the thesis says agrees closely with Crowninshield et al. A bundle is called "
                "isometric when its relative length stays within ±0.05 of its reference length; by this "
                "criterion the anterior bundles of the ACL and PCL (aACL, aPCL) and the anterior and deep "
                "MCL (aMCL, dMCL) are isometric — the four tensile constraints (rigid links) of the "
                "constraint-based model.",
                ("run", "relative_length_vs_flexion")),
            ThesisFigure(
                "4.1", "Tibial rotations of the present study (dashed) and Wilson et al. 2000 (solid, grey ranges)",
                "Internal/external rotation and ab/adduction of the tibia against flexion. The tibia rotates "
                "internally as the knee flexes and stays inside the experimental ranges of Wilson et al.; "
                "passive flexion always involves internal rotation, but there is no consistent pattern of "
                "ab- or adduction.",
                ("run", "rotations_vs_flexion")),
            ThesisFigure(
                "4.2 / 4.3", "Medial and lateral contact forces: Abdel-Rahman & Hefzy (4.2) and the present study (4.3)",
                "Fig 4.2: the reference model's medial and lateral tibiofemoral contact forces for external "
                "loads of 60, 100 and 140 N perpendicular to the plateau — the same profile at each load, as "
                "nothing projects the load differently onto the contacts. Fig 4.3: the thesis's model shows "
                "the same behaviour: largest at 0° and decreasing with flexion.",
                ("run", "contact_vs_flexion")),
            ThesisFigure(
                "4.4", "Internal/external rotation and ab/adduction: constraint-based (dashed) vs spherical (solid)",
                "Both models rotate the tibia internally with flexion, peaking at 24° (constraint-based) and "
                "27° (spherical); their ab/adduction curves are similar, with peak adduction −1.2° and "
                "−3.2°. Literature band for the peak internal rotation: 8.5°–37°; ab/adduction: 9° "
                "adduction to 9° abduction.",
                ("overlay", "rotations")),
            ThesisFigure(
                "4.5", "Translations of the reference point: constraint-based (dashed) vs spherical (solid)",
                "Antero/posterior, proximo/distal and medio/lateral translation of the tibial pACL "
                "attachment against flexion, compared with the literature (Wilson, Blankevoort, Li): by 90° it "
                "moves 34.4 mm posterior, 8.7 mm proximal and 4.6 mm medial (bands ~34–39, 6–24 and 2–9 mm).",
                ("overlay", "translations")),
            ThesisFigure(
                "4.6", "Medial (black) and lateral (red) contact forces: constraint-based (dashed) vs spherical (solid)",
                "Both compartments carry less load in the constraint-based model. Its lateral force is higher "
                "than the spherical model's for the first 13° of flexion and lower after; the medial force is "
                "lower throughout. The maximum, 205 N, is at 0° in both models; the constraint-based lateral "
                "contact unloads to zero at 32°.",
                ("overlay", "contact")),
        )),
    Section(
        "constraint_trace", "M2 — The constraint-based model's mechanism and condyles (§3.1, Figs 3.5–3.7)",
        "The thesis's constraint-based model (M2): the isometric fibres of aACL, aPCL, aMCL and dMCL become "
        "rigid links, the mechanism is traced from 0° to 90° of flexion with the remaining freedom decided "
        "by the quasi-static minimum energy of the other bundles and gravity, and the tibial contact points "
        "of Table 3.1 traced in the femur frame give the femoral condyle profiles, sampled by 1 mm spheres "
        "(MISSION.md M2; knee_drake/model/constraint_model.py). The comparison rows are the traced mechanism's "
        "own kinematics against the thesis's constraint-based numbers.",
        (
            ThesisFigure(
                "3.5–3.7 (mechanism)", "Kinematics of the traced constraint mechanism",
                "The motion of the four-link mechanism over 0–90° of flexion: tibial rotations and the "
                "translation of the reference point (tibial pACL attachment), and how far the solved path "
                "is from violating its constraints (largest residual, smallest Jacobian singular value: "
                "distance from locking).",
                ("run", "mechanism_kinematics")),
            ThesisFigure(
                "3.5–3.7 (condyles)", "Femoral condyle profiles generated from the traced motion",
                "The medial and lateral femoral profiles traced by the Table 3.1 tibial contact points (or "
                "the plateau envelope, constraint.condyle_method) along the mechanism's path, and the chain "
                "of 1 mm-spaced spheres that stands for each condyle in the derived knee.",
                ("run", "condyle_profiles")),
        )),
    Section(
        "model_comparison", "M1 vs M2 (vs mesh) — Spherical and constraint-based knee in passive flexion, "
        "and the default-knee decision (§4.1, Figs 4.4–4.6)",
        "The same quasi-static passive flexion 0→90° on each tibiofemoral variant of comparison.articular, "
        "every model on one plot per quantity, beside the thesis's numbers and the constraint mechanism's "
        "own trace. constraint_comparison is the thesis's comparison (spherical vs constraint-based); "
        "default_knee_decision adds the mesh-contact knee and is the measurement that chooses the default "
        "knee of the other experiments (docs/default_knee.md).",
        (
            ThesisFigure(
                "4.4", "Internal/external rotation and ab/adduction: constraint-based (dashed) vs spherical (solid)",
                "Both models rotate the tibia internally with flexion, peaking at 24° (constraint-based) and "
                "27° (spherical); peak adduction −1.2° and −3.2°. Literature band for the peak internal "
                "rotation: 8.5°–37°; ab/adduction: 9° adduction to 9° abduction.",
                ("run", "fig4_4_rotations")),
            ThesisFigure(
                "4.5", "Translations of the reference point: constraint-based (dashed) vs spherical (solid)",
                "Antero/posterior, proximo/distal and medio/lateral translation of the tibial pACL attachment: "
                "by 90° it moves 34.4 mm posterior, 8.7 mm proximal and 4.6 mm medial (bands ~34–39, 6–24 "
                "and 2–9 mm).",
                ("run", "fig4_5_translations")),
            ThesisFigure(
                "4.6", "Medial and lateral contact forces: constraint-based (dashed) vs spherical (solid)",
                "Both compartments carry less load in the constraint-based model; the maximum, 205 N, is at 0° "
                "in both models; the constraint-based lateral contact unloads to zero at 32°.",
                ("run", "fig4_6_contact")),
        )),
    Section(
        "drawer", "E4/E5 — Anterior drawer test, intact and ACL-deficient (§3.3.2.1, §4.3)",
        "A 100 N anterior force at the tibial tuberosity (~5 cm below the plateau), the foot restrained, at "
        "0, 30, 60 and 90° of flexion; intact and with the ACL (aACL + pACL) removed; the result is the "
        "anterior translation of the reference point. E5 adds an internal or external rotational load on "
        "the tibia at 90° before the anterior force.",
        (
            ThesisFigure(
                "4.12 / 4.13", "Anterior displacement of the tibia in the drawer test vs the literature: intact "
                "knee (4.12, red spheres) and ACL-deficient knee (4.13, blue spheres)",
                "Fig 4.12: anterior translation of the reference point under 100 N at 0/30/60/90° — 0.9 / 3.2 / "
                "2.9 / 2.1 mm for the intact knee, agreeing with the in-vitro data drawn as vertical ranges and "
                "solid lines: laxity is greatest near 30° (the Lachman position) and about 3 mm at most. "
                "Fig 4.13: with aACL and pACL removed, 5.1 / 9.0 / 7.3 / 8.1 mm — larger at every angle, as in "
                "vitro, where removing the ACL adds up to ~7 mm of anterior translation.",
                ("run", "translation_vs_flexion")),
            ThesisFigure(
                "4.14", "Anterior translation with internal/external rotational force, intact and no-ACL",
                "At 90°, a rotational force on the tibia's centre of mass (internal or external) followed by "
                "the 100 N anterior force: without the ACL the anterior translation is reduced by the internal "
                "and increased by the external rotational load, as reported in the literature.",
                ("run", "rotational_drawer")),
        )),
    Section(
        "extension", "E3 — Knee extension exercise with the patella (§3.3.2, §4.2)",
        "A quadriceps forcing function (mean 400 N) extends the knee from ~90°; the thesis reports patellar "
        "flexion, rotation and tilt (Figs 4.7–4.9: peaks 63°, 4°, 2.5°), the patella translating lateral, "
        "proximal and posterior, and medial/lateral tibiofemoral contact forces (Figs 4.10–4.11: medial "
        "≈ 2 × lateral, peaks 500 / 200 N).",
        (
            ThesisFigure(
                "4.7 / 4.8", "Patellar rotations during knee extension: present study (4.7) and vs the literature (4.8)",
                "Patellar flexion, medial/lateral rotation and tilt against knee flexion during the extension "
                "exercise, compared with Caruntu & Hefzy: the patella extends, rotates medially and tilts "
                "laterally during extension, within the normal range; peaks 63° patellar flexion (Caruntu: "
                "initial 65°), 4° rotation, 2.5° tilt.",
                ("run", "patellar_flexion")),
            ThesisFigure(
                "4.7 (rotation, tilt)", "Patellar rotation and tilt during extension",
                "The rotation and tilt panels of Figs 4.7–4.8: medial rotation peaking at 4°, lateral tilt at "
                "2.5°.",
                ("run", "patellar_rotation_tilt")),
            ThesisFigure(
                "4.9", "Patellar lateral, proximal and posterior translations during extension vs the literature",
                "The patella translates laterally, proximally and posteriorly during extension, in agreement "
                "with the literature (solid black line).",
                ("run", "patellar_shift")),
            ThesisFigure(
                "4.10 / 4.11", "Medial and lateral tibiofemoral contact forces during extension: present study "
                "(4.10) and Caruntu & Hefzy (4.11)",
                "The medial compartment carries more than the lateral — about twice as much over at least 30° "
                "of extension — with peaks of 500 N and 200 N, smaller than Caruntu & Hefzy's ~600 N and "
                "~352 N.",
                ("run", "contact_forces")),
        )),
    Section(
        "gait", "E6 — Standing and walking, intact vs ACL-deficient (§3.4, §4.4)",
        "Full-body gait driven from recorded data; vertical ground-reaction-force peaks and the tibia's "
        "anterior translation and external rotation in terminal swing (Figs 4.15–4.21).",
        (
            ThesisFigure(
                "4.15–4.18", "Ground reaction forces of the muscle-driven forward-dynamics walk: revolute knee "
                "(4.15), with the patello-tibio-femoral knee (4.16), intact vs no ACL (4.17), no aACL (4.18)",
                "Vertical GRF of the right foot over the gait cycle. With revolute knees the peaks are 1210 / 701 N; "
                "with the knee model 2238 / 1834 N, and 2201 / 1771 N without the aACL — far above the ~1.1–1.3 "
                "body weights of normal gait (80 kg subject).",
                ("run", "grf_vertical")),
            ThesisFigure(
                "4.19–4.21", "Tibial translation and rotation relative to the femur in swing, intact vs no aACL",
                "In terminal swing the intact knee's tibia translates 5.5 mm anteriorly and rotates 22° "
                "externally; without the aACL the external rotation drops to 15.7°, as Andriacchi reports for "
                "the ACL-deficient knee before heel strike."),
        )),
)

SECTION_BY_EXPERIMENT = {s.experiment: s for s in SECTIONS}
