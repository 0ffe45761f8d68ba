"""Health check 'patella_seat' of the muscle walk (knee_drake.gait.patella_seat, docs/gait.md
"Round 7"): a patella pulled hard by its tendon with (almost) no PF contact has left the groove;
the walk stops with that message (gait.tracking.with_patella_seat) instead of a later SAP error."""

import math
from types import SimpleNamespace

import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import EventStatus

import knee_drake.gait.tracking as tracking
from knee_drake.gait.patella_seat import (PATELLA_SEAT_MIN_CONTACT_RATIO, PATELLA_SEAT_MIN_TENDON_N,
                                          patella_seat_check, patella_seat_failure)


def test_rule_seated_and_unseated():
    # the committed walk's worst seated sample (PF / PT = 0.485 at 1.38 s, PT 1.41 kN): seated
    assert patella_seat_failure(0.485 * 1410.0, 1410.0, 1.38) is None
    # the cop walk at 0.91 s (PF 0 N under 2.99 kN): off the groove, named with both forces and the time
    msg = patella_seat_failure(0.0, 2989.0, 0.91)
    assert msg is not None and "monitor 'patella_seat'" in msg and "left the trochlear groove" in msg
    assert "2989 N" in msg and "t = 0.9100 s" in msg
    # below the tendon limit nothing is judged (a slack or light tendon needs no contact)
    assert patella_seat_failure(0.0, 0.99 * PATELLA_SEAT_MIN_TENDON_N, 0.5) is None
    # the ratio's edge: just above passes, just below fails
    pt = 2000.0
    assert patella_seat_failure(1.001 * PATELLA_SEAT_MIN_CONTACT_RATIO * pt, pt, 0.5) is None
    assert patella_seat_failure(0.999 * PATELLA_SEAT_MIN_CONTACT_RATIO * pt, pt, 0.5) is not None
    # non-finite forces fail
    assert "non-finite" in patella_seat_failure(math.nan, 2000.0, 0.5)


def test_no_patella_no_check():
    assert patella_seat_check(SimpleNamespace(knee=None)) is None
    assert patella_seat_check(SimpleNamespace(knee=SimpleNamespace(patella=None, tendons=None))) is None
    mon = object()
    assert tracking.with_patella_seat(SimpleNamespace(knee=None), mon) is mon


class _Ctx:
    def __init__(self, t):
        self.t = t

    def get_time(self):
        return self.t


@pytest.fixture
def combined(monkeypatch):
    """with_patella_seat around a monitor that never fails, the seat check failing after 0.9 s."""
    plant = MultibodyPlant(0.0)
    plant.Finalize()
    calls = []

    def seat(ctx):
        calls.append(ctx.get_time())
        return patella_seat_failure(0.0 if ctx.get_time() > 0.9 else 900.0, 2500.0, ctx.get_time())

    monkeypatch.setattr(tracking, "patella_seat_check", lambda fb: seat)

    def monitor(ctx):
        return EventStatus.DidNothing()

    monitor.check_now = monitor
    return tracking.with_patella_seat(SimpleNamespace(plant=plant), monitor, period_s=0.005), calls


def test_monitor_stops_with_the_message(combined):
    mon, calls = combined
    ok = mon(_Ctx(0.5))
    assert ok.severity() != ok.Severity.kFailed
    mon(_Ctx(0.501))  # within the period: not checked again
    assert calls == [0.5]
    bad = mon(_Ctx(0.95))
    assert bad.severity() == bad.Severity.kFailed and "left the trochlear groove" in bad.message()
    now = mon.check_now(_Ctx(0.951))  # the final-state check runs whatever the time
    assert now.severity() == now.Severity.kFailed
