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


def _params(path, *argv):
    """The parameters a launch file sets with command-line ``argv`` (``name:=value``), as a dict."""
    import roslaunch.config
    import roslaunch.xmlloader

    config = roslaunch.config.ROSLaunchConfig()
    roslaunch.xmlloader.XmlLoader().load(path, config, argv=list(argv), verbose=False)
    return {k: p.value for k, p in config.params.items()}


TIAGO = os.path.join(ROOT, "launch", "tiago.launch")


def test_tiago_launch_defaults_run_the_perception_configs_default_pipeline():
    # '' = config/perception.yaml's `default:` (whatever it names); no key of the pipeline overridden
    p = _params(TIAGO)
    assert p["/dr_spaam/pipeline"] == ""
    for key in ("checkpoint", "conf_thresh", "static_scene", "stride", "nms_radius", "classifier", "tracker"):
        assert "/dr_spaam/" + key not in p, key
    assert p["/dr_spaam/veto_preset"] == ""  # '' = the pipeline's fusion
    assert "/active_perception_policy/conf_thresh" not in p  # the policy's own default (0.35)
    assert p["/leg_classifier/classifier/preset"] == "approach"


@pytest.mark.parametrize("argv, pipeline", [
    (("pipeline:=geometric",), "geometric"),
    (("pipeline:=dr_spaam", "classifier_preset:=approach"), "dr_spaam"),
    (("hybrid:=true", "classifier_preset:=thesis"), "hybrid_thesis"),  # legacy: the thesis' hybrid
    (("hybrid:=true", "pipeline:=geometric"), "hybrid_approach"),  # hybrid wins, as documented
])
def test_tiago_launch_pipeline_argument_reaches_the_detector(argv, pipeline):
    assert _params(TIAGO, *argv)["/dr_spaam/pipeline"] == pipeline


def test_tiago_launch_overrides_are_set_only_when_given():
    p = _params(TIAGO, "static_scene:=true", "checkpoint:=models/drow3_w0125_s4.safetensors", "conf_thresh:=0.5")
    assert p["/dr_spaam/static_scene"] is True
    assert p["/dr_spaam/checkpoint"] == "models/drow3_w0125_s4.safetensors"
    assert p["/dr_spaam/conf_thresh"] == 0.5 and p["/active_perception_policy/conf_thresh"] == 0.5


@pytest.mark.parametrize("name", ["", "geometric", "dr_spaam", "thesis", "hybrid_approach"])
def test_tiago_launch_pipeline_names_in_its_doc_resolve(name):
    # the names tiago.launch and the README offer exist in config/perception.yaml (or are built by pipeline.py)
    from social_active_perception.perception.pipeline import DEFAULT_CONFIG_PATH, PipelineConfig

    config = PipelineConfig.from_config(name or None, DEFAULT_CONFIG_PATH, {})
    assert config.detector_kind in ("dr_spaam", "geometric")
    if name == "geometric":
        assert config.detector_kind == "geometric"
