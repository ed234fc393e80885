"""`make demo`: start a real roscore on a free port, launch demo.launch, record a bag, print a summary.

Until the simulator, detector and policy exist, the demo plays a real LiDAR recording
(``../shared/data/real/leg_tracker_training/demo_stationary_simple_environment.bag``, training
data, never the evaluation bag) through the leg classifier, or, without ../shared/data, a
synthetic TIAGo scan. Outputs go to ``runs/<timestamp>/``: ``summary.json``, ``demo.bag``
(input and classified scans), and the logs of roscore and roslaunch.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from typing import Dict, List, Optional

import numpy as np

from social_active_perception.io_utils import PACKAGE_ROOT, atomic_write_json

DEMO_BAG = os.path.join("real", "leg_tracker_training", "demo_stationary_simple_environment.bag")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def shared_data_dir() -> str:
    return os.path.abspath(os.environ.get("SAP_SHARED_DATA", os.path.join(PACKAGE_ROOT, "..", "shared", "data")))


class Process:
    """A child in its own process group, logged to a file, stopped with SIGINT then SIGKILL."""

    def __init__(self, name: str, cmd: List[str], log_path: str, env: Dict[str, str]) -> None:
        self.name = name
        self.log = open(log_path, "wb")
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, env=env, start_new_session=True)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 15.0) -> Optional[int]:
        if self.alive():
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
            except ProcessLookupError:
                pass
        # The group may outlive its leader (rosbag's recorder closes its bag after the wrapper exits):
        # give it the same time, then kill what is left.
        deadline = time.time() + timeout
        while time.time() < deadline:
            try:
                os.killpg(self.proc.pid, 0)
            except (ProcessLookupError, PermissionError):
                break
            time.sleep(0.1)
        else:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        self.log.close()
        return self.proc.returncode


class Monitor:
    """Counts what the perception part publishes (runs inside this process as a rospy node)."""

    def __init__(self) -> None:
        import rospy
        from sensor_msgs.msg import LaserScan

        self.lock = threading.Lock()
        self.counts = {"scan_raw": 0, "scan_likely": 0, "scan_undefined": 0}
        self.likely_beams: List[int] = []
        self.undefined_beams: List[int] = []
        self.valid_beams: List[int] = []
        self.last_input = None
        for topic in self.counts:
            rospy.Subscriber(topic, LaserScan, self.on_scan, callback_args=topic, queue_size=50)

    def on_scan(self, msg, topic: str) -> None:
        r = np.asarray(msg.ranges, dtype=np.float32)
        with self.lock:
            self.counts[topic] += 1
            if topic == "scan_raw":
                self.last_input = time.time()
                self.valid_beams.append(int(np.isfinite(r).sum()))
            elif topic == "scan_likely":
                self.likely_beams.append(int(np.isfinite(r).sum()))
            else:
                self.undefined_beams.append(int(np.isfinite(r).sum()))

    def summary(self) -> Dict[str, object]:
        with self.lock:
            def mean(v):
                return round(float(np.mean(v)), 2) if v else 0.0

            return {
                "messages": dict(self.counts),
                "mean_valid_beams_per_scan": mean(self.valid_beams),
                "mean_likely_beams_per_scan": mean(self.likely_beams),
                "mean_undefined_beams_per_scan": mean(self.undefined_beams),
                "scans_with_likely_points": int(sum(1 for n in self.likely_beams if n > 0)),
            }


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", choices=["auto", "bag", "synthetic"], default="auto",
                    help="scan source (auto: the real demo bag when ../shared/data is there)")
    ap.add_argument("--rate", type=float, default=4.0, help="bag playback speed factor (default 4)")
    ap.add_argument("--duration", type=float, default=None,
                    help="max wall-clock seconds of the run (default: 60 for the bag, 15 for the synthetic scan)")
    ap.add_argument("--preset", default="thesis", help="leg classifier preset: thesis | adaptive")
    ap.add_argument("--out", default=None, help="output folder (default runs/<timestamp>)")
    args = ap.parse_args(argv)

    out = os.path.abspath(args.out or os.path.join(PACKAGE_ROOT, "runs", time.strftime("%Y%m%d-%H%M%S")))
    os.makedirs(out, exist_ok=True)
    bag = os.path.join(shared_data_dir(), DEMO_BAG)
    source = args.source
    if source == "auto":
        source = "bag" if os.path.isfile(bag) else "synthetic"
    if source == "bag" and not os.path.isfile(bag):
        print("[demo] ERROR: %s not found (set SAP_SHARED_DATA or use --source synthetic)" % bag, file=sys.stderr)
        return 2

    if args.duration is None:
        args.duration = 60.0 if source == "bag" else 15.0
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_HOSTNAME="127.0.0.1")
    env.pop("ROS_IP", None)
    os.environ.update(ROS_MASTER_URI=env["ROS_MASTER_URI"], ROS_HOSTNAME="127.0.0.1")
    print("[demo] roscore on port %d, source=%s, outputs in %s" % (port, source, out))
    procs: List[Process] = []
    t0 = time.time()
    status = "ok"
    try:
        procs.append(Process("roscore", ["roscore", "-p", str(port)], os.path.join(out, "roscore.log"), env))
        import rosgraph

        deadline = time.time() + 30
        while not rosgraph.is_master_online():
            if time.time() > deadline or not procs[0].alive():
                raise RuntimeError("roscore did not come up (see %s/roscore.log)" % out)
            time.sleep(0.2)
        launch = ["roslaunch", "social_active_perception", "demo.launch", "source:=" + source,
                  "bag:=" + bag, "rate:=%g" % args.rate, "preset:=" + args.preset]
        procs.append(Process("roslaunch", launch, os.path.join(out, "roslaunch.log"), env))
        record = ["rosbag", "record", "-O", os.path.join(out, "demo.bag"), "scan_raw", "scan_likely", "scan_undefined",
                  "points_likely", "points_undefined", "__name:=demo_recorder"]
        procs.append(Process("rosbag_record", record, os.path.join(out, "rosbag_record.log"), env))

        import rospy

        rospy.init_node("demo_monitor", disable_signals=True)
        monitor = Monitor()
        deadline = t0 + args.duration
        while time.time() < deadline:
            if not procs[1].alive():
                raise RuntimeError("roslaunch exited early (see %s/roslaunch.log)" % out)
            last = monitor.last_input
            if last is not None and time.time() - last > 3.0:
                break  # the bag finished playing
            time.sleep(0.2)
        else:
            if monitor.last_input is None:
                raise RuntimeError("no scan arrived on scan_raw within %.0f s" % args.duration)
        time.sleep(0.5)  # let the last classified scans arrive
        summary = monitor.summary()
    except (RuntimeError, OSError) as e:
        status = "error: %s" % e
        summary = {}
    finally:
        if "rospy" in sys.modules:
            sys.modules["rospy"].signal_shutdown("demo finished")
        for p in reversed(procs):
            p.stop()
    summary.update(status=status, source=source, preset=args.preset, wall_time_s=round(time.time() - t0, 1),
                   outputs={"folder": out, "bag": os.path.join(out, "demo.bag")})
    if source == "bag":
        summary["input_bag"] = bag
    atomic_write_json(os.path.join(out, "summary.json"), summary)
    print("[demo] summary:\n" + json.dumps(summary, indent=2, sort_keys=True))
    if status != "ok":
        print("[demo] FAILED: %s" % status, file=sys.stderr)
        return 1
    m = summary["messages"]
    if m["scan_likely"] == 0 or m["scan_undefined"] == 0:
        print("[demo] FAILED: the classifier published nothing", file=sys.stderr)
        return 1
    print("[demo] done in %.0f s: %d scans in, %d classified; outputs in %s"
          % (summary["wall_time_s"], m["scan_raw"], m["scan_likely"], out))
    return 0
