"""OpenSim-JAM's COMAK walk of lenhart2015.osim (its own subject's overground_17 trial), read from the
mirror through :mod:`knee_drake.data.jam_release` (github clnsmith/opensim-jam fb77705; SI: s, rad, m,
N; the summaries' columns in deg, mm, BW). The authors' own model on its own protocol: reference (2)
of MISSION.md §6b for the muscle-driven walk (docs/jam_walking.md).

What the release holds (examples/walking/results/comak, COMAK default weights, 1.21-2.32 s at 0.01 s):
the knee_r / pf_r secondary coordinates (``walking_values.sto``, deg and m), muscle activations and
forces (``walking_activation.sto``, ``walking_force.sto``, N). It does NOT hold the ligament or contact
forces (the JointMechanicsTool output its analysis script reads, results/joint-mechanics, is not
released); the TF contact total is therefore digitised from the release's own figure of it
(:func:`tf_contact_from_figure`) and the ligament forces are evaluated at COMAK's states
(tools/jam_walking_ligaments.py).

Gait events (:func:`gait_events`): the trial's force plates (models/lenhart2015/motion_data/
overground_17_grf.mot; overground_17_ext_loads.xml puts plate 2 under calcn_r, plates 1 and 3 under
calcn_l): right heel strike / toe-off where plate 2's vertical force crosses :data:`GRF_THRESHOLD_N`.
The next right heel strike is on no plate; it is the right heel strike plus the left foot's stride
time (plate 1 -> plate 3 heel strikes), i.e. a symmetric stride is assumed (stated in the doc).
Body weight: the .osim's total mass (:func:`body_mass_kg`, 62.0 kg) x 9.80665 m/s^2 (the .osim's
gravity); the release's plotting script uses 61 kg.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from knee_drake.data import jam_release as jr
from knee_drake.errors import KneeDrakeError

__all__ = ["COMAK_VALUES", "COMAK_STATES", "COMAK_ACTIVATION", "COMAK_FORCE", "GRF", "CONTACT_FIGURE", "GaitEvents",
           "gait_events", "cycle_percent", "body_mass_kg", "body_weight_N", "secondary_kinematics", "activations",
           "muscle_forces", "tf_contact_from_figure", "EMG_GROUPS", "GRAVITY"]

_W = "opensim-jam-release/examples/walking/"
COMAK_VALUES = _W + "results/comak/walking_values.sto"
COMAK_STATES = _W + "results/comak/walking_states.sto"
COMAK_ACTIVATION = _W + "results/comak/walking_activation.sto"
COMAK_FORCE = _W + "results/comak/walking_force.sto"
#: The release's plot of tf_contact.casting.total.contact_force_y / (61 kg g) against time (s) for its
#: three COMAK variants; "no weights" (MATLAB's first colour) is results/comak.
CONTACT_FIGURE = _W + "graphics/walking_knee_contact_force.png"
GRF = "models/lenhart2015/motion_data/overground_17_grf.mot"
GRAVITY = 9.80665
#: Vertical force (N) above which a plate counts as loaded (the GRF is zero-padded off the plate).
GRF_THRESHOLD_N = 20.0
#: Muscle groups of the EMG-timing comparison (the same as knee_drake.gait.muscle_walk.EMG_GROUPS).
EMG_GROUPS = {"vasti": ("vasmed_r", "vaslat_r", "vasint_r"), "hamstrings": ("bflh_r", "semimem_r", "semiten_r"),
              "gastrocnemius": ("gasmed_r", "gaslat_r"), "rectus_femoris": ("recfem_r",)}


def _need(table, what: str):
    if table is None:
        raise KneeDrakeError(f"jam_walking: {what} needs the mirror of {jr.REPOSITORY} at {jr.COMMIT[:7]} "
                             "($KNEE_DRAKE_JAM_MIRROR); absent")
    return table


@dataclass(frozen=True)
class GaitEvents:
    """The right-leg cycle of the COMAK trial (trial time, s)."""

    right_heel_strike_s: float
    right_toe_off_s: float
    next_right_heel_strike_s: float
    left_heel_strikes_s: tuple

    @property
    def cycle_s(self) -> float:
        return self.next_right_heel_strike_s - self.right_heel_strike_s


def _crossings(t, f):
    on = f > GRF_THRESHOLD_N
    i = np.flatnonzero(np.diff(on.astype(int)))
    return [(float(t[k + 1]), bool(on[k + 1])) for k in i]


def gait_events() -> GaitEvents:
    """Heel strikes and toe-off of the COMAK trial from its force plates (module docstring)."""
    g = _need(jr.read_sto(GRF), "the trial's GRF")
    t = np.asarray(g.time, float)
    right = _crossings(t, np.asarray(g["ground_force_2_vy"], float))
    hs = [x for x, up in right if up]
    to = [x for x, up in right if not up and hs and x > hs[0]]
    left = sorted(x for k in (1, 3) for x, up in _crossings(t, np.asarray(g[f"ground_force_{k}_vy"], float)) if up)
    if len(hs) != 1 or not to or len(left) < 2:
        raise KneeDrakeError(f"jam_walking: {GRF}: expected one right stance on plate 2 and two left heel strikes, "
                             f"got right {right}, left {left}")
    stride = left[1] - left[0]
    return GaitEvents(hs[0], to[0], hs[0] + stride, tuple(left))


def cycle_percent(t, events: GaitEvents):
    """Trial time ``t`` (s) as % of the right cycle (0 = right heel strike)."""
    return 100.0 * (np.asarray(t, float) - events.right_heel_strike_s) / events.cycle_s


def body_mass_kg() -> float:
    """The total mass (kg) of lenhart2015.osim's BodySet (the model COMAK walked)."""
    import xml.etree.ElementTree as ET

    text = jr.read_text(jr.LENHART2015_OSIM)
    _need(text, "the model's mass")
    return float(sum(float(b.find("mass").text) for b in ET.fromstring(text).iter("Body") if b.find("mass") is not None))


def body_weight_N() -> float:
    return body_mass_kg() * GRAVITY


def secondary_kinematics() -> dict:
    """{"time_s", "knee_flex_r_deg", "knee_add_r_deg", "knee_rot_r_deg", "knee_tx_r_mm", "knee_ty_r_mm",
    "knee_tz_r_mm", "pf_*" likewise} of COMAK's walk (walking_values.sto, inDegrees=yes, metres)."""
    v = _need(jr.read_sto(COMAK_VALUES), "COMAK's kinematics")
    out = {"time_s": np.asarray(v.time, float)}
    for c in ("knee_flex_r", "knee_add_r", "knee_rot_r", "pf_flex_r", "pf_rot_r", "pf_tilt_r"):
        out[f"{c}_deg"] = np.asarray(v[c], float)
    for c in ("knee_tx_r", "knee_ty_r", "knee_tz_r", "pf_tx_r", "pf_ty_r", "pf_tz_r"):
        out[f"{c}_mm"] = 1e3 * np.asarray(v[c], float)
    return out


def _forceset(path: str, what: str) -> dict:
    tab = _need(jr.read_sto(path), what)
    out = {"time_s": np.asarray(tab.time, float)}
    for c in tab.columns:
        if c.startswith("/forceset/"):
            out[c[len("/forceset/"):]] = np.asarray(tab[c], float)
    return out


def activations() -> dict:
    """{"time_s", muscle or reserve name: activation (0-1)} of COMAK's walk."""
    return _forceset(COMAK_ACTIVATION, "COMAK's activations")


def muscle_forces() -> dict:
    """{"time_s", muscle or reserve name: force (N; reserves N or N·m)} of COMAK's walk."""
    return _forceset(COMAK_FORCE, "COMAK's forces")


# -------------------------------------------------------------------------------------------------
# The TF contact force, digitised from the release's own figure
# -------------------------------------------------------------------------------------------------
#: The figure's axes (read off its tick labels): x 1.2-2.4 s, y -6-0 (force / (61 kg g)).
FIGURE_X = (1.2, 2.4)
FIGURE_Y = (-6.0, 0.0)
FIGURE_BW_KG = 61.0
FIGURE_G = 9.81  # the plotting script's BW = 61*9.81
#: MATLAB's default line colours of the three variants (RGB 0-255), drawn in this order (later on top).
_COLOURS = {"comak": (0, 114, 189), "muscle_weights": (217, 83, 25), "contact_energy": (237, 177, 32)}


def tf_contact_from_figure(png_bytes: bytes | None = None, variant: str = "comak") -> dict:
    """COMAK's TF contact force digitised from :data:`CONTACT_FIGURE` (``variant``: comak = default
    weights, muscle_weights, contact_energy; the README's three runs):
    {"time_s", "force_N" (|contact_force_y|), "px_per_BW"} per pixel column of the plot.

    The axes are found as the figure's long dark lines (left: x = 1.2 s, its top y = 0; bottom: y = -6,
    its right end x = 2.4 s). Per column the variant's line pixel rows are averaged; where the later-drawn
    variants cover it (the three coincide there: heel strike, swing) their centroid is used, and the
    legend box is skipped. Resolution ~0.011 BW per pixel, line width ~3 px."""
    import matplotlib.image as mpimg

    if png_bytes is None:
        png_bytes = _need(jr.read_bytes(CONTACT_FIGURE), "COMAK's contact figure")
    img = np.asarray(mpimg.imread(io.BytesIO(png_bytes), format="png"))[..., :3]
    img = (img * 255.0).round().astype(int) if img.dtype.kind == "f" else img.astype(int)
    dark = img.sum(axis=2) < 150
    col_dark, row_dark = dark.sum(axis=0), dark.sum(axis=1)
    x_axis_col = int(np.argmax(col_dark))
    y_axis_row = int(np.argmax(row_dark))
    rows = np.flatnonzero(dark[:, x_axis_col])
    cols = np.flatnonzero(dark[y_axis_row, :])
    top, bottom, left, right = int(rows.min()), y_axis_row, x_axis_col, int(cols.max())

    def mask(rgb):
        return np.abs(img - np.array(rgb)).sum(axis=2) < 60

    if variant not in _COLOURS:
        raise KneeDrakeError(f"jam_walking: variant {variant!r}: expected one of {sorted(_COLOURS)}")
    order = list(_COLOURS)
    blue = mask(_COLOURS[variant])
    others = np.zeros_like(blue)
    for later in order[order.index(variant) + 1:]:
        others |= mask(_COLOURS[later])
    # the legend: a dark-framed box inside the axes whose line samples would read as data
    legend = np.zeros_like(blue)
    inner = dark.copy()
    inner[:, :left + 3] = False
    inner[bottom - 2:, :] = False
    r_count = inner.sum(axis=1)
    box_rows = np.flatnonzero(r_count > 0.15 * (right - left))
    if box_rows.size:
        r0, r1 = int(box_rows.min()), int(box_rows.max())
        box_cols = np.flatnonzero(inner[r0:r1 + 1].sum(axis=0) > 0.5 * (r1 - r0))
        if box_cols.size:
            legend[r0:r1 + 1, int(box_cols.min()):int(box_cols.max()) + 1] = True
    blue &= ~legend
    others &= ~legend
    t, y = [], []
    prev = None
    for c in range(left + 2, right):
        r = np.flatnonzero(blue[top:bottom, c]) + top
        if r.size == 0:
            r = np.flatnonzero(others[top:bottom, c]) + top
            if r.size and prev is not None:  # the covering line nearest the blue one's last row
                r = r[np.abs(r - prev) <= 6]
        if r.size == 0:
            continue
        prev = float(np.mean(r))
        t.append(FIGURE_X[0] + (c - left) / (right - left) * (FIGURE_X[1] - FIGURE_X[0]))
        y.append(FIGURE_Y[1] - (prev - top) / (bottom - top) * (FIGURE_Y[1] - FIGURE_Y[0]))
    if len(t) < 100:
        raise KneeDrakeError(f"jam_walking: {CONTACT_FIGURE}: the {variant} line was not found ({len(t)} columns)")
    return {"time_s": np.array(t), "force_N": -np.array(y) * FIGURE_BW_KG * FIGURE_G,
            "px_per_BW": (bottom - top) / (FIGURE_Y[1] - FIGURE_Y[0]), "axes_px": (left, right, top, bottom)}
