"""Install space (issue 16): `catkin_make install` into a temporary folder, then nodes started from it.

The workspace is built and used in a clean environment (only ROS itself: no devel space, no source
tree on PYTHONPATH, working directory elsewhere), so everything the node needs - its Python package,
config/detector.yaml, models/*.safetensors, the interpreter with torch - must come from the install
space. Run by tools/run_integration.sh (`make integration`); needs catkin_make and rosmaster.
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PKG = "social_active_perception"
VENV_PYTHON = os.path.join(ROOT, ".venv", "bin", "python")
pytestmark = pytest.mark.skipif(shutil.which("catkin_make") is None and not os.path.isdir("/opt/ros/noetic"),
                                reason="catkin_make not found")

# Publishes a TIAGo-like scan on /scan at 10 Hz until a DetectedPeople arrives on /detections
# (exit 0) or 60 s pass (exit 1). Runs with the install space's environment.
PROBE = r"""
import math, sys, time
import rospy
from sensor_msgs.msg import LaserScan
from social_active_perception.msg import DetectedPeople
got = []
rospy.init_node("probe", disable_signals=True)
pub = rospy.Publisher("scan", LaserScan, queue_size=1)
rospy.Subscriber("detections", DetectedPeople, got.append, queue_size=1)
n = 626
scan = LaserScan(angle_min=-1.92, angle_max=1.92, angle_increment=3.84 / (n - 1), range_min=0.05, range_max=25.0)
scan.header.frame_id = "base_laser_link"
scan.ranges = [3.0 + 0.5 * math.sin(0.02 * i) for i in range(n)]
deadline = time.time() + 60.0
while not got and time.time() < deadline:
    scan.header.stamp = rospy.Time.now()
    pub.publish(scan)
    time.sleep(0.1)
if not got:
    sys.exit("no DetectedPeople on /detections within 60 s")
print("PROBE_OK frame=%s people=%d" % (got[0].header.frame_id, len(got[0].poses)))
"""


def _ros_setup() -> str:
    try:
        with open(os.path.join(ROOT, ".stamps", "ros_setup"), encoding="utf-8") as f:
            return f.read().strip()
    except OSError:
        return "/opt/ros/noetic/setup.bash" if os.path.isfile("/opt/ros/noetic/setup.bash") else ""


def _clean_env(setup_files, **extra) -> dict:
    """The environment after `source`-ing ``setup_files`` in a shell that starts with almost nothing."""
    base = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/local/bin:/usr/bin:/bin",
            "LANG": "C.UTF-8", "ROS_LOG_DIR": extra.pop("ROS_LOG_DIR", "/tmp")}
    script = "set +u; " + "".join('source "%s"; ' % f for f in setup_files if f) + "env -0"
    out = subprocess.run(["bash", "-c", script], env=base, check=True, stdout=subprocess.PIPE).stdout
    env = dict(kv.split("=", 1) for kv in out.decode().split("\0") if "=" in kv)
    for shell_only in ("PWD", "OLDPWD", "SHLVL", "_"):  # catkin_make reads PWD as its workspace
        env.pop(shell_only, None)
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def install_space(tmp_path_factory):
    ws = tmp_path_factory.mktemp("install_ws")
    os.makedirs(str(ws / "src"))
    os.symlink(ROOT, str(ws / "src" / PKG))
    prefix = str(ws / "install")
    env = _clean_env([_ros_setup()])
    cmd = ["catkin_make", "-C", str(ws), "-DCMAKE_BUILD_TYPE=Release", "-DPYTHON_EXECUTABLE=" + VENV_PYTHON,
           "-DCMAKE_INSTALL_PREFIX=" + prefix, "install"]
    proc = subprocess.run(cmd, cwd=str(ws), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=900)
    log = proc.stdout.decode(errors="replace")
    assert proc.returncode == 0, "catkin_make install failed:\n" + log[-3000:]
    return {"prefix": prefix, "ws": str(ws), "log": log}


@pytest.fixture(scope="module")
def master(install_space):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log_dir = os.path.join(install_space["ws"], "log")
    env = _clean_env([_ros_setup(), os.path.join(install_space["prefix"], "setup.bash")],
                     ROS_MASTER_URI="http://127.0.0.1:%d" % port, ROS_LOG_DIR=log_dir, ROS_HOSTNAME="127.0.0.1")
    proc = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 30
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail("rosmaster did not start on port %d" % port)
    yield env
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(timeout=10)


def _node(prefix: str, name: str):
    return os.path.join(prefix, "lib", PKG, name)


def test_installed_scripts_run_the_venv_interpreter_and_the_data_is_installed(install_space):
    prefix = install_space["prefix"]
    share = os.path.join(prefix, "share", PKG)
    for sub in ("config/detector.yaml", "config/policy.yaml", "launch/tiago.launch", "rviz",
                "worlds", "models/dr_spaam_w0125_s4.safetensors", "models/learning/dqn_discover_map.safetensors",
                "models/reference_outputs.json", "package.xml", "msg/DetectedPeople.msg"):
        assert os.path.exists(os.path.join(share, sub)), sub
    scripts = sorted(os.listdir(os.path.join(prefix, "lib", PKG)))
    assert "dr_spaam_node" in scripts and "policy_node" in scripts
    for s in scripts:
        with open(_node(prefix, s), encoding="utf-8") as f:
            first = f.readline().strip()
        assert first.startswith("#!/") and first.endswith("/.venv/bin/python"), (s, first)
        assert os.access(_node(prefix, s), os.X_OK), s
    interpreter = first[2:]
    assert subprocess.run([interpreter, "-c", "import torch, rospy"]).returncode == 0


def test_the_installed_package_finds_its_data_in_share(install_space, tmp_path):
    env = _clean_env([_ros_setup(), os.path.join(install_space["prefix"], "setup.bash")])
    code = ("import social_active_perception.io_utils as u, social_active_perception.weights as w; "
            "print(u.__file__); print(u.PACKAGE_ROOT); print(w.read_metadata(u.package_path("
            "'models', 'dr_spaam_w0125_s4.safetensors'))['format'])")
    out = subprocess.run([VENV_PYTHON, "-c", code], env=env, cwd=str(tmp_path), check=True,
                         stdout=subprocess.PIPE).stdout.decode().split()
    prefix = os.path.realpath(install_space["prefix"])
    assert os.path.realpath(out[0]).startswith(os.path.join(prefix, "lib"))  # not the source tree
    assert os.path.realpath(out[1]) == os.path.join(prefix, "share", PKG)
    assert out[2] == "social_active_perception.dr_spaam.v1"


def _default_checkpoint() -> str:
    """The package-relative checkpoint of config/perception.yaml's ``default:`` pipeline."""
    from social_active_perception.perception.pipeline import DEFAULT_CONFIG_PATH, PipelineConfig

    return str(PipelineConfig.from_config(None, DEFAULT_CONFIG_PATH, {}).detector["checkpoint"])


def test_dr_spaam_node_from_the_install_space_publishes(install_space, master, tmp_path):
    prefix = install_space["prefix"]
    log = open(str(tmp_path / "node.log"), "w+")
    node = subprocess.Popen([_node(prefix, "dr_spaam_node"), "__name:=dr_spaam"], env=dict(master, PYTHONUNBUFFERED="1"),
                            cwd=str(tmp_path),
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        probe = subprocess.run([VENV_PYTHON, "-c", PROBE], env=master, cwd=str(tmp_path),
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=120)
        out = probe.stdout.decode(errors="replace")
        log.flush()
        with open(str(tmp_path / "node.log"), encoding="utf-8", errors="replace") as f:
            node_log = f.read()
        assert probe.returncode == 0, out + "\nnode log:\n" + node_log[-3000:]
        assert "PROBE_OK frame=base_laser_link" in out
        # the node used the installed model and config, not the source tree's: the checkpoint of
        # config/perception.yaml's default pipeline (whichever it names), under share/
        model = os.path.join(prefix, "share", PKG, _default_checkpoint())
        assert "checkpoint: " + model in node_log, node_log[-3000:]
        assert node.poll() is None
    finally:
        os.killpg(node.pid, signal.SIGTERM)
        node.wait(timeout=20)
        log.close()


@pytest.mark.parametrize("node, param, content, reason", [
    ("dr_spaam_node", "_checkpoint:=", b"garbage " * 64, "not a safetensors checkpoint"),
    ("dr_spaam_node", "_checkpoint:=", None, "no such checkpoint file"),
    ("dr_spaam_node", "_checkpoint:=", "models/learning/dqn_discover_map.safetensors", "expected 'social_active_perception.dr_spaam.v1'"),
    ("policy_node", "_policy:=dqn _model:=", b"\x80\x04 pickle", "torch pickle checkpoint"),
])
def test_a_bad_checkpoint_ends_the_node_with_one_fatal_line_and_exit_2(install_space, master, tmp_path, node, param, content,
                                                                       reason):
    bad = str(tmp_path / "bad.safetensors")
    if isinstance(content, bytes):
        with open(bad, "wb") as f:
            f.write(content)
    elif content is not None:  # a good file of the wrong kind
        bad = os.path.join(install_space["prefix"], "share", PKG, content)
    args = param.split(" ")
    args[-1] += bad
    proc = subprocess.run([_node(install_space["prefix"], node), "__name:=bad_" + node] + args,
                          env=master, cwd=str(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=120)
    out = proc.stdout.decode(errors="replace")
    assert proc.returncode == 2, out
    assert "Traceback" not in out
    fatal = [line for line in out.splitlines() if "bad configuration" in line]
    assert len(fatal) == 1 and bad in fatal[0] and reason in fatal[0], out
