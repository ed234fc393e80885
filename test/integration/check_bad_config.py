#!/usr/bin/env python3
"""rostest: each node started (its script, on this test's master) with a bad parameter or file exits
with status 2 and logs exactly one FATAL line naming the parameter or file, without a traceback
(issue 16: 17 of 58 bad configurations ended in a traceback, 4 were accepted silently)."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import unittest
from concurrent.futures import ThreadPoolExecutor

import rospkg
import rostest

PKG = "social_active_perception"
WORLD = "_world:=lab_queue"


def _files(folder):
    paths = {}
    for name, text in (("dt0.yaml", "simulation: {dt: 0}\n"), ("broken.yaml", "a: [\n")):
        paths[name] = os.path.join(folder, name)
        with open(paths[name], "w") as f:
            f.write(text)
    paths["garbage.pt"] = os.path.join(folder, "garbage.pt")
    with open(paths["garbage.pt"], "wb") as f:
        f.write(os.urandom(4000))
    paths["missing"] = os.path.join(folder, "missing.yaml")
    return paths


def cases(f):
    """(node, arguments, text the fatal line must contain)."""
    return [  # the full fuzz set of every key is test/unit/test_config_fuzz.py; here each node's paths
        ("stage_sim_node", [], "world"),
        ("stage_sim_node", [WORLD, "_people_rate:=0"], "~people_rate"),
        ("stage_sim_node", [WORLD, "_people_rate:=-5"], "~people_rate"),
        ("stage_sim_node", [WORLD, "_config:=" + f["missing"]], "missing.yaml"),
        ("stage_sim_node", [WORLD, "_config:=" + f["dt0.yaml"]], "dt must be"),
        ("stage_sim_node", [WORLD, "_config:=" + f["broken.yaml"]], "not valid YAML"),
        ("nav_server_node", ["_controller_frequency:=0"], "~controller_frequency"),
        ("nav_server_node", ["_tf_timeout:=.nan"], "~tf_timeout"),
        ("nav_server_node", ["_planner/robot_radius:=-1"], "robot_radius"),
        ("leg_classifier_node", ["_classifier/preset:=no_such_preset"], "no_such_preset"),
        ("leg_classifier_node", ["_classifier/smoothing/max_half_window:=100000"], "max_half_window"),
        ("dr_spaam_node", ["_nms_radius:=-1"], "nms_radius"),
        ("dr_spaam_node", ["_checkpoint:=" + f["garbage.pt"]], "garbage.pt"),
        ("dr_spaam_node", ["_perception_config:=" + f["missing"]], "~perception_config"),
        ("dr_spaam_node", ["_max_beams:=0"], "~max_beams"),
        ("synthetic_scan_node", ["_rate:=0"], "~rate"),
    ]


def run(i, node, args):
    # the package's script itself (what roslaunch starts; rosrun may find several copies in a workspace)
    cmd = [os.path.join(rospkg.RosPack().get_path(PKG), "scripts", node), "__name:=bad_config_%d" % i] + args
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as e:  # accepted silently: the node kept running
        return None, (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else (e.stdout or ""), ""
    return out.returncode, out.stdout, out.stderr


class TestBadConfig(unittest.TestCase):
    def test_every_bad_configuration_exits_2_with_one_line(self):
        folder = tempfile.mkdtemp(prefix="sap-bad-config-")
        todo = cases(_files(folder))
        with ThreadPoolExecutor(max_workers=4) as pool:  # 2 cores shared: a few at a time
            results = list(pool.map(lambda c: run(c[0], *c[1][:2]), enumerate(todo)))
        failures = []
        for (node, args, text), (rc, stdout, stderr) in zip(todo, results):
            fatal = [line for line in (stdout + stderr).splitlines() if "[FATAL]" in line]
            ok = (rc == 2 and len(fatal) == 1 and text in fatal[0] and "bad configuration" in fatal[0]
                  and "Traceback" not in stderr)
            if not ok:
                failures.append("%s %s: rc=%s fatal=%s stderr tail=%r" % (node, " ".join(args), rc, fatal,
                                                                         stderr[-300:]))
        self.assertEqual(failures, [], "\n".join(failures))


if __name__ == "__main__":
    rostest.rosrun(PKG, "check_bad_config", TestBadConfig, sys.argv)
