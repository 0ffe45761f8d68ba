"""Meniscus contact reporter: the load each meniscus carries from the femur and passes to the tibia."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from knee_drake.model.menisci import MENISCI

#: Output vector per meniscus: femur-meniscus |force| (N), meniscus-tibia |force| (N).
PER_MENISCUS = 2


class MeniscusContactReporter(LeafSystem):
    """Reads the plant's ``contact_results``; outputs per meniscus (order ``MENISCI``) the
    magnitude of the femur–meniscus (superior) and meniscus–tibia (inferior) contact forces, N.
    Only connect it to loggers (as :class:`knee_drake.systems.contact.ContactReporter`)."""

    def __init__(self, plant, superior_ids: dict, inferior_ids: dict):
        super().__init__()
        self._slot = {}
        for i, side in enumerate(MENISCI):
            self._slot[superior_ids[side]] = PER_MENISCUS * i
            self._slot[inferior_ids[side]] = PER_MENISCUS * i + 1
        self._contact = self.DeclareAbstractInputPort("contact_results", plant.get_contact_results_output_port().Allocate())
        self.DeclareVectorOutputPort("meniscus_contact", PER_MENISCUS * len(MENISCI), self._calc)

    def _calc(self, context, output):
        results = self._contact.Eval(context)
        out = np.zeros(PER_MENISCUS * len(MENISCI))
        slot = self._slot.get
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            k = slot(surface.id_M())
            if k is None:
                k = slot(surface.id_N())
                if k is None:
                    continue
            ft = info.F_Ac_W().translational()
            out[k] += math.sqrt(ft.dot(ft))
        for i in range(results.num_point_pair_contacts()):  # fallback pairs (none expected)
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            k = slot(pair.id_A)
            if k is None:
                k = slot(pair.id_B)
                if k is None:
                    continue
            fc = info.contact_force()
            out[k] += math.sqrt(fc.dot(fc))
        output.SetFromVector(out)


def meniscus_contact_columns() -> list[str]:
    """Column names matching :class:`MeniscusContactReporter`'s output."""
    return [c for side in MENISCI for c in (f"contact_meniscus_{side}_femur_N", f"contact_meniscus_{side}_tibia_N")]


def meniscus_failure(menisci, q, v, max_displacement_m: float, max_speed_m_per_s: float, t: float) -> str | None:
    """Monitor 'meniscus' (knee alone and full body): the message when a meniscus has left its
    compartment (centre more than ``max_displacement_m`` (m) from its settled position on the tibia)
    or flies off (centre speed relative to the tibia above ``max_speed_m_per_s``), else None.
    ``menisci``: :class:`knee_drake.build.menisci.MenisciHandles`; ``q``, ``v``: the plant's
    positions and velocities (SI); ``t``: the time (s) the message names."""
    from pydrake.math import RollPitchYaw

    for side, joint in menisci.joints.items():
        qs = q[joint.position_start():joint.position_start() + 6]  # rpy, translation (tibia frame)
        vs = v[joint.velocity_start():joint.velocity_start() + 6]  # w, v of the frame origin (tibia frame)
        com = menisci.data.menisci[side].com_m
        if not np.all(np.isfinite(qs)) or not np.all(np.isfinite(vs)):
            return f"monitor 'meniscus': {side} meniscus state is not finite at t = {t:.4f} s"
        c = RollPitchYaw(qs[:3]).ToRotationMatrix().matrix() @ com + qs[3:]
        ini = menisci.initial[side]
        d = float(np.linalg.norm(c - menisci.centre_in_tibia(side, ini["rpy_rad"], ini["translation_m"])))
        if d > max_displacement_m:
            return (f"monitor 'meniscus': {side} meniscus squeezed out of its compartment: its centre moved "
                    f"{1e3 * d:.3g} mm from its settled position on the tibia at t = {t:.4f} s "
                    f"(limit {1e3 * max_displacement_m:.3g} mm)")
        speed = float(np.linalg.norm(vs[3:] + np.cross(vs[:3], c - qs[3:])))
        if speed > max_speed_m_per_s:
            return (f"monitor 'meniscus': {side} meniscus flying off: its centre moves at {speed:.3g} m/s "
                    f"relative to the tibia at t = {t:.4f} s (limit {max_speed_m_per_s:.3g} m/s)")
    return None
