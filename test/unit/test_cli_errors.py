"""Offline commands on bad inputs (issue 16: all 9 bad inputs of detect_bag / evaluate_detector gave
a traceback; the output was written only after the last scan): one line naming the file or topic,
exit 2, checked before the run; detect_bag writes complete chunks as it goes."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from social_active_perception.cli_io import ChunkedJsonlWriter, check_output_path
from social_active_perception.config_checks import ConfigError
from social_active_perception.io_utils import package_path
from social_active_perception.perception.calibration import main as calibrate_main
from social_active_perception.perception.dr_spaam import evaluate_cli, train_cli
from social_active_perception.sim.bag_writer import simulate_to_bag
from social_active_perception.sim.simulator import Simulator


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    bag = str(d / "run.bag")
    counts = simulate_to_bag(Simulator.from_world("lab_group_vs_single", seed=3), bag, duration=1.0)
    raw = open(bag, "rb").read()
    paths = {"bag": bag, "n_scans": counts["/scan_raw"], "dir": str(d / "a_dir.bag"), "missing": str(d / "none.bag")}
    os.makedirs(paths["dir"])
    for name, data in (("garbage.bag", os.urandom(5000)), ("truncated.bag", raw[: len(raw) // 2]),
                       ("garbage.pt", os.urandom(3000)), ("a_file", b"x")):
        with open(str(d / name), "wb") as f:
            f.write(data)
        paths[name] = str(d / name)
    with zipfile.ZipFile(str(d / "nobag.zip"), "w") as zf:
        zf.writestr("readme.txt", "no bag here")
    paths["nobag.zip"] = str(d / "nobag.zip")
    paths["out"] = str(d / "out.jsonl")
    return paths


def _fails(main, argv, capsys, *names, code=2):
    with pytest.raises(SystemExit) as err:
        main(argv)
    assert err.value.code == code
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    errors = [line for line in lines if ": error: " in line]
    assert len(errors) == 1 and not any("Traceback" in line for line in lines), lines
    for name in names:
        assert name in errors[0], (name, errors[0])
    return errors[0]


def _detect(files, bag=None, **kw):
    args = [bag or files["bag"], "--scan-topic", kw.pop("topic", "/scan_raw"), "--no-progress",
            "--out", kw.pop("out", files["out"])]
    for k, v in kw.items():
        args += ["--" + k.replace("_", "-"), str(v)]
    return args


@pytest.mark.parametrize("case", ["missing", "garbage.bag", "truncated.bag", "dir", "nobag.zip"])
def test_detect_bag_bad_bags(files, capsys, case):
    line = _fails(evaluate_cli.detect_main, _detect(files, bag=files[case], pipeline="template"), capsys, files[case])
    assert line.startswith("detect_bag: error: ")
    assert not os.path.exists(files["out"])  # nothing written, nothing half-written


def test_detect_bag_bad_topic_checkpoint_and_out(files, capsys):
    _fails(evaluate_cli.detect_main, _detect(files, topic="/nope", pipeline="template"), capsys, "/nope", "/scan_raw")
    _fails(evaluate_cli.detect_main, _detect(files, pipeline="dr_spaam", checkpoint=files["missing"] + ".pt"),
           capsys, "--checkpoint", "none.bag.pt")
    _fails(evaluate_cli.detect_main, _detect(files, pipeline="dr_spaam", checkpoint=files["garbage.pt"]),
           capsys, "--checkpoint", "garbage.pt", "cannot load")
    _fails(evaluate_cli.detect_main, _detect(files, out=os.path.join(files["a_file"], "x.jsonl")), capsys,
           "--out", "is not a directory")
    _fails(evaluate_cli.detect_main, _detect(files, out=files["dir"]), capsys, "--out", "is a directory")
    _fails(evaluate_cli.detect_main, _detect(files, conf_thresh=2), capsys, "--conf-thresh")
    assert not os.path.exists(files["out"])


def test_detect_bag_writes_chunks_as_it_goes_and_keeps_them_when_interrupted(files, capsys, monkeypatch):
    real = evaluate_cli.load_pipeline

    def load(name, checkpoint, classifier="thesis"):
        inner = real(name, checkpoint, classifier)
        calls = []

        def pipeline(*args):
            calls.append(1)
            if len(calls) == 8:
                raise KeyboardInterrupt
            return inner(*args)
        return pipeline

    monkeypatch.setattr(evaluate_cli, "load_pipeline", load)
    with pytest.raises(SystemExit) as err:
        evaluate_cli.detect_main(_detect(files, pipeline="template", chunk=3))
    assert err.value.code == 130
    text = open(files["out"], encoding="utf-8").read()
    assert text.endswith("\n")
    records = [json.loads(x) for x in text.splitlines()]
    assert len(records) == 7  # every scan done before the interruption
    assert "holds the 7 scans done" in capsys.readouterr().err
    assert not os.path.exists(files["out"] + ".part")
    os.unlink(files["out"])


def test_detect_bag_full_run_matches_the_scan_count(files):
    evaluate_cli.detect_main(_detect(files, pipeline="template", chunk=4))
    records = [json.loads(x) for x in open(files["out"], encoding="utf-8")]
    assert len(records) == files["n_scans"] and all(set(r) == {"stamp", "frame_id", "detections"} for r in records)
    os.unlink(files["out"])


def test_evaluate_detector_bad_inputs(files, capsys):
    ev = evaluate_cli.evaluate_main
    gt = ["--scan-topic", "/scan_raw", "--gt-topic", "/sim/people", "--pipeline", "template"]
    _fails(ev, [files["missing"]] + gt, capsys, files["missing"])
    _fails(ev, [files["truncated.bag"]] + gt, capsys, files["truncated.bag"], "truncated")
    _fails(ev, [files["bag"], "--scan-topic", "/scan_raw", "--gt-topic", "/no_gt"], capsys, "/no_gt")
    _fails(ev, [files["bag"]] + gt[:4] + ["--pipeline", "dr_spaam", "--checkpoint", files["garbage.pt"]], capsys,
           "--checkpoint")
    _fails(ev, [files["bag"]] + gt + ["--json", os.path.join(files["a_file"], "r.json")], capsys, "--json")
    _fails(ev, ["--checkpoint", files["garbage.pt"]], capsys, "--checkpoint", "garbage.pt")  # the full report
    _fails(ev, ["--ablation", files["garbage.pt"]], capsys, "--ablation", "LABEL=PATH")
    _fails(ev, ["--ablation", "e0=" + files["missing"]], capsys, "--ablation", "no such checkpoint")
    _fails(ev, ["--pipelines", "no_such_pipeline"], capsys, "--pipeline", "no_such_pipeline")
    _fails(ev, ["--json", os.path.join(files["a_file"], "r.json")], capsys, "--json")


def test_other_commands_check_their_inputs_first(files, capsys):
    _fails(train_cli.main, ["--out", os.path.join(files["a_file"], "m.pt")], capsys, "--out")
    _fails(train_cli.main, ["--out", files["out"] + ".pt", "--init", files["missing"]], capsys, "--init")
    _fails(train_cli.main, ["--out", files["out"] + ".pt", "--init", files["garbage.pt"]], capsys, "--init", "cannot load")
    _fails(calibrate_main, ["--bag", files["garbage.bag"], "--out", files["out"] + ".yaml"], capsys, "garbage.bag")
    _fails(calibrate_main, ["--world", "no_such_world", "--out", files["out"] + ".yaml"], capsys, "no_such_world")
    _fails(calibrate_main, ["--out", os.path.join(files["a_file"], "c.yaml")], capsys, "--out")


def test_scripts_exit_2_with_one_line(files):
    env = dict(os.environ, PYTHONPATH=package_path("src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    for script, args in (("detect_bag", [files["garbage.bag"], "--scan-topic", "/scan", "--out", files["out"]]),
                         ("simulate_to_bag", ["no_such_world", files["out"] + ".bag"])):
        out = subprocess.run([sys.executable, package_path("scripts", script)] + args, capture_output=True, text=True,
                             timeout=120, env=env)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1 and lines[0].startswith(script + ": error: "), out.stderr


def test_chunked_writer_fsyncs_complete_chunks_and_renames_at_the_end(tmp_path):
    path = str(tmp_path / "sub" / "o.jsonl")
    with ChunkedJsonlWriter(path, chunk_lines=2) as w:
        for i in range(5):
            w.write({"i": i})
        part = open(path + ".part", encoding="utf-8").read()
        assert part == '{"i": 0}\n{"i": 1}\n{"i": 2}\n{"i": 3}\n' and w.written == 4
        assert not os.path.exists(path)
    assert [json.loads(x)["i"] for x in open(path, encoding="utf-8")] == list(range(5))
    assert not os.path.exists(path + ".part")
    with pytest.raises(ConfigError, match="is a directory"):
        check_output_path(str(tmp_path))
    assert np.isclose(os.path.getsize(path), sum(len('{"i": %d}\n' % i) for i in range(5)))
