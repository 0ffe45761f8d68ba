"""Scenario loading, overrides, validation and the targets table."""

import copy
import math

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from knee_drake.app import scenarios as sc
from knee_drake.data import targets
from knee_drake.errors import KneeDrakeError
from knee_drake.model.ligament_edits import LigamentEdit

_LIGAMENTS_CSV = """\
name,femur_x_mm,femur_y_mm,femur_z_mm,tibia_x_mm,tibia_y_mm,tibia_z_mm,slack_length_mm,k_N_per_strain,k1_N_per_mm2,k2_N_per_mm,eps1
aACL,-5,10,5,10,-5,0,30,5000,0.5,150,0.03
pACL,-8,8,6,8,-4,2,28,5000,0.5,150,0.03
aPCL,-2,8,-5,-20,-8,0,35,5000,0.5,150,0.03
pPCL,-4,6,-6,-22,-9,0,33,5000,0.5,150,0.03
aMCL,0,20,-40,5,-50,-30,80,5000,0.5,150,0.03
"""

VALID = {
    "name": "t1",
    "description": "a test scenario",
    "experiment": "passive_flexion",
    "knee": {
        "anatomy": "toyknee",
        "articular": "spherical",
        "joint_angular_damping_N_m_s": 2.0,
        "ligaments": {
            "condition": "intact",
            "edits": [{"bundle": "aACL", "stiffness_scale": 1.5},
                      {"bundle": "aMCL", "slack_length_scale": 0.98,
                       "tibia_offset_mm": [1.0, 0.0, 0.0]}],
            "damping_N_s_per_m": 5.0,
        },
    },
    "passive_flexion": {"mode": "gravity", "duration_s": 2.0, "target_flexion_deg": 90.0},
    "drawer": {"flexion_deg": [0, 30], "conditions": ["intact", "no_acl"]},
    "output": {"sample_period_s": 0.01, "plots": False},
    "plant_config": {"time_step": 0.001},
    "simulator_config": {"target_realtime_rate": 0.0},
}


@pytest.fixture
def toy_sdf(tmp_path, monkeypatch):
    """An sdf/ folder with one tiny anatomy 'toyknee' (5 bundles)."""
    sdf = tmp_path / "sdf"
    (sdf / "toyknee").mkdir(parents=True)
    (sdf / "toyknee" / "ligaments.csv").write_text(_LIGAMENTS_CSV)
    monkeypatch.setattr(sc, "SDF_DIR", sdf)
    return sdf


def write(tmp_path, data, name="s.yaml"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def error_of(fn, *args, **kw) -> str:
    with pytest.raises(KneeDrakeError) as info:
        fn(*args, **kw)
    return str(info.value)


# --- loading -------------------------------------------------------------------------


def test_empty_mapping_gives_defaults(tmp_path):
    s = sc.load_scenario(write(tmp_path, "{}\n"))
    # Drake's config structs have no __eq__: compare the resolved YAML.
    assert sc.scenario_to_yaml(s) == sc.scenario_to_yaml(sc.Scenario())
    assert s.plant_config.time_step == 1e-3
    assert s.plant_config.discrete_contact_approximation == "sap"
    assert s.plant_config.adjacent_bodies_collision_filters is False
    assert s.knee.ligaments.edits == []


def test_valid_file_loads_and_validates(tmp_path, toy_sdf):
    p = write(tmp_path, VALID)
    s = sc.load_scenario(p)
    sc.validate_scenario(s, source=str(p))
    assert isinstance(s.knee.ligaments.edits[0], LigamentEdit)
    assert s.knee.ligaments.edits[1].tibia_offset_mm == [1.0, 0.0, 0.0]
    assert s.drawer.flexion_deg == [0.0, 30.0]
    # Unnamed nested fields keep their defaults.
    assert s.passive_flexion.settle_time_s == 0.5
    assert s.plant_config.discrete_contact_approximation == "sap"


def test_empty_file_is_an_error(tmp_path):
    p = write(tmp_path, "# only a comment\n")
    msg = error_of(sc.load_scenario, p)
    assert str(p) in msg and "empty scenario file" in msg


def test_missing_file(tmp_path):
    msg = error_of(sc.load_scenario, tmp_path / "nope.yaml")
    assert "nope.yaml" in msg and "not found" in msg


def test_malformed_yaml_names_file_and_line(tmp_path):
    p = write(tmp_path, "name: x\nknee: {anatomy: [\n")
    msg = error_of(sc.load_scenario, p)
    assert str(p) in msg and "malformed YAML" in msg and "line" in msg


def test_non_mapping_root(tmp_path):
    msg = error_of(sc.load_scenario, write(tmp_path, "- 1\n- 2\n"))
    assert "mapping" in msg


def test_unknown_key_names_key_and_lists_valid_ones(tmp_path):
    data = copy.deepcopy(VALID)
    data["knee"]["ligaments"]["edits"][1]["stiffnes_scale"] = 2.0
    msg = error_of(sc.load_scenario, write(tmp_path, data))
    assert "knee.ligaments.edits[1].stiffnes_scale" in msg
    assert "valid keys" in msg and "stiffness_scale" in msg and "slack_length_scale" in msg


def test_unknown_top_level_and_drake_section_keys(tmp_path):
    msg = error_of(sc.load_scenario, write(tmp_path, {"experimnt": "x",
                                                       "plant_config": {"timestep": 1}}))
    assert "experimnt" in msg and "plant_config.timestep" in msg and "time_step" in msg


def test_wrong_types_name_the_key(tmp_path):
    data = copy.deepcopy(VALID)
    data["passive_flexion"]["duration_s"] = "long"
    data["knee"]["patella"] = "yes please"
    data["drawer"]["flexion_deg"] = 30
    msg = error_of(sc.load_scenario, write(tmp_path, data))
    assert "3 problem(s)" in msg
    assert "passive_flexion.duration_s: expected a number, got 'long'" in msg
    assert "knee.patella: expected true or false" in msg
    assert "drawer.flexion_deg: expected a list" in msg


def test_number_strings_are_numbers(tmp_path):
    # YAML 1.1 reads 1e-3 (no dot) as a string; it is still a number for us.
    s = sc.load_scenario(write(tmp_path, "plant_config: {time_step: 2e-3}\n"))
    assert s.plant_config.time_step == 2e-3


# --- overrides -----------------------------------------------------------------------


def test_overrides_nested_and_list_index(tmp_path, toy_sdf):
    p = write(tmp_path, VALID)
    s = sc.load_scenario(p, ["passive_flexion.mode=quasi_static",
                             "knee.ligaments.condition=no_pcl",
                             "plant_config.time_step=0.002",
                             "knee.ligaments.edits[1].stiffness_scale=2",
                             "drawer.flexion_deg=[0, 45, 90]",
                             "output.meshcat_html=true"])
    sc.validate_scenario(s, str(p))
    assert s.passive_flexion.mode == "quasi_static"
    assert s.knee.ligaments.condition == "no_pcl"
    assert s.plant_config.time_step == 0.002
    assert s.plant_config.discrete_contact_approximation == "sap"  # untouched sibling
    assert s.knee.ligaments.edits[1].stiffness_scale == 2.0
    assert s.knee.ligaments.edits[1].slack_length_scale == 0.98  # untouched sibling
    assert s.drawer.flexion_deg == [0.0, 45.0, 90.0]
    assert s.output.meshcat_html is True


def test_override_list_index_into_defaults_and_append(tmp_path):
    p = write(tmp_path, "{}\n")
    s = sc.load_scenario(p, ["drawer.flexion_deg[1]=45",
                             "knee.ligaments.edits[0].bundle=aACL",
                             "knee.ligaments.edits[0].remove=true"])
    assert s.drawer.flexion_deg == [0.0, 45.0, 60.0, 90.0]
    assert s.knee.ligaments.edits == [LigamentEdit(bundle="aACL", remove=True)]


def test_override_errors_name_the_key(tmp_path):
    p = write(tmp_path, VALID)
    msg = error_of(sc.load_scenario, p, ["passive_flexion.duration_s=abc"])
    assert "passive_flexion.duration_s: expected a number, got 'abc'" in msg
    msg = error_of(sc.load_scenario, p, ["knee.ligament.condition=no_acl"])
    assert "unknown key 'ligament' in knee" in msg and "ligaments" in msg
    msg = error_of(sc.load_scenario, p, ["knee.ligaments.edits[7].stiffness_scale=2"])
    assert "index 7 out of range" in msg
    msg = error_of(sc.load_scenario, p, ["no_equals_sign"])
    assert "key=value" in msg
    msg = error_of(sc.load_scenario, p, ["knee.anatomy.x=1"])
    assert "knee.anatomy has no keys" in msg
    msg = error_of(sc.load_scenario, p, ["drawer.flexion_deg=[0, 30"])
    assert "not valid YAML" in msg


# --- validation ----------------------------------------------------------------------


def test_validation_collects_all_problems(tmp_path, toy_sdf):
    data = copy.deepcopy(VALID)
    data["knee"]["ligaments"]["edits"].append({"bundle": "aACL", "slack_length_scale": -1})
    data["passive_flexion"].update(mode="fast", duration_s=-1)
    data["plant_config"]["time_step"] = 0.05
    data["drawer"]["flexion_deg"] = [0, 200]
    data["drawer"]["conditions"] = ["intact", "no_knee"]
    data["knee"]["articular"] = "cubic"
    data["experiment"] = "moonwalk"
    p = write(tmp_path, data, "x.yaml")
    s = sc.load_scenario(p)
    msg = error_of(sc.validate_scenario, s, source="scenarios/x.yaml")
    for expected in [
        "scenarios/x.yaml: knee.ligaments.edits[2].slack_length_scale: must be > 0, got -1\n",
        "scenarios/x.yaml: passive_flexion.mode: must be one of gravity, quasi_static",
        "passive_flexion.duration_s: must be > 0",
        "plant_config.time_step: must be > 0 and <= 0.01",
        "drawer.flexion_deg[1]: must be within [-10, 140], got 200",
        "drawer.conditions[1]: must be one of intact, no_acl",
        "knee.articular: must be one of spherical, constraint_based, mesh",
        "experiment: must be one of",
    ]:
        assert expected in msg, (expected, msg)
    assert "8 problem(s)" in msg


def test_unknown_anatomy_lists_folders(toy_sdf):
    s = sc.Scenario()
    s.knee.anatomy = "nosuchknee"
    msg = error_of(sc.validate_scenario, s, "f.yaml")
    assert "knee.anatomy" in msg and "toyknee" in msg


def test_bundle_names_checked_against_anatomy(toy_sdf):
    s = sc.Scenario()
    s.knee.anatomy = "toyknee"
    s.knee.ligaments.edits = [LigamentEdit(bundle="ACL")]
    msg = error_of(sc.validate_scenario, s, "f.yaml")
    assert "knee.ligaments.edits[0].bundle: unknown bundle 'ACL'" in msg and "aACL" in msg
    s.knee.ligaments.condition = "no_acl"
    s.knee.ligaments.edits = [LigamentEdit(bundle="aACL", stiffness_scale=2)]
    msg = error_of(sc.validate_scenario, s, "f.yaml")
    assert "already removed" in msg


def test_adjacent_collision_filter_is_refused(toy_sdf):
    s = sc.Scenario()
    s.knee.anatomy = "toyknee"
    s.plant_config.adjacent_bodies_collision_filters = True
    assert "femur-tibia contact" in error_of(sc.validate_scenario, s)


def test_repo_anatomy_validates_if_present():
    if not (sc.SDF_DIR / "lenhart2015" / "ligaments.csv").is_file():
        pytest.skip("sdf/lenhart2015 not built yet")
    s = sc.Scenario()
    sc.validate_scenario(s)
    s.knee.ligaments.edits = [LigamentEdit(bundle="nosuch")]
    assert "unknown bundle" in error_of(sc.validate_scenario, s)


def test_round_trip_through_yaml(tmp_path, toy_sdf):
    s = sc.load_scenario(write(tmp_path, VALID), ["knee.ligaments.edits[0].graft_pretension_N=40"])
    text = sc.scenario_to_yaml(s)
    again = sc.load_scenario(write(tmp_path, text, "resolved.yaml"))
    assert sc.scenario_to_yaml(again) == text
    assert again.knee == s.knee and again.drawer == s.drawer
    assert again.knee.ligaments.edits[0].graft_pretension_N == 40.0


# --- property-based: no exception other than KneeDrakeError escapes ----------------------

_leaf_values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.lists(st.one_of(st.integers(), st.text(max_size=4)), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)


def _paths(node, prefix=()):
    """Every (container path, key) in a nested dict/list."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(prefix + (k,))
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(prefix + (i,))
            out.extend(_paths(v, prefix + (i,)))
    return out


def _get_parent(root, path):
    node = root
    for step in path[:-1]:
        node = node[step]
    return node


@st.composite
def mutated_scenarios(draw):
    data = copy.deepcopy(VALID)
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _get_parent(data, path)
        key = path[-1]
        action = draw(st.sampled_from(["delete", "rename", "swap", "string"]))
        if action == "delete":
            del parent[key]
        elif action == "rename" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=10))] = parent.pop(key)
        elif action == "swap":
            parent[key] = draw(_leaf_values)
        else:
            parent[key] = draw(st.text(max_size=20))
    text = yaml.safe_dump(data)
    if draw(st.booleans()):  # damage the text itself
        pos = draw(st.integers(0, len(text)))
        text = text[:pos] + draw(st.text(max_size=6)) + text[pos:]
    return text


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=mutated_scenarios(),
       overrides=st.lists(st.sampled_from([
           "passive_flexion.mode=quasi_static", "knee.ligaments.edits[0].stiffness_scale=x",
           "drawer.flexion_deg[9]=1", "knee=[]", "plant_config.time_step=-1", "a.b.c=1",
           "knee.ligaments.edits[0]=3", "drawer.flexion_deg[0].x=1", "=", "x[", ""]),
           max_size=2))
def test_mutations_raise_only_knee_drake_error(toy_sdf, text, overrides):
    try:
        s = sc.load_scenario_text(text, "fuzz.yaml", overrides)
        sc.validate_scenario(s, "fuzz.yaml")
    except KneeDrakeError as e:
        assert "fuzz.yaml" in str(e)


# --- targets ---------------------------------------------------------------------------


def test_targets_table_and_compare():
    row = targets.compare("e1_peak_internal_rotation", 20.0, model="constraint_based")
    assert row["thesis"] == 24.0 and row["band"] == [8.5, 37.0] and row["inside"] is True
    assert targets.compare("e1_peak_internal_rotation", 40.0)["inside"] is False
    assert targets.compare("e1_peak_internal_rotation", 20.0)["thesis"] == 27.0
    assert targets.compare("e1_max_contact_force", 180.0)["inside"] is None
    assert targets.compare("e4_intact_ant_translation_30", float("nan"))["inside"] is None
    assert targets.compare("e5_rotation_effect_no_acl", True)["inside"] is True
    assert targets.compare("e4_no_acl_ant_translation_30", 9.0)["thesis"] == 9.0
    assert math.isclose(targets.TARGETS["e4_acl_increase_30"].thesis_value, 5.8)
    for key in ("e1_peak_adduction", "e1_posterior_shift", "e1_proximal_shift",
                "e1_medial_shift", "e6_grf_peak1_BW", "e6_grf_peak2_BW"):
        assert targets.TARGETS[key].band is not None
    assert "unknown target" in error_of(targets.compare, "e9_nothing", 1.0)
    table = targets.format_comparisons([targets.compare("e1_medial_shift", 12.0)])
    assert "OUTSIDE" in table and "4.6" in table


@pytest.mark.parametrize("wrapping", ["lenhart_ellipsoids", "lenhart_all"])
def test_lenhart_wrapping_needs_the_fibre_set(wrapping):
    s = sc.Scenario()
    s.knee.ligaments.wrapping = wrapping
    msg = error_of(sc.validate_scenario, s, "f.yaml")
    assert f"knee.ligaments.wrapping: {wrapping} wraps Lenhart fibres: needs knee.ligaments.set: lenhart_fibres" in msg
    s.knee.ligaments.set = "lenhart_fibres"
    sc.validate_scenario(s, "f.yaml")


def test_unknown_wrapping_lists_the_known():
    s = sc.Scenario()
    s.knee.ligaments.wrapping = "capsule"
    msg = error_of(sc.validate_scenario, s, "f.yaml")
    assert "knee.ligaments.wrapping: must be one of none, lenhart_ellipsoids, lenhart_all" in msg
