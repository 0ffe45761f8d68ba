"""``knee-drake export-osim``: the OpenSim 4.x model of the spherical knee.

The XML checks need no OpenSim. The load-and-initialise check runs in the interpreter of
``tests/opensim_python.osim_python`` (``$KNEE_DRAKE_OSIM_PYTHON``, this one if it imports ``opensim``,
else /work/osim_venv; a separate venv keeps the Drake environment clean); otherwise it is skipped
with the reason.
"""

import json
import math
import subprocess
import textwrap
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from knee_drake.data.anatomy import load_anatomy
from knee_drake.app.cli import main
from knee_drake.app.opensim_export import (COORDINATES, drake_point_contact_pair, export_osim, hunt_crossley_force,
                                           hunt_crossley_parameters, knee_model_data)
from knee_drake.app.scenarios import SCENARIOS_DIR, load_scenario
from knee_drake.model.ligament_set import anatomy_bundles
from opensim_python import osim_python


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("osim") / "knee.osim"
    scenario = load_scenario(SCENARIOS_DIR / "passive_flexion.yaml")
    export_osim(scenario, out)
    return out


def _parse(path):
    """OpenSim tags such as ``HuntCrossleyForce::ContactParametersSet`` are legal XML 1.0 names but
    not namespace-well-formed, which ElementTree's namespace-aware parser rejects: check XML 1.0
    well-formedness with a plain expat parser, then read the structure with "::" renamed "__"."""
    import xml.parsers.expat

    text = open(path, encoding="utf-8").read()
    xml.parsers.expat.ParserCreate().Parse(text, True)  # raises ExpatError if not well-formed
    return ET.ElementTree(ET.fromstring(text.replace("::", "__")))


def _ligaments(root):
    return {e.get("name"): e for e in root.iter("Blankevoort1991Ligament")}


def test_xml_well_formed_with_12_ligaments_and_values(exported):
    root = _parse(exported).getroot()
    assert root.tag == "OpenSimDocument"
    ligs = _ligaments(root)
    bundles = {b.name: b for b in anatomy_bundles(load_anatomy("lenhart2015"))}
    assert len(ligs) == 12 and set(ligs) == set(bundles)
    for name, e in ligs.items():
        b = bundles[name]
        assert float(e.find("slack_length").text) == pytest.approx(b.slack_length_m, rel=1e-12)
        assert float(e.find("linear_stiffness").text) == pytest.approx(b.k2 * b.slack_length_m, rel=1e-12)
        assert float(e.find("transition_strain").text) == pytest.approx(0.06)
        assert float(e.find("damping_coefficient").text) == 0.0
        points = e.findall(".//PathPoint")
        assert [p.find("socket_parent_frame").text for p in points] == ["/bodyset/femur", "/bodyset/tibia"]
        np.testing.assert_allclose([float(x) for x in points[1].find("location").text.split()], b.p_b_m)


def test_linear_stiffness_matches_the_csv(exported):
    """k = K2·L0 is the Lenhart linear stiffness (N/strain) the bundles were built from."""
    import csv

    rows = {r["name"]: r for r in csv.DictReader(open(load_anatomy("lenhart2015").ligaments_csv))}
    for name, e in _ligaments(_parse(exported).getroot()).items():
        assert float(e.find("linear_stiffness").text) == pytest.approx(float(rows[name]["k_N_per_strain"]), rel=1e-5)


def test_joint_coordinates_and_axes(exported):
    root = _parse(exported).getroot()
    (joint,) = [j for j in root.iter("CustomJoint") if j.get("name") == "knee_r"]
    names = [c.get("name") for c in joint.find("coordinates").findall("Coordinate")]
    assert names == list(COORDINATES)
    axes = {t.get("name"): (t.find("coordinates").text, [float(v) for v in t.find("axis").text.split()])
            for t in joint.find("SpatialTransform").findall("TransformAxis")}
    assert axes["rotation1"] == ("knee_flexion_r", [0.0, 0.0, -1.0])  # femoral medial axis
    assert axes["rotation2"] == ("knee_adduction_r", [1.0, 0.0, 0.0])  # floating axis
    assert axes["rotation3"] == ("knee_rotation_r", [0.0, 1.0, 0.0])  # tibial long axis
    assert [float(v) for v in root.find("Model/gravity").text.split()] == [0.0, -9.81, 0.0]


def test_contact_geometry_and_forces(exported):
    root = _parse(exported).getroot()
    assert {e.get("name") for e in root.iter("ContactSphere")} == {"medial_condyle", "lateral_condyle"}
    assert {e.get("name") for e in root.iter("ContactHalfSpace")} == {"medial_plateau", "lateral_plateau"}
    pairs = sorted(e.find(".//geometry").text for e in root.iter("HuntCrossleyForce"))
    assert pairs == ["lateral_condyle lateral_plateau", "medial_condyle medial_plateau"]  # no cross pairs


def test_hunt_crossley_mapping_matches_linear_contact_at_reference_load():
    k, c, R, F = 1e7, 1e5, 0.0266, 100.0
    p = hunt_crossley_parameters(k, c, R, F)
    g = F / k
    assert hunt_crossley_force(g, 0.0, p["stiffness"], p["dissipation"], R) == pytest.approx(F, rel=1e-12)
    # Damping force per unit rate at the reference load equals the linear damping c.
    rate = 1e-4
    extra = hunt_crossley_force(g, rate, p["stiffness"], p["dissipation"], R) - F
    assert extra / rate == pytest.approx(c, rel=1e-9)
    # Stiffer above, softer below the reference load.
    assert hunt_crossley_force(2 * g, 0, p["stiffness"], 0, R) > 2 * F
    assert hunt_crossley_force(0.5 * g, 0, p["stiffness"], 0, R) < 0.5 * F


def test_tibia_inertia_is_the_drake_plants(exported):
    """The exported tibia (mass, COM, inertia about the COM on body axes) is the body Drake simulates.
    (body.yaml once listed the inertia in the thesis's z-long-axis order: OpenSim's tibia had 0.005334
    instead of 0.0672 kg m^2 about the flexion axis and fell 4.4 deg ahead.)"""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from knee_drake.build.knee import knee_sdf

    scenario = load_scenario(SCENARIOS_DIR / "passive_flexion.yaml")
    anatomy = load_anatomy(scenario.knee.anatomy)
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.package_map().PopulateFromFolder(str(anatomy.folder))
    parser.AddModels(str(knee_sdf(anatomy, scenario.knee)))
    plant.Finalize()
    M = plant.GetBodyByName("tibia").default_spatial_inertia()
    com = M.get_com()
    I_cm = M.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    (tibia,) = [b for b in _parse(exported).getroot().iter("Body") if b.get("name") == "tibia"]
    assert float(tibia.find("mass").text) == pytest.approx(M.get_mass(), rel=1e-12)
    np.testing.assert_allclose([float(v) for v in tibia.find("mass_center").text.split()], com, atol=1e-12)
    ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in tibia.find("inertia").text.split())
    np.testing.assert_allclose([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], I_cm, rtol=1e-9, atol=1e-12)
    assert izz > 10 * iyy  # the long axis (+y) carries the small moment, not the flexion axis (z)


def test_contact_law_is_the_pair_law_drake_applies():
    """The linear law the Hunt-Crossley contact is matched to is the one Drake applies to the
    condyle-plateau pair: the settled 0 deg contact force over its penetration (SAP, damping idle
    at rest) is the exporter's pair stiffness, half of one geometry's 1e7 N/m (stiffnesses in series)."""
    from knee_drake.build.simulation import build_knee_sim, simulate
    from knee_drake.experiments.passive_flexion import schedule_for

    assert drake_point_contact_pair(1e7, 1e7, 0.01, 0.01) == pytest.approx((5e6, 1e5))
    assert drake_point_contact_pair(1e7, 3e7, 0.01, 0.02) == pytest.approx((7.5e6, 2.25e5))
    scenario = load_scenario(SCENARIOS_DIR / "passive_flexion.yaml")
    k = knee_model_data(scenario)["linear_contact"]["stiffness_N_per_m"]
    schedule, _ = schedule_for(scenario.passive_flexion)
    sim = build_knee_sim(scenario, schedule=schedule)
    context = sim.diagram.CreateDefaultContext()
    pc = sim.knee.plant.GetMyMutableContextFromRoot(context)
    sim.knee.set_jcs(pc)
    simulate(sim, context, scenario.passive_flexion.settle_time_s, scenario.simulator_config)
    results = sim.knee.plant.get_contact_results_output_port().Eval(pc)
    ratios = [np.linalg.norm(results.point_pair_contact_info(i).contact_force())
              / results.point_pair_contact_info(i).point_pair().depth
              for i in range(results.num_point_pair_contacts())]
    assert len(ratios) == 2 and min(abs(np.linalg.norm(results.point_pair_contact_info(i).contact_force()))
                                    for i in range(2)) > 10.0
    np.testing.assert_allclose(ratios, k, rtol=0.02)


def test_scenario_edits_are_exported(tmp_path):
    out = tmp_path / "no_acl.osim"
    assert main(["export-osim", "--scenario", "passive_flexion_no_acl", "--out", str(out)]) == 0
    names = set(_ligaments(_parse(out).getroot()))
    assert len(names) == 10 and not names & {"aACL", "pACL"}




_LOAD_SCRIPT = textwrap.dedent("""
    import json, sys
    import opensim as osim
    m = osim.Model(sys.argv[1])
    s = m.initSystem()
    cs = m.getCoordinateSet()
    m.realizeDynamics(s)
    print(json.dumps({"coordinates": [cs.get(i).getName() for i in range(cs.getSize())],
                      "n_ligaments": sum(1 for i in range(m.getForceSet().getSize())
                                         if m.getForceSet().get(i).getConcreteClassName() == "Blankevoort1991Ligament"),
                      "bodies": [m.getBodySet().get(i).getName() for i in range(m.getBodySet().getSize())]}))
""")


def test_loads_and_initialises_in_opensim(exported, tmp_path):
    py = osim_python()
    if py is None:
        pytest.skip("opensim is not importable (pip install 'knee-drake[opensim]', or set KNEE_DRAKE_OSIM_PYTHON "
                    "to a Python with opensim, e.g. a separate venv)")
    script = tmp_path / "load.py"
    script.write_text(_LOAD_SCRIPT)
    proc = subprocess.run([py, str(script), str(exported)], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path)  # OpenSim writes opensim.log into its working directory
    assert proc.returncode == 0, proc.stderr[-2000:]
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    assert info["n_ligaments"] == 12
    assert info["coordinates"] == list(COORDINATES)
    assert info["bodies"] == ["femur", "tibia"]
