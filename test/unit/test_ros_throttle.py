"""FaultLog: throttling per fault kind, with a count of what was suppressed (fake clock, no ROS)."""
from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("rospy")

from social_active_perception.ros.throttle import FaultLog, fault_kind


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def make():
    clock, lines = Clock(), []
    return FaultLog(period=10.0, clock=clock, log=lambda level, text: lines.append((level, text)), prefix="/n: "), \
        clock, lines


def test_each_kind_has_its_own_window():
    faults, clock, lines = make()
    assert faults.warn("nan_origin", "map origin is NaN")
    assert faults.warn("bad_resolution", "resolution 0")  # another kind in the same window: printed
    assert not faults.warn("nan_origin", "map origin is NaN")
    assert lines == [("warn", "/n: map origin is NaN"), ("warn", "/n: resolution 0")]
    assert faults.suppressed("nan_origin") == 1 and faults.suppressed("bad_resolution") == 0


def test_the_first_line_after_the_window_counts_the_suppressed():
    faults, clock, lines = make()
    faults.error("too_many_beams", "scan has 100000 beams > max_beams 4096: skipped")
    for dt in (1.0, 2.0, 9.9):
        clock.t = 100.0 + dt
        assert not faults.error("too_many_beams", "scan has 100000 beams > max_beams 4096: skipped")
    clock.t = 110.0
    assert faults.error("too_many_beams", "scan has 99999 beams > max_beams 4096: skipped")
    assert lines[-1] == ("error", "/n: scan has 99999 beams > max_beams 4096: skipped "
                                  "(3 more 'too_many_beams' in the last 10 s)")
    assert faults.suppressed("too_many_beams") == 0
    clock.t = 125.0  # nothing suppressed since: no count
    faults.error("too_many_beams", "again")
    assert lines[-1] == ("error", "/n: again")


def test_per_call_period_and_bad_period():
    faults, clock, lines = make()
    faults.warn("blocked", "obstacle ahead", period=2.0)
    clock.t += 2.0
    assert faults.warn("blocked", "obstacle ahead", period=2.0)
    assert len(lines) == 2
    with pytest.raises(ValueError):
        FaultLog(period=0.0)


def test_fault_kind_ignores_numbers():
    assert fault_kind("scan has 100000 beams > max_beams 4096: skipped") == fault_kind(
        "scan has 7000 beams > max_beams 4096: skipped")
    assert fault_kind("wrong length: 5 ranges but 6 angles") != fault_kind("empty scan")
    assert fault_kind("value 1.5e-3 and nan") == "value # and #"


EVENTS = st.lists(st.tuples(st.sampled_from(["a", "b", "c"]), st.floats(0.0, 7.0)), max_size=60)


@given(events=EVENTS, period=st.floats(0.5, 10.0))
def test_property_each_kind_is_throttled_alone_and_every_fault_is_counted(events, period):
    """For any interleaving of kinds (time steps dt >= 0): a kind's line is written exactly when it is
    its first fault or ``period`` s passed since that kind's last line, whatever the other kinds do;
    each line counts the faults of its kind dropped since; written + counted + pending = all faults."""
    clock, lines = Clock(), []
    faults = FaultLog(period=period, clock=clock, log=lambda level, text: lines.append(text))
    last, dropped, expected = {}, {}, []
    for kind, dt in events:
        clock.t += dt
        due = kind not in last or clock.t - last[kind] >= period
        assert faults.warn(kind, kind) is due
        if due:
            n = dropped.get(kind, 0)
            expected.append(kind + (" (%d more '%s' in the last %.0f s)" % (n, kind, clock.t - last[kind]) if n else ""))
            last[kind], dropped[kind] = clock.t, 0
        else:
            dropped[kind] = dropped.get(kind, 0) + 1
        assert faults.suppressed(kind) == dropped[kind]
    assert lines == expected
    counted = sum(int(m.group(1)) for m in (re.search(r"\((\d+) more", t) for t in lines) if m)
    assert len(lines) + counted + sum(dropped.values()) == len(events)
