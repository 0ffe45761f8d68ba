"""Speed and accuracy of the hydroelastic knees' passive flexion (issue #18 item 3, #16's "full
preset under 2 min"): time step, mesh resolution and cropped contact meshes against a reference.

    python benchmarks/contact_speed.py run NAME [NAME ...] --tmp DIR   # one configuration per call
    python benchmarks/contact_speed.py report --tmp DIR                # writes docs/contact_speed_table.md/.json

Each configuration runs ``passive_flexion.run`` in this process (plots off) and records wall time,
CPU time (``time.process_time``; on the shared 2-core machine the CPU time is the better guide to
an idle machine), the build time, the simulated time, the curves on a 1° grid and the plant state
at every logged sample (``<name>_states.npz``: the traced poses that tools/crop_contact_meshes.py
reads). Mesh variants run on a temporary anatomy folder (the committed files linked one by one)
whose knee SDF names other meshes. Deviations in the report are maxima over the common flexion
range (1° grid) against the configuration's reference.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))
MESH = REPO / "scenarios" / "passive_flexion_mesh.yaml"
JAM = REPO / "scenarios" / "passive_flexion_jam_protocol.yaml"
PRESET = REPO / "scenarios" / "passive_flexion_jam_preset.yaml"

#: name -> (scenario, overrides, mesh variant for the temporary anatomy or None, reference name)
CONFIGS = {
    # the mesh knee (stand-in femoral layer)
    "mesh_fine_1ms": (MESH, ["plant_config.time_step=0.001"], "mesh:fine", "mesh_fine_1ms"),
    "mesh_medium_1ms": (MESH, ["plant_config.time_step=0.001"], None, "mesh_fine_1ms"),
    "mesh_medium_2ms": (MESH, ["plant_config.time_step=0.002"], None, "mesh_fine_1ms"),
    "mesh_medium_3ms": (MESH, ["plant_config.time_step=0.003"], None, "mesh_fine_1ms"),
    "mesh_medium_4ms": (MESH, ["plant_config.time_step=0.004"], None, "mesh_fine_1ms"),
    "mesh_cropped_3ms": (MESH, ["plant_config.time_step=0.003"], "mesh:cropped", "mesh_fine_1ms"),
    "mesh_coarse_2ms": (MESH, ["plant_config.time_step=0.002"], "mesh:coarse", "mesh_fine_1ms"),
    "mesh_cropped_2ms": (MESH, ["plant_config.time_step=0.002"], "mesh:cropped", "mesh_fine_1ms"),
    "mesh_cropped_coarse_2ms": (MESH, ["plant_config.time_step=0.002"], "mesh:cropped_coarse", "mesh_fine_1ms"),
    "mesh_shipped": (MESH, [], None, "mesh_fine_1ms"),
    # the shipped 5 ms split-damping run with a coarser rigid femur / both coarse (session 5)
    "mesh_cfemur_5ms": (MESH, [], "mesh:coarse+medium", "mesh_fine_1ms"),
    "mesh_coarse_5ms": (MESH, [], "mesh:coarse", "mesh_fine_1ms"),
    # structured prism-layer tibiae (tools/mesh_layered_tibia.py, session 6) with the medium / coarse
    # femur; "mesh:coarse+layered16" is what knee_mesh.sdf ships since session 6 (mesh_shipped), and
    # "mesh_tetgen_5ms" the session-5 knee_mesh.sdf (medium femur and TetGen tibiae) for A/B runs
    **{f"mesh_{f}_layered16_5ms": (MESH, [], f"mesh:{f}+layered16", "mesh_fine_1ms") for f in ("medium", "coarse")},
    "mesh_coarse_layered13_5ms": (MESH, [], "mesh:coarse+layered13", "mesh_fine_1ms"),  # 1.3 mm: not committed
    "mesh_tetgen_5ms": (MESH, [], "mesh:medium", "mesh_fine_1ms"),
    "mesh_shipped_1ms": (MESH, ["plant_config.time_step=0.001"], None, "mesh_fine_1ms"),  # representation alone
    # the finest structured pair at 1 ms (fine femur, layered tibiae at 0.7 mm, not committed: the
    # files come from `tools/mesh_layered_tibia.py --spacing 0.7`), the layered family's own reference
    "mesh_fine_layered7_1ms": (MESH, ["plant_config.time_step=0.001"], "mesh:fine+layered7", "mesh_fine_1ms"),
    # solver / representation levers at the shipped 3 ms (issue #18 item 3, session 4)
    "mesh_triangle_3ms": (MESH, ["plant_config.time_step=0.003",
                                 "plant_config.contact_surface_representation=triangle"], None, "mesh_fine_1ms"),
    "mesh_lagged_3ms": (MESH, ["plant_config.time_step=0.003",
                               "plant_config.discrete_contact_approximation=lagged"], None, "mesh_fine_1ms"),
    "mesh_similar_3ms": (MESH, ["plant_config.time_step=0.003",
                                "plant_config.discrete_contact_approximation=similar"], None, "mesh_fine_1ms"),
    "mesh_rigid0_3ms": (MESH, ["plant_config.time_step=0.003", "plant_config.sap_near_rigid_threshold=0.0"],
                        None, "mesh_fine_1ms"),
    # the flexion rig's damping split so that SAP takes it implicitly (passive_flexion.drive_damping)
    **{f"mesh_implicit_{h}ms": (MESH, [f"plant_config.time_step=0.00{h}", "passive_flexion.drive_damping=implicit"],
                                None, "mesh_fine_1ms") for h in (3, 4, 5, 6)},
    # the full authors' knee (knee.preset: lenhart_jam) on JAM's passive protocol, 2 ms, implicit PT
    "preset_2ms": (JAM, ["knee.preset=lenhart_jam", "knee.patellar_tendon=implicit"], None, "preset_2ms"),
    # the shipped passive_flexion_jam_preset (JAM's 2 % muscle tone holding the patella; PT 1.0)
    # at 2 and 3 ms (shipped), against 1 ms (docs/jam_protocols.md 2c)
    "jam_preset_1ms": (PRESET, ["plant_config.time_step=0.001"], None, "jam_preset_1ms"),
    "jam_preset_2ms": (PRESET, ["plant_config.time_step=0.002"], None, "jam_preset_1ms"),
    "jam_preset_3ms": (PRESET, [], None, "jam_preset_1ms"),  # the shipped step
    # the preset with the structured tibiae (tools/mesh_layered_tibia.py) and the medium / coarse cartilage
    **{f"jam_preset_{f}_layered{h}": (PRESET, [], f"cartilage:{f}+layered{h}", "jam_preset_1ms")
       for f in ("medium", "coarse") for h in (16,)},
    # the same to 45° only (an A/B affordable on the loaded machine), shipped meshes and layered ones
    "jam_preset_45deg": (PRESET, ["passive_flexion.target_flexion_deg=45"], None, "jam_preset_45deg"),
    **{f"jam_preset_{f}_layered16_45deg": (PRESET, ["passive_flexion.target_flexion_deg=45"],
                                           f"cartilage:{f}+layered16", "jam_preset_45deg") for f in ("medium", "coarse")},
}
# Rows that do not name the rig's damping are measured with the explicit drive (the scenario's
# default), whatever the scenario file says later.
for _n, (_sc, _ov, _var, _ref) in list(CONFIGS.items()):
    if _sc is MESH and _n not in ("mesh_shipped", "mesh_cfemur_5ms", "mesh_coarse_5ms", "mesh_tetgen_5ms") and "layered" not in _n and not any("drive_damping" in o for o in _ov):
        CONFIGS[_n] = (_sc, _ov + ["passive_flexion.drive_damping=explicit"], _var, _ref)
COLUMNS = ("internal_rotation_deg", "adduction_deg", "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm",
           "contact_medial_N", "contact_lateral_N")


def variant_anatomy(tmp: Path, variant: str) -> Path:
    """sdf/lenhart2015 linked file by file into tmp/<variant>/lenhart2015 with the knee SDF of
    ``variant`` ("mesh:fine", "mesh:coarse", "mesh:cropped", "mesh:cropped_coarse"), named
    lenhart2015_<resolution> (the committed sdf/ folder is searched first, so the name must differ);
    returns (folder to put on KNEE_DRAKE_SDF_PATH, anatomy name)."""
    import yaml
    import make_articular_meshes as mam

    articular, res = variant.split(":")
    src = REPO / "sdf" / "lenhart2015"
    root = tmp / variant.replace(":", "_").replace("+", "_")
    dst = root / f"lenhart2015_{res.replace('+', '_')}"
    dst.mkdir(parents=True, exist_ok=True)
    sdf = f"knee_{articular}.sdf"
    for p in src.iterdir():
        if p.name != sdf and not (dst / p.name).exists():
            (dst / p.name).symlink_to(p)
    manifest = yaml.safe_load((src / "meshes" / "articular_meshes.yaml").read_text())
    if res.startswith("cropped"):
        crop = yaml.safe_load((src / "meshes" / "cropped_meshes.yaml").read_text())
        base = "coarse" if res == "cropped_coarse" else "medium"
        text = mam.sdf_text(manifest, base)
        for old, new in crop["replace"][base].items():
            text = text.replace(old, new)
    elif "+layered" in res:  # "<femur resolution>+layered<h>": tools/mesh_layered_tibia.py's tibiae
        fres, ltag = res.split("+")
        layered = yaml.safe_load((src / "meshes" / "layered_meshes.yaml").read_text())["meshes"][ltag]
        r = dict(manifest["resolutions"][fres], tibia={k: dict(v) for k, v in layered.items()})
        if articular == "cartilage":  # the Lenhart femoral cartilage at resolution fres
            import make_cartilage_meshes as mcm
            cart = yaml.safe_load((src / "meshes" / "cartilage_meshes.yaml").read_text())
            text = mcm.sdf_text(cart, dict(manifest, resolutions={fres: r}), fres)
        else:
            text = mam.sdf_text(dict(manifest, resolutions={res: r}), res)
    elif "+" in res:  # "<femur resolution>+<tibia resolution>"
        fres, tres = res.split("+")
        text = mam.sdf_text(manifest, tres)
        ffile = manifest["resolutions"][fres]["femur"]["file"]
        text = text.replace(f"meshes/{manifest['resolutions'][tres]['femur']['file']}<", f"meshes/{ffile}<")
    else:
        text = mam.sdf_text(manifest, res)
    (dst / sdf).write_text(text)
    return root, dst.name


def run_one(name: str, tmp: Path) -> dict:
    from knee_drake.experiments import passive_flexion
    from knee_drake.experiments.common import analysis_on_flexion_grid
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.build import simulation

    scenario_path, overrides, variant, _ = CONFIGS[name]
    extra = []
    if variant:
        folder, anatomy = variant_anatomy(tmp, variant)
        os.environ["KNEE_DRAKE_SDF_PATH"] = str(folder)
        extra = [f"knee.anatomy={anatomy}"]
    scenario = load_and_validate(scenario_path, overrides + extra + ["output.plots=false"])
    captured = {}
    build, logged = passive_flexion.build_knee_sim, passive_flexion.logged

    def timed_build(*a, **k):
        t = time.process_time()
        sim = build(*a, **k)
        captured["build_cpu_s"] = time.process_time() - t
        return sim

    def keep_logs(sim, context):
        times, logs = logged(sim, context)
        captured["times"], captured["state"] = times, logs["state"]
        return times, logs

    passive_flexion.build_knee_sim, passive_flexion.logged = timed_build, keep_logs
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        result = passive_flexion.run(scenario)
    finally:
        passive_flexion.build_knee_sim, passive_flexion.logged = build, logged
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    table = result.timeseries
    grid = analysis_on_flexion_grid(table, passive_flexion.analysis_window(table, "quasi_static"))
    sim_s = float(captured["times"][-1])
    np.savez_compressed(tmp / f"{name}_states.npz", times=captured["times"], state=captured["state"])
    load = os.getloadavg()
    out = {"name": name, "overrides": overrides, "variant": variant, "wall_s": wall, "cpu_s": cpu,
           "build_cpu_s": captured["build_cpu_s"], "simulated_s": sim_s,
           "time_step_s": scenario.plant_config.time_step, "loadavg": list(load),
           "grid": {k: np.asarray(grid[k]).tolist() for k in ("flexion_deg", *COLUMNS)}}
    (tmp / f"{name}.json").write_text(json.dumps(out))
    print(name, f"wall {wall:.1f} s, cpu {cpu:.1f} s (build {captured['build_cpu_s']:.1f} s), "
                f"simulated {sim_s:.2f} s, load {load}")
    return out


def deviations(g: dict, ref: dict) -> dict:
    """Max |difference| over the common flexion range (1° grid) per column; 3-D translation."""
    f, f_ref = np.asarray(g["flexion_deg"]), np.asarray(ref["flexion_deg"])
    common = f_ref[f_ref <= min(f.max(), f_ref.max()) + 1e-9]

    def at(grid, k):
        return np.interp(common, np.asarray(grid["flexion_deg"]), np.asarray(grid[k]))
    d = {k: float(np.max(np.abs(at(g, k) - at(ref, k)))) for k in COLUMNS}
    d["translation_mm"] = float(np.max(np.linalg.norm(np.stack([at(g, k) - at(ref, k) for k in COLUMNS[2:5]]), axis=0)))
    return d


def report(tmp: Path) -> None:
    rows = {n: json.loads((tmp / f"{n}.json").read_text()) for n in CONFIGS if (tmp / f"{n}.json").exists()}
    lines = ["| configuration | step (ms) | meshes | CPU sim (s) | CPU / simulated s | real-time factor (CPU) | wall (s) | load | Δ IR (deg) | Δ adduction (deg) | Δ translation (mm) | Δ contact (N) |",
             "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    summary = {}
    for n, r in rows.items():
        ref_name = CONFIGS[n][3]
        if ref_name not in rows:
            continue
        d = deviations(r["grid"], rows[ref_name]["grid"])
        cpu_sim = r["cpu_s"] - r["build_cpu_s"]
        rtf = r["simulated_s"] / cpu_sim
        summary[n] = {"cpu_sim_s": cpu_sim, "real_time_factor_cpu": rtf, "wall_s": r["wall_s"], **d}
        dc = max(d["contact_medial_N"], d["contact_lateral_N"])
        lines.append(f"| {n} | {1e3 * r['time_step_s']:g} | {r['variant'] or 'committed (medium)'} | {cpu_sim:.0f} | "
                     f"{cpu_sim / r['simulated_s']:.2f} | {rtf:.2f} | {r['wall_s']:.0f} | {r['loadavg'][0]:.1f} | "
                     f"{d['internal_rotation_deg']:.3f} | {d['adduction_deg']:.3f} | {d['translation_mm']:.3f} | {dc:.1f} |")
    (REPO / "docs" / "contact_speed_table.md").write_text("\n".join(lines) + "\n")
    (REPO / "docs" / "contact_speed_table.json").write_text(json.dumps(summary, indent=1) + "\n")
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("command", choices=["run", "report"])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--tmp", type=Path, required=True)
    a = ap.parse_args()
    a.tmp.mkdir(parents=True, exist_ok=True)
    if a.command == "run":
        for n in a.names:
            run_one(n, a.tmp)
    else:
        report(a.tmp)


if __name__ == "__main__":
    main()
