"""RViz's fixed frame chosen when RViz starts: ``map`` once the robot is localised in it, else ``odom``.

RViz cannot change its fixed frame by itself, and with ``map`` it draws nothing until the map ->
odom transform exists (no map yet, AMCL not started or not initialised). ``fixed_frame:=auto``
(tiago.launch's default) therefore starts RViz through ``rviz_fixed_frame``: it waits up to
``--wait`` s (default 5) for a *fresh* tf ``map -> base_footprint`` (newer than ``--max-age``,
default 1 s: a transform published once and then stopped is not localisation) and starts
``rviz -f map`` if it came, ``rviz -f odom`` otherwise, logging which and why. A frame other than
``auto`` is passed through unchanged (no wait). ``record_rviz --fixed-frame auto`` asks the same
question through ``python -m social_active_perception.ros.fixed_frame --print``.

    rviz_fixed_frame [--frame auto|FRAME] [--base-frame base_footprint] [--wait 5] [--print] -- RVIZ_ARGS

Everything after ``--`` and every ``name:=value`` remap (roslaunch's ``__name:=``, topic remaps) goes
to rviz. The choice itself (:func:`choose_fixed_frame`) is ROS-free and unit-tested; the tf wait
(:func:`reachable_frames`) and the command need a ROS master.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

AUTO = "auto"
PREFERRED = ("map", "odom")  # in order: the first one that reaches the base wins


def choose_fixed_frame(requested: str, reachable: Dict[str, bool], wait: float,
                       base_frame: str = "base_footprint") -> Tuple[str, str]:
    """The fixed frame for RViz and the reason, for ``requested`` (a frame or ``auto``).

    ``reachable[frame]``: a fresh tf ``frame -> base_frame`` arrived within ``wait`` s.
    """
    if requested != AUTO:
        return requested, "requested"
    if reachable.get("map"):
        return "map", "tf map -> %s is available (the robot is localised)" % base_frame
    if reachable.get("odom"):
        return "odom", ("no fresh tf map -> %s within %.1f s (no map or not localised yet); restart RViz "
                        "or pass fixed_frame:=map once localised" % (base_frame, wait))
    return "odom", ("neither map nor odom reaches %s within %.1f s: is the robot's tf running? "
                    "(odom, the frame that appears first)" % (base_frame, wait))


def poll_until(check: Callable[[], Dict[str, bool]], wait: float, poll: float = 0.1,
               clock: Callable[[], float] = time.monotonic,
               sleep: Callable[[float], None] = time.sleep) -> Dict[str, bool]:
    """Call ``check`` until its first preferred frame is reachable or ``wait`` s passed; its last answer."""
    deadline = clock() + max(0.0, wait)
    while True:
        state = check()
        if state.get(PREFERRED[0]) or clock() >= deadline:
            return state
        sleep(poll)


def reachable_frames(base_frame: str, wait: float, max_age: float,
                     frames: Sequence[str] = PREFERRED) -> Dict[str, bool]:
    """Which of ``frames`` reach ``base_frame`` by a tf newer than ``max_age`` s (needs rospy initialised)."""
    import rospy
    import tf2_ros

    buffer = tf2_ros.Buffer(cache_time=rospy.Duration(10.0))
    tf2_ros.TransformListener(buffer)

    def check() -> Dict[str, bool]:
        state = {}
        for frame in frames:
            try:
                t = buffer.lookup_transform(frame, base_frame, rospy.Time(0))
            except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException):
                state[frame] = False
                continue
            age = (rospy.Time.now() - t.header.stamp).to_sec()
            state[frame] = age <= max_age
        return state

    return poll_until(check, wait, sleep=lambda s: rospy.sleep(s) if not rospy.is_shutdown() else None)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rviz_fixed_frame", description=__doc__.split("\n")[0])
    p.add_argument("--frame", default=AUTO, help="the fixed frame, or auto (default): map if localised, else odom")
    p.add_argument("--base-frame", default="base_footprint", help="the robot's base frame (default base_footprint)")
    p.add_argument("--wait", type=float, default=5.0, help="s to wait for tf map -> base (default 5)")
    p.add_argument("--max-age", type=float, default=1.0, help="s, an older transform does not count (default 1)")
    p.add_argument("--print", action="store_true", help="print the chosen frame and exit (no RViz)")
    p.add_argument("--rviz", default="rviz", help="the RViz executable (default rviz)")
    return p


def split_args(argv: Sequence[str]) -> Tuple[List[str], List[str], List[str]]:
    """(own options, rviz options after ``--``, ``name:=value`` remaps) of a command line."""
    own: List[str] = []
    rviz: List[str] = []
    remaps: List[str] = []
    after = False
    for a in argv:
        if ":=" in a and not a.startswith("-"):
            remaps.append(a)
        elif a == "--" and not after:
            after = True
        elif after:
            rviz.append(a)
        else:
            own.append(a)
    return own, rviz, remaps


def main(argv: Optional[List[str]] = None) -> int:
    own, rviz_args, remaps = split_args(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(own)
    for name in ("wait", "max_age"):
        if not getattr(args, name) >= 0:
            print("rviz_fixed_frame: --%s must be >= 0, got %r" % (name.replace("_", "-"), getattr(args, name)),
                  file=sys.stderr)
            return 2
    frame, reason = args.frame, "requested"
    if args.frame == AUTO:
        import rospy

        # anonymous, and without roslaunch's __name:= (that name is RViz's once we exec it)
        rospy.init_node("rviz_fixed_frame", anonymous=True, disable_signals=True,
                        argv=[a for a in remaps if not a.startswith("__")])
        state = reachable_frames(args.base_frame, args.wait, args.max_age)
        frame, reason = choose_fixed_frame(args.frame, state, args.wait, args.base_frame)
        rospy.loginfo("rviz_fixed_frame: fixed frame %s: %s", frame, reason)
        rospy.signal_shutdown("fixed frame chosen")
    if args.print:
        print(frame, flush=True)
        return 0
    print("[rviz_fixed_frame] rviz -f %s (%s)" % (frame, reason), file=sys.stderr, flush=True)
    cmd = [args.rviz] + rviz_args + ["-f", frame] + remaps
    try:
        os.execvp(cmd[0], cmd)
    except OSError as e:
        print("rviz_fixed_frame: cannot start %s: %s" % (cmd[0], e), file=sys.stderr)
        return 2
    return 0  # not reached


if __name__ == "__main__":
    sys.exit(main())
