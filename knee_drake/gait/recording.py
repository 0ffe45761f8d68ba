"""subject01's recorded walk (``sdf/fullbody/subject01_walk``) as gait uses it: the IK table (with
the periodic continuation past its end), the recorded foot loads and gait events, the treadmill
belt speed, the toe clearance, the foot pitch and the centre-of-mass paths the measured GRF
implies. SI units (s, m, N); degrees where the name says so. Findings: docs/gait.md."""

from __future__ import annotations

import numpy as np

from knee_drake.build.fullbody import WALK_DIR
from knee_drake.data.gait_data import SUBJECT01_MASS_KG, read_mot, read_trc
from knee_drake.errors import KneeDrakeError
from knee_drake.model.gait_continuation import PeriodicContinuation, continue_periodically


#: Standard gravity (m/s²), as the plant's.
G = 9.81


def load_ik(cfg, t_end=None):
    """The recorded IK table; with ``gait.continuation: periodic`` continued (one right gait cycle
    of the measured GRF as the period, :mod:`knee_drake.model.gait_continuation`) to ``t_end`` (s)."""
    path = WALK_DIR / cfg.ik_file
    table = read_mot(path)
    pc = continuation_for(cfg)
    if pc is not None and t_end is not None and t_end > table.time[-1]:
        table, _ = continue_periodically(table, pc.period_s, t_end, pc.blend_s)
    return table


def continuation_for(cfg):
    """The :class:`~knee_drake.model.gait_continuation.PeriodicContinuation` of ``gait.continuation:
    periodic`` (period: the recorded right heel strike to the next, from the GRF), else None."""
    if cfg.continuation == "none":
        return None
    t = read_mot(WALK_DIR / cfg.ik_file).time
    period = recorded_events(cfg)["cycle"]["duration_s"]
    return PeriodicContinuation(float(t[0]), float(t[-1]), float(period), float(cfg.continuation_blend_s))


def foot_load_weights(cfg, t) -> np.ndarray:
    """Recorded vertical GRF (N) of the right and left foot at times ``t``: (n, 2). With the
    periodic continuation, the force of the recorded time each trial time replays."""
    grf = read_mot(WALK_DIR / cfg.grf_file)
    pc = continuation_for(cfg)
    if pc is not None:
        t = pc.source_time(t)
    return np.column_stack([np.clip(np.interp(t, grf.time, grf["ground_force_vy"]), 0, None),
                            np.clip(np.interp(t, grf.time, grf["1_ground_force_vy"]), 0, None)])


def belt_speed(cfg) -> float:
    """Treadmill belt speed (m/s, +: the walker progresses along +x overground). subject01_walk1 is
    a treadmill trial: the recorded pelvis stays near x = 0.6 m while each stance foot moves
    backwards. Unless ``gait.belt_speed_m_s`` is given, the speed is the median backward speed of
    the midfoot markers while their foot carries > 80 % of the subject's weight."""
    if cfg.belt_speed_m_s is not None:
        return float(cfg.belt_speed_m_s)
    markers = read_trc(WALK_DIR / cfg.trc_file)
    grf = read_mot(WALK_DIR / cfg.grf_file)
    weight = SUBJECT01_MASS_KG * G
    speeds = []
    for marker, col in (("R.Midfoot.Sup", "ground_force_vy"), ("L.Midfoot.Sup", "1_ground_force_vy")):
        x = markers.positions_m()[:, markers.markers.index(marker), 0]
        vx = np.gradient(x, markers.time)
        fy = np.interp(markers.time, grf.time, grf[col])
        stance = fy > 0.8 * weight
        speeds.extend(-vx[stance])
    if not speeds:
        raise KneeDrakeError(f"gait: cannot estimate the treadmill speed from {markers.path} (no stance found)")
    return float(np.median(speeds))


#: subject01_walk1 events from the recorded GRF (20 N threshold; ``recorded_events``).
EVENT_THRESHOLD_N = 20.0


def recorded_events(cfg) -> dict:
    """Heel strikes and toe-offs (s) of each foot in the recorded GRF (vertical force crossing
    20 N), and the right gait cycle: first right heel strike after the trial start to the next."""
    grf = read_mot(WALK_DIR / cfg.grf_file)
    out = {}
    for side, col in (("right", "ground_force_vy"), ("left", "1_ground_force_vy")):
        on = grf[col] > EVENT_THRESHOLD_N
        hs = grf.time[1:][on[1:] & ~on[:-1]]
        to = grf.time[1:][~on[1:] & on[:-1]]
        out[side] = {"heel_strikes_s": [float(x) for x in hs], "toe_offs_s": [float(x) for x in to]}
    hs = [h for h in out["right"]["heel_strikes_s"] if h >= cfg.start_s]
    t_hs, t_next = hs[0], hs[1]
    to = [x for x in out["right"]["toe_offs_s"] if t_hs < x < t_next]
    out["cycle"] = {"heel_strike_s": t_hs, "next_heel_strike_s": t_next, "duration_s": t_next - t_hs,
                    "toe_off_s": to[0] if to else None,
                    "stance_percent": 100.0 * (to[0] - t_hs) / (t_next - t_hs) if to else None}
    return out


#: The load (fraction of subject01's weight) at which a foot counts as fully loaded.
DS_FULL_LOAD_BW = 0.1


def full_load_fraction(load_N) -> np.ndarray:
    """Foot load(s) (N) as a fraction of "fully loaded" (:data:`DS_FULL_LOAD_BW` of subject01's
    weight), clipped to [0, 1]: the weight the reference rules blend stance corrections with."""
    return np.clip(np.asarray(load_N) / (DS_FULL_LOAD_BW * SUBJECT01_MASS_KG * G), 0.0, 1.0)


def recorded_toe_clearance_mm(cfg) -> dict:
    """subject01's minimum toe clearance in each swing (mm): the lowest height of the toe-tip
    marker (``R/L.Toe.Tip``) in the middle of the swing (from 0.1 s after toe-off to 0.05 s
    before heel strike, events from the GRF) minus its lowest height in that foot's stance (the
    toes on the floor). Measured: 15.2 mm (left swing 0.79–1.25 s), 18.4 and 17.1 mm (right)."""
    markers = read_trc(WALK_DIR / cfg.trc_file)
    ev = recorded_events(cfg)
    t = markers.time
    out = {}
    for side, name in (("right", "R.Toe.Tip"), ("left", "L.Toe.Tip")):
        y = markers.positions_m()[:, markers.markers.index(name), 1]
        hs, to = ev[side]["heel_strikes_s"], ev[side]["toe_offs_s"]
        vals = []
        for a in to:
            nxt = [h for h in hs if h > a]
            prev = [h for h in hs if h < a]
            if not nxt or not prev:
                continue
            sw = (t > a + 0.1) & (t < nxt[0] - 0.05)
            st = (t > prev[-1]) & (t < a)
            if sw.any() and st.any():
                vals.append(1e3 * (y[sw].min() - y[st].min()))
        out[side] = vals
    allv = out["right"] + out["left"]
    if not allv:
        raise KneeDrakeError(f"gait.swing_clearance: no complete swing in {markers.path}")
    out["min_mm"] = float(min(allv))
    return out


#: Length (s) of the window in which a recorded stance foot rotates least (its "foot flat").
FOOT_FLAT_WINDOW_S = 0.1


#: subject01's heel and toe-tip markers in its calcn frames (m; OpenSim body axes, x anterior, y up),
#: the IK-fitted MarkerSet of ../shared/data/gait2354/subject01_simbody.osim (R/L.Heel, R/L.Toe.Tip;
#: both on calcn_r / calcn_l); that model's calcn is gait2354's scaled by 1.02708 (calcn_r/l mesh
#: scale_factors, same file). Used to place subject01's measured centre of pressure on this model's foot.
SUBJECT01_FOOT_MARKERS_CALCN_M = {
    "right": {"heel": (-0.0204819, 0.0172884, -0.00503742), "toe_tip": (0.270734, 0.00315, -0.00061239)},
    "left": {"heel": (-0.0226192, 0.0268642, 0.00786184), "toe_tip": (0.260978, 0.00906903, 0.00201311)},
}
SUBJECT01_CALCN_SCALE = 1.02708


def recorded_cop_fraction(cfg, t) -> np.ndarray:
    """Where subject01's measured centre of pressure lies along each foot (right, left: (n, 2) at the
    times ``t``, s): its horizontal projection on the line from the heel marker to the toe-tip marker
    as a fraction of that line (0 at the heel marker, 1 at the toe tip); NaN while the foot's vertical
    force is at or below the event threshold (the plate's CoP is undefined there). With the periodic
    continuation at the replayed time."""
    pc = continuation_for(cfg)
    ts = pc.source_time(np.asarray(t, float)) if pc is not None else np.asarray(t, float)
    return _cop_fraction(cfg, ts)


def _cop_fraction(cfg, ts) -> np.ndarray:
    """:func:`recorded_cop_fraction` at recorded times ``ts`` (s)."""
    markers = read_trc(WALK_DIR / cfg.trc_file)
    grf = read_mot(WALK_DIR / cfg.grf_file)
    P = markers.positions_m()
    out = np.full((len(ts), 2), np.nan)
    for j, (pre, col) in enumerate((("R", ""), ("L", "1_"))):
        heel = np.column_stack([np.interp(ts, markers.time, P[:, markers.markers.index(f"{pre}.Heel"), c]) for c in (0, 2)])
        tip = np.column_stack([np.interp(ts, markers.time, P[:, markers.markers.index(f"{pre}.Toe.Tip"), c]) for c in (0, 2)])
        cop = np.column_stack([np.interp(ts, grf.time, grf[f"{col}ground_force_p{c}"]) for c in "xz"])
        fy = np.interp(ts, grf.time, grf[f"{col}ground_force_vy"])
        u = tip - heel
        f = np.sum((cop - heel) * u, axis=1) / np.sum(u * u, axis=1)
        out[:, j] = np.where(fy > EVENT_THRESHOLD_N, f, np.nan)
    return out


def recorded_heel_off_s(cfg, metatarsal_fraction: dict) -> dict:
    """Heel-off (s) of each recorded stance, right and left ({side: [(heel strike, heel-off), ...]}):
    the first time after the strike at which subject01's centre of pressure (:func:`recorded_cop_fraction`)
    reaches ``metatarsal_fraction[side]``, this model's metatarsal-head spheres on the same heel →
    toe-tip marker line: from then on the forefoot alone carries the foot's load. None if it never
    does in that stance."""
    grf = read_mot(WALK_DIR / cfg.grf_file)
    ev = recorded_events(cfg)
    tt = grf.time
    f = _cop_fraction(cfg, tt)
    out = {}
    for j, side in enumerate(("right", "left")):
        rows = []
        strikes = list(ev[side]["heel_strikes_s"])
        first_to = min(ev[side]["toe_offs_s"], default=np.inf)
        if not strikes or first_to < strikes[0]:  # a stance already under way when the recording starts
            strikes.insert(0, float(tt[0]))
        for hs in strikes:
            to = [x for x in ev[side]["toe_offs_s"] if x > hs]
            if not to:
                continue
            win = (tt > hs) & (tt < to[0]) & (f[:, j] >= metatarsal_fraction[side])
            rows.append((float(hs), float(tt[np.flatnonzero(win)[0]]) if win.any() else None))
        out[side] = rows
    return out


def recorded_heel_down(cfg, t, heel_off) -> np.ndarray:
    """(n, 2) bool at the reference times ``t`` (s), right and left: the recorded stance is between
    its heel strike and its CoP-defined heel-off (``heel_off``: :func:`recorded_heel_off_s`), i.e.
    subject01's heel carries part of the foot's load; with the periodic continuation at the
    replayed time."""
    pc = continuation_for(cfg)
    ts = pc.source_time(np.asarray(t, float)) if pc is not None else np.asarray(t, float)
    out = np.zeros((len(ts), 2), bool)
    for j, side in enumerate(("right", "left")):
        for hs, ho in heel_off[side]:
            if ho is not None:
                out[:, j] |= (ts >= hs) & (ts <= ho)
    return out


def recorded_foot_pitch_deg(cfg, t, heel_off=None) -> np.ndarray:
    """subject01's foot pitch to the floor (deg, toe up +) at the reference times ``t`` (s), right
    and left: (n, 2) (``gait.foot_pitch: recorded``). The pitch is the inclination of the line
    from the heel marker to the toe-tip marker (``R/L.Heel`` -> ``R/L.Toe.Tip``) minus its median
    pitch at foot flat: in each recorded stance of that foot, the mean pitch over the
    :data:`FOOT_FLAT_WINDOW_S` window in which the foot rotates least (the median over the
    stances); with the periodic continuation at the replayed time. Why: after heel strike the
    subject's foot approaches flat gradually (4.2° at 0.733 s, 1.9° at 0.767 s, 0.9° at 0.80 s,
    0.2° at 0.87 s). The plain floor rules keep this model's right foot within ~0.6° of that up to
    0.8 s (then 0.5-1.5° past flat), but the centre-of-mass rule (``gait.com_height``) changes the
    sagittal leg angles, ankle included, and alone pitches the foot 1.7-2° past the subject's at
    0.77-0.87 s: the forefoot then slaps the floor (881 N on one sphere within one 10 ms sample,
    measured Dec 2026). This rule keeps the loaded foot on the subject's pitch while the centre
    of mass is corrected. With ``heel_off`` (:func:`recorded_heel_off_s`, ``gait.heel_off: cop``)
    the pitch is 0 (flat) from the first frame at or below foot flat to the heel-off and the recorded
    rotation from there afterwards (docs/gait.md, "Cycle time", round 2)."""
    markers = read_trc(WALK_DIR / cfg.trc_file)
    P = markers.positions_m()
    ev = recorded_events(cfg)
    pc = continuation_for(cfg)
    ts = pc.source_time(np.asarray(t, float)) if pc is not None else np.asarray(t, float)
    out = np.zeros((len(ts), 2))
    for j, (side, pre) in enumerate((("right", "R"), ("left", "L"))):
        d = P[:, markers.markers.index(f"{pre}.Toe.Tip")] - P[:, markers.markers.index(f"{pre}.Heel")]
        pitch = np.degrees(np.arctan2(d[:, 1], np.hypot(d[:, 0], d[:, 2])))  # OpenSim y up
        flats = []
        for hs in ev[side]["heel_strikes_s"]:
            to = [x for x in ev[side]["toe_offs_s"] if x > hs]
            if not to:
                continue
            idx = np.flatnonzero((markers.time >= hs) & (markers.time <= to[0]))
            n = max(2, int(round(FOOT_FLAT_WINDOW_S / float(np.median(np.diff(markers.time))))))
            if len(idx) < n:
                continue
            # foot flat: the window of the stance in which the foot rotates least
            spans = [np.ptp(pitch[idx[i:i + n]]) for i in range(len(idx) - n + 1)]
            i = int(np.argmin(spans))
            flats.append(float(np.mean(pitch[idx[i:i + n]])))
        if not flats:
            raise KneeDrakeError(f"gait.foot_pitch: no complete {side} stance in {markers.path}")
        rel = pitch - float(np.median(flats))
        if heel_off is not None:
            # The markers' pitch includes the heel and forefoot pads' deformation as the load moves
            # forward (docs/gait.md, "Cycle time"); this model's contact springs make their own. From
            # the first frame at or below foot flat to the CoP-defined heel-off the foot stays flat,
            # afterwards it rotates as recorded from there.
            for hs, ho in heel_off[side]:
                if ho is None:
                    continue
                to = min([x for x in ev[side]["toe_offs_s"] if x > hs] + [np.inf])
                flat = np.flatnonzero((markers.time >= hs) & (markers.time < ho) & (rel <= 0.0))
                if not len(flat):
                    continue
                t_ff = markers.time[flat[0]]
                mid = (markers.time >= t_ff) & (markers.time <= ho)
                late = (markers.time > ho) & (markers.time <= to + 0.2)
                r_ho = float(np.interp(ho, markers.time, rel))
                rel = rel.copy()
                rel[mid] = 0.0
                rel[late] = rel[late] - r_ho
        out[:, j] = np.interp(ts, markers.time, rel)
    return out


def recorded_com_forward_m(cfg, t, x_ref_m) -> np.ndarray:
    """Forward (world x) position (m) of the whole-body centre of mass at the reference times
    ``t`` (s) that the measured anteroposterior GRF implies (``gait.com_forward: recorded_grf``):
    a = (Fx_R + Fx_L) / m, m = 72.6 kg, minus its mean over the recorded cycle (a treadmill
    walker's mean horizontal acceleration is zero; 0.5 % of BW here), integrated twice, the two
    constants (position and forward speed) fitted by least squares to ``x_ref_m``, the stance-foot
    odometry reference's centre of mass. Measured (Dec 2026): that reference's forward speed swings
    0.97 -> 1.21 -> 0.94 m/s over 0.63-0.97 s (+0.46 g at 0.667 s, -0.23 g at 0.90 s) where the
    measured force gives +0.17 and -0.06 g."""
    return grf_implied_com_m(cfg, t, x_ref_m, "vx", "gait.com_forward")


def grf_implied_com_m(cfg, t, fit_to_m, axis: str, field: str) -> np.ndarray:
    """Centre-of-mass coordinate (m) at the times ``t`` (s) implied by the measured total GRF
    component ``ground_force_<axis>`` of both feet (Newton: a = F/m, m = subject01's 72.6 kg), its
    mean over the recorded cycle removed (zero mean acceleration over a steady cycle), integrated
    twice (trapezoid, 1 ms), the two constants fitted by least squares to ``fit_to_m``."""
    grf = read_mot(WALK_DIR / cfg.grf_file)
    mass = SUBJECT01_MASS_KG
    t = np.asarray(t, float)
    tf = np.arange(t[0], t[-1] + 5e-4, 1e-3)
    pc = continuation_for(cfg)
    ts = pc.source_time(tf) if pc is not None else tf
    total = grf[f"ground_force_{axis}"] + grf[f"1_ground_force_{axis}"]
    cyc = recorded_events(cfg)["cycle"]
    inside = (grf.time >= cyc["heel_strike_s"]) & (grf.time < cyc["next_heel_strike_s"])
    if not inside.any():
        raise KneeDrakeError(f"{field}: no recorded cycle in {grf.path}")
    a = (np.interp(ts, grf.time, total) - np.mean(total[inside])) / mass
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(tf))])
    p = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(tf))])
    pk = np.interp(t, tf, p)
    A = np.column_stack([np.ones_like(t), t - t[0]])
    c, *_ = np.linalg.lstsq(A, np.asarray(fit_to_m, float) - pk, rcond=None)
    return pk + A @ c


def recorded_com_height_m(cfg, t, z_geom_m) -> np.ndarray:
    """Whole-body centre-of-mass height (m) at the reference times ``t`` (s) that the measured
    ground reaction force implies (``gait.com_height: recorded_grf``).

    Newton: the vertical acceleration of the centre of mass is a = (F_R + F_L) / m - g, with the
    total measured vertical GRF of subject01 (both plates, 1 kHz; at the replayed time beyond the
    recording with the periodic continuation) and the subject's mass m = 72.6 kg (the acceleration
    does not depend on the body's mass, so it transfers to this 80 kg model). Over the recorded
    cycle (right heel strike to the next) the mean total force is 1.0036 body weights where steady
    walking needs exactly 1 (no net vertical acceleration over a cycle); that mean excess
    (0.035 m/s², a force-plate offset or a mass error of 0.4 %) is removed, otherwise it integrates
    to a 6 mm quadratic drift over 1.85 s. The acceleration is integrated twice; the two
    integration constants (the initial height and vertical velocity) are fitted by least squares
    to ``z_geom_m``, the centre-of-mass height of the geometric reference (feet on the floor), so
    the target keeps that reference's mean height and only its shape comes from the force
    record. Measured on the gait_acl settings (Dec 2026): the geometric reference differs from
    this path by 4.3 mm RMS (up to 9 mm) and accelerates upwards at +0.58 g at the left toe-off
    where the measured force says +0.12 g."""
    return grf_implied_com_m(cfg, t, z_geom_m, "vy", "gait.com_height")
