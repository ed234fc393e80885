"""RViz's automatic fixed frame: the choice, the polling and the command line (ros/fixed_frame.py)."""
from __future__ import annotations

from social_active_perception.ros.fixed_frame import choose_fixed_frame, poll_until, split_args


def test_auto_prefers_map_when_localised():
    frame, reason = choose_fixed_frame("auto", {"map": True, "odom": True}, 5.0)
    assert frame == "map" and "localised" in reason


def test_auto_falls_back_to_odom():
    assert choose_fixed_frame("auto", {"map": False, "odom": True}, 5.0)[0] == "odom"
    frame, reason = choose_fixed_frame("auto", {}, 2.0)
    assert frame == "odom" and "tf running" in reason


def test_explicit_frame_passes_through():
    assert choose_fixed_frame("base_link", {"map": True}, 5.0) == ("base_link", "requested")


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.t += s


def test_poll_stops_as_soon_as_map_is_reachable():
    clock = FakeClock()
    answers = iter([{"map": False, "odom": True}] * 3 + [{"map": True, "odom": True}])
    state = poll_until(lambda: next(answers), wait=5.0, poll=0.1, clock=clock, sleep=clock.sleep)
    assert state["map"] and abs(clock.t - 0.3) < 1e-9


def test_poll_gives_up_after_wait():
    clock = FakeClock()
    calls = []
    state = poll_until(lambda: calls.append(1) or {"odom": True}, wait=1.0, poll=0.25, clock=clock,
                       sleep=clock.sleep)
    assert state == {"odom": True} and clock.t >= 1.0 and len(calls) == 5


def test_split_args_separates_remaps_and_rviz_options():
    own, rviz, remaps = split_args(["--frame", "auto", "__name:=rviz", "--", "-d", "x.rviz",
                                    "move_base/plan:=/p"])
    assert own == ["--frame", "auto"]
    assert rviz == ["-d", "x.rviz"]
    assert remaps == ["__name:=rviz", "move_base/plan:=/p"]
