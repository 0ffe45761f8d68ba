"""Sensitivity runs of the two differences the force audit at JAM's states found (docs/jam_audit.md);
measurements, not adopted model changes.

    python tools/jam_audit_sensitivity.py VARIANT[+VARIANT] SCENARIO --out DIR [--set KEY=VALUE ...]

VARIANT:
  rig_coordinate             the flexion rig as JAM's prescribed coordinate: since branch flexrig the
                             scenario option ``passive_flexion.flexion_drive`` / ``drawer.flexion_drive:
                             coordinate`` (knee_drake.systems.flexion_drive.CoordinatePrescription),
                             forced on here; the two JAM-release scenarios set it already (to see the
                             previous rig: --set passive_flexion.flexion_drive=femoral_axis)
  patella_lenhart_cartilage  the patella against Lenhart's whole femoral cartilage (the surface
                             lenhart2015.osim's pf_contact uses): since branch pfcart the knee option
                             ``knee.patellofemoral_partner: lenhart_cartilage``, set here
Then runs SCENARIO (a name or YAML, as ``knee-drake run``) and writes the run folder DIR.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def patch_rig() -> None:
    """The scenario's own option (``flexion_drive: coordinate``, knee_drake.systems.flexion_drive) forced
    on, whatever the scenario says (passive_flexion_jam_release / drawer_jam_release already set it)."""
    from knee_drake.build import simulation
    from knee_drake.experiments import passive_flexion
    from knee_drake.experiments.drawer import subtest

    original = simulation.build_knee_sim

    def build(scenario, **kw):
        kw["flexion_drive"] = "coordinate"
        return original(scenario, **kw)

    simulation.build_knee_sim = passive_flexion.build_knee_sim = subtest.build_knee_sim = build
    print("rig_coordinate: flexion_drive: coordinate", flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("variant", help="rig_coordinate | patella_lenhart_cartilage, or both joined by '+'")
    p.add_argument("scenario")
    p.add_argument("--out", required=True)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args(argv)
    patches = {"rig_coordinate": patch_rig}
    # now a knee option (knee.patellofemoral_partner), no longer a patch
    options = {"patella_lenhart_cartilage": "knee.patellofemoral_partner=lenhart_cartilage"}
    for v in args.variant.split("+"):
        if v in options:
            args.set.append(options[v])
        elif v in patches:
            patches[v]()
        else:
            p.error(f"unknown variant {v!r}; known: {', '.join([*patches, *options])}")
    from knee_drake.app.cli import main as cli

    return cli(["run", args.scenario, "--out", args.out, "--force"] + [x for s in args.set for x in ("--set", s)])


if __name__ == "__main__":
    sys.exit(main())
