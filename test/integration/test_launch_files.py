"""roslaunch checks for every launch file (run by tools/run_integration.sh inside the ROS environment).

Each file must parse with its default arguments (roslaunch-check: XML, includes, $(find),
args) and every node it starts must be an executable that exists in its package.
"""
from __future__ import annotations

import glob
import os
import subprocess

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
LAUNCH_FILES = sorted(glob.glob(os.path.join(ROOT, "launch", "*.launch")))
TEST_FILES = sorted(glob.glob(os.path.join(ROOT, "test", "integration", "*.test")))


def test_there_are_launch_files():
    assert LAUNCH_FILES, "no launch/*.launch found"


@pytest.mark.parametrize("path", LAUNCH_FILES + TEST_FILES, ids=os.path.basename)
def test_roslaunch_check(path):
    import roslaunch.rlutil

    error = roslaunch.rlutil.check_roslaunch(path)
    assert error is None, error


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=os.path.basename)
def test_roslaunch_files_lists_only_package_files(path):
    out = subprocess.run(["roslaunch", "--files", path], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    files = out.stdout.split()
    assert os.path.realpath(path) in {os.path.realpath(f) for f in files}
    for f in files:
        assert os.path.isfile(f), f


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=os.path.basename)
def test_nodes_are_executable(path):
    import roslaunch.config
    import roslaunch.xmlloader
    import rospkg

    config = roslaunch.config.ROSLaunchConfig()
    roslaunch.xmlloader.XmlLoader().load(path, config, verbose=False)
    rp = rospkg.RosPack()
    for node in config.nodes:
        if node.package != "social_active_perception":
            continue
        exe = os.path.join(rp.get_path(node.package), "scripts", node.type)
        assert os.path.isfile(exe) and os.access(exe, os.X_OK), "%s: %s is not an executable script" % (path, exe)
