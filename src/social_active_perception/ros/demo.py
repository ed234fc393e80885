"""`make demo`: the simulated active-perception run, recorded headlessly.

Starts a real roscore on a free port and ``launch/demo.launch`` (stage_sim_node in a lab world of
thesis 6.2 (default: group vs single target), nav_server_node, leg classifier (preset ``approach``) +
DR-SPAAM, the deterministic policy), records RViz under Xvfb (MP4 + PNG snapshots), a ROS 1 bag of
the run, and the policy's JSON-lines log; when the policy has taken its actions it scores the run
against the simulator's ground truth (people found, accuracy Eq 6.1, false people, actions, time)
and plots it. Outputs in ``runs/<timestamp>/``.

After the run (offline) it shows and measures thesis 6.3 (issue 7: points turn from UNDEFINED to
LIKELY as the robot approaches people):

- ``rviz_frames.png``: ``--strip-frames`` (default 4) frames evenly spaced over ``rviz.mp4``, top
  to bottom, each labelled with its video time (``recorder.make_frame_strip``);
- the approach table from ``demo.bag`` (``evaluation/demo_approach.py``): LIKELY / UNDEFINED points
  within 0.3 m of each ground-truth person per laser-person distance band, the LIKELY share per
  band, per person and overall, in ``summary.json`` (``approach``), printed, and plotted in
  ``approach.png``.

``--source bag`` keeps the first demo: a real LiDAR recording
(``../shared/data/real/leg_tracker_training/demo_stationary_simple_environment.bag``, training
data, never the evaluation bag) played through the perception part only.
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
from typing import Any, Dict, List, Optional

import numpy as np

from social_active_perception.io_utils import PACKAGE_ROOT, atomic_write_json, read_jsonl

DEMO_BAG = os.path.join("real", "leg_tracker_training", "demo_stationary_simple_environment.bag")
BAG_TOPICS = ["scan_raw", "scan_likely", "scan_undefined", "points_likely", "points_undefined", "detections",
              "dr_spaam_detections", "policy/decision", "policy/goal", "policy/clusters", "move_base/plan",
              "mobile_base_controller/odom", "/tf", "/tf_static", "sim/people", "map"]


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
    """Listens to the run (inside this process, a rospy node): scans, decisions, ground truth."""

    def __init__(self) -> None:
        import rospy
        from sensor_msgs.msg import LaserScan

        from social_active_perception.msg import PolicyDecision, SimPeople

        self.lock = threading.Lock()
        self.counts = {"scan_raw": 0, "scan_likely": 0, "scan_undefined": 0}
        self.likely_beams: List[int] = []
        self.undefined_beams: List[int] = []
        self.last_input: Optional[float] = None
        self.decisions: List[Any] = []
        self.truth: List[Any] = []  # (time, positions (N,2), ids)
        for topic in self.counts:
            rospy.Subscriber(topic, LaserScan, self.on_scan, callback_args=topic, queue_size=50)
        rospy.Subscriber("policy/decision", PolicyDecision, self.on_decision, queue_size=50)
        rospy.Subscriber("sim/people", SimPeople, self.on_people, queue_size=5)

    def on_scan(self, msg, topic: str) -> None:
        n = int(np.isfinite(np.asarray(msg.ranges, dtype=np.float32)).sum())
        with self.lock:
            self.counts[topic] += 1
            if topic == "scan_raw":
                self.last_input = time.time()
            elif topic == "scan_likely":
                self.likely_beams.append(n)
            else:
                self.undefined_beams.append(n)

    def on_decision(self, msg) -> None:
        with self.lock:
            self.decisions.append(msg)

    def on_people(self, msg) -> None:
        pos = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.people], dtype=float).reshape(-1, 2)
        ids = [int(p.id) for p in msg.people]
        with self.lock:
            self.truth.append((msg.header.stamp.to_sec(), pos, ids))
            del self.truth[:-600]

    def perception_summary(self) -> Dict[str, Any]:
        with self.lock:
            def mean(v):
                return round(float(np.mean(v)), 2) if v else 0.0

            return {"messages": dict(self.counts), "mean_likely_beams_per_scan": mean(self.likely_beams),
                    "mean_undefined_beams_per_scan": mean(self.undefined_beams),
                    "scans_with_likely_points": int(sum(1 for n in self.likely_beams if n > 0))}

    def truth_at(self, t: float):
        with self.lock:
            if not self.truth:
                return np.zeros((0, 2)), []
            k = int(np.argmin([abs(s - t) for s, _, _ in self.truth]))
            return self.truth[k][1], self.truth[k][2]


def score_run(log_path: str, monitor: Monitor, match_radius: float = 0.5) -> Dict[str, Any]:
    """People found / false people of the run from the policy log and the ground truth (Eq 6.1)."""
    from social_active_perception.evaluation.episode import match_to_truth
    from social_active_perception.evaluation.metrics import accuracy_eq_6_1

    found: Dict[int, int] = {}
    false_places: List[np.ndarray] = []
    per_step = []
    n_true = 0
    records = read_jsonl(log_path)
    for rec in records:
        people = np.asarray(rec["state_after"]["people"], dtype=float).reshape(-1, 2)
        truth, ids = monitor.truth_at(float(rec["time"]))
        n_true = max(n_true, len(ids))
        di, ti, un = match_to_truth(people, truth, match_radius)
        for t in ti.tolist():
            found.setdefault(ids[t], int(rec["step"]) + 1)
        for p in people[un]:
            if not false_places or np.min(np.hypot(*(np.asarray(false_places) - p).T)) > match_radius:
                false_places.append(p)
        per_step.append({"step": rec["step"], "action": rec["decision"]["action_name"], "outcome": rec["outcome"],
                         "people_detected": len(people), "found_so_far": len(found),
                         "reward": rec["reward"]["delta_reward"], "cumulative_reward": rec["reward"]["cumulative_reward"]})
    acc = accuracy_eq_6_1([len(found)], n_true, [len(false_places)]) if records else float("nan")
    return {"actions": len(records), "true_people": n_true, "people_found": len(found),
            "found_at_action": {str(k): v for k, v in sorted(found.items())}, "false_people": len(false_places),
            "accuracy_eq_6_1": acc, "steps": per_step}


def plot_run(score: Dict[str, Any], path: str) -> Optional[str]:
    if not score["steps"]:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [s["step"] + 1 for s in score["steps"]]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    ax[0].plot(steps, [s["found_so_far"] for s in score["steps"]], "o-", label="ground-truth people found")
    ax[0].plot(steps, [s["people_detected"] for s in score["steps"]], "s--", label="people detected (policy)")
    ax[0].axhline(score["true_people"], color="grey", lw=0.8, ls=":", label="people in the world")
    ax[0].set_xlabel("action")
    ax[0].legend(fontsize=8)
    ax[1].plot(steps, [s["cumulative_reward"] for s in score["steps"]], "o-")
    ax[1].set_xlabel("action")
    ax[1].set_ylabel("cumulative reward (Eq 5.10)")
    for s, x in zip(score["steps"], steps):
        ax[1].annotate(s["action"].replace("GO_", ""), (x, s["cumulative_reward"]), fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def frame_strip(video: str, path: str, frames: int = 4, snapshot: Optional[str] = None) -> Dict[str, Any]:
    """``rviz_frames.png``: ``frames`` frames evenly spaced over the video, with their times; cropped
    to the map as it appears in ``snapshot`` (a PNG of the same screen) when it is found there,
    else the whole screen scaled to 800 px wide."""
    from social_active_perception.ros.recorder import content_box, make_frame_strip, read_image_rgb

    crop = content_box(read_image_rgb(snapshot)) if snapshot and os.path.isfile(snapshot) else None
    return make_frame_strip(video, path, frames=frames, width=None if crop else 800, crop=crop)


def approach(bag: str, plot_path: str) -> Dict[str, Any]:
    """The approach table of the run's bag (LIKELY share per distance band), plotted to ``plot_path``."""
    from social_active_perception.evaluation.demo_approach import bag_approach_table, plot_approach

    table = bag_approach_table(bag)
    table["plot"] = plot_approach(table, plot_path)
    return table


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", choices=["sim", "bag"], default="sim", help="sim: the full run; bag: perception on a real bag")
    ap.add_argument("--world", default="lab_group_vs_single", help="simulator world (default: thesis 6.2 group vs single target, where the UNDEFINED -> LIKELY change on approach shows)")
    ap.add_argument("--scenario", default="DANGER", choices=["DANGER", "DISCOVER"])
    ap.add_argument("--actions", type=int, default=5, help="policy actions before the run ends (default 5)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--preset", default="approach",
                    help="leg classifier preset: thesis | adaptive | denoised | approach (default: UNDEFINED -> LIKELY on approach)")
    ap.add_argument("--checkpoint", default="", help="detector checkpoint (default: perception.launch's)")
    ap.add_argument("--no-detector", action="store_true", help="leg classifier only")
    ap.add_argument("--hybrid", action="store_true",
                    help="detector on scan_likely (the thesis' hybrid) instead of the raw scan")
    ap.add_argument("--no-record", action="store_true", help="no RViz video")
    ap.add_argument("--strip-frames", type=int, default=4, help="frames of the video in rviz_frames.png (default 4)")
    ap.add_argument("--rate", type=float, default=4.0, help="bag playback speed factor (--source bag)")
    ap.add_argument("--duration", type=float, default=None,
                    help="max wall-clock seconds (default: 240 for sim, 60 for the bag)")
    ap.add_argument("--out", default=None, help="output folder (default runs/<timestamp>)")
    args = ap.parse_args(argv)
    if args.strip_frames < 1:
        ap.error("--strip-frames must be >= 1")

    out = os.path.abspath(args.out or os.path.join(PACKAGE_ROOT, "runs", time.strftime("%Y%m%d-%H%M%S")))
    os.makedirs(out, exist_ok=True)
    bag = os.path.join(shared_data_dir(), DEMO_BAG)
    if args.source == "bag" and not os.path.isfile(bag):
        print("[demo] ERROR: %s not found (set SAP_SHARED_DATA)" % bag, file=sys.stderr)
        return 2
    duration = args.duration if args.duration is not None else (240.0 if args.source == "sim" else 60.0)
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_HOSTNAME="127.0.0.1")
    env.pop("ROS_IP", None)
    os.environ.update(ROS_MASTER_URI=env["ROS_MASTER_URI"], ROS_HOSTNAME="127.0.0.1")
    log_path = os.path.join(out, "policy_log.jsonl")
    print("[demo] roscore on port %d, source=%s, outputs in %s" % (port, args.source, out))
    procs: List[Process] = []
    recorder = None
    t0 = time.time()
    status = "ok"
    summary: Dict[str, Any] = {}
    monitor = None
    try:
        procs.append(Process("roscore", ["roscore", "-p", str(port)], os.path.join(out, "roscore.log"), env))
        import rosgraph

        deadline = time.time() + 30
        while not rosgraph.is_master_online():
            if time.time() > deadline or not procs[0].alive():
                raise RuntimeError("roscore did not come up (see %s/roscore.log)" % out)
            time.sleep(0.2)
        launch = ["roslaunch", "social_active_perception", "demo.launch", "source:=" + args.source,
                  "bag:=" + bag, "rate:=%g" % args.rate, "preset:=" + args.preset, "world:=" + args.world,
                  "scenario:=" + args.scenario, "max_actions:=%d" % args.actions, "seed:=%d" % args.seed,
                  "log_file:=" + log_path, "detector:=%s" % str(not args.no_detector).lower(),
                  "hybrid:=%s" % str(args.hybrid).lower()]
        if args.checkpoint:
            launch.append("checkpoint:=" + args.checkpoint)
        procs.append(Process("roslaunch", launch, os.path.join(out, "roslaunch.log"), env))
        record = ["rosbag", "record", "-O", os.path.join(out, "demo.bag"), "__name:=demo_recorder"] + BAG_TOPICS
        procs.append(Process("rosbag_record", record, os.path.join(out, "rosbag_record.log"), env))

        import rospy

        rospy.init_node("demo_monitor", disable_signals=True)
        monitor = Monitor()
        if args.source == "sim" and not args.no_record:
            from social_active_perception.ros.recorder import RvizRecorder

            recorder = RvizRecorder(out, fps=10.0)
            recorder.__enter__()
        deadline = t0 + duration
        next_snapshot = time.time() + 10.0
        while time.time() < deadline:
            if not procs[1].alive():
                raise RuntimeError("roslaunch exited early (see %s/roslaunch.log)" % out)
            if args.source == "bag":
                if monitor.last_input is not None and time.time() - monitor.last_input > 3.0:
                    break  # the bag finished playing
            elif len(monitor.decisions) >= args.actions:
                break
            if recorder is not None and time.time() >= next_snapshot:
                recorder.snapshot("step_%02d" % len(monitor.decisions))
                next_snapshot = time.time() + 20.0
            time.sleep(0.2)
        else:
            if args.source == "sim":
                print("[demo] warning: %d of %d actions within %.0f s" % (len(monitor.decisions), args.actions, duration))
        time.sleep(1.0)
        if recorder is not None:
            recorder.snapshot("final")
        summary["perception"] = monitor.perception_summary()
        if args.source == "sim":
            summary["run"] = score_run(log_path, monitor)
    except Exception as e:  # report, then clean up: the demo must never leave processes behind
        status = "error: %s: %s" % (type(e).__name__, e)
    finally:
        if recorder is not None:
            try:
                recorder.__exit__(None, None, None)
            except Exception as e:  # keep stopping the rest
                status = status if status != "ok" else "error: recording: %s" % e
        if "rospy" in sys.modules:
            sys.modules["rospy"].signal_shutdown("demo finished")
        for p in reversed(procs):
            p.stop()
    outputs = {"folder": out, "bag": os.path.join(out, "demo.bag")}
    if args.source == "sim":
        outputs["policy_log"] = log_path
        if recorder is not None:
            outputs["video"] = os.path.join(out, "rviz.mp4")
            outputs["snapshots"] = sorted(os.path.join(out, f) for f in os.listdir(out) if f.endswith(".png"))
        if "run" in summary:
            plot = plot_run(summary["run"], os.path.join(out, "run_summary.png"))
            if plot:
                outputs["plot"] = plot
        if recorder is not None and os.path.isfile(outputs["video"]):
            try:
                strip = frame_strip(outputs["video"], os.path.join(out, "rviz_frames.png"), args.strip_frames,
                                    recorder.snapshots[-1] if recorder.snapshots else None)
                summary["frame_strip"] = strip
                outputs["frame_strip"] = strip["path"]
            except Exception as e:  # the run is recorded; say what is missing
                status = status if status != "ok" else "error: frame strip: %s: %s" % (type(e).__name__, e)
        if os.path.isfile(outputs["bag"]):
            try:
                summary["approach"] = approach(outputs["bag"], os.path.join(out, "approach.png"))
                outputs["approach_plot"] = summary["approach"]["plot"]
            except Exception as e:
                status = status if status != "ok" else "error: approach table: %s: %s" % (type(e).__name__, e)
    summary.update(status=status, source=args.source, world=args.world, scenario=args.scenario,
                   classifier_preset=args.preset, wall_time_s=round(time.time() - t0, 1), outputs=outputs)
    atomic_write_json(os.path.join(out, "summary.json"), summary)
    shown = {k: v for k, v in summary.items() if k not in ("run", "approach")}
    if "run" in summary:
        shown["run"] = {k: v for k, v in summary["run"].items() if k != "steps"}
    if "approach" in summary:
        shown["approach"] = {"trend": summary["approach"]["trend"], "scans": summary["approach"]["scans"]}
    print("[demo] summary:\n" + json.dumps(shown, indent=2, sort_keys=True))
    if "approach" in summary:
        from social_active_perception.evaluation.demo_approach import format_table

        print("[demo] " + format_table(summary["approach"]))
    if status != "ok":
        print("[demo] FAILED: %s" % status, file=sys.stderr)
        return 1
    m = summary["perception"]["messages"]
    if m["scan_likely"] == 0:
        print("[demo] FAILED: the classifier published nothing", file=sys.stderr)
        return 1
    if args.source == "sim" and summary["run"]["actions"] == 0:
        print("[demo] FAILED: the policy took no action", file=sys.stderr)
        return 1
    print("[demo] done in %.0f s; outputs in %s" % (summary["wall_time_s"], out))
    for k in ("video", "frame_strip", "bag", "policy_log", "plot", "approach_plot"):
        if k in outputs:
            print("  %-13s %s" % (k, outputs[k]))
    return 0
