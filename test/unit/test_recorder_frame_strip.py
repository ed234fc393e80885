"""The frame strip of a recorded video (ros/recorder.py: rviz_frames.png of `make demo`)."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from social_active_perception.ros.recorder import (
    MAP_FREE_RGB,
    RecorderError,
    colour_pixel_count,
    content_box,
    ffmpeg_frame_strip_command,
    frame_strip_times,
    make_frame_strip,
    probe_video,
    read_image_rgb,
)


def test_frame_strip_command_line():
    cmd = ffmpeg_frame_strip_command("/r/rviz.mp4", "/r/rviz_frames.png", 48.5, frames=4, width=800, ffmpeg="ff")
    assert cmd == [
        "ff", "-nostdin", "-hide_banner", "-loglevel", "error", "-y", "-i", "/r/rviz.mp4",
        "-vf",
        "drawtext=text='t = %{pts\\:hms}':x=12:y=12:fontsize=36:fontcolor=white:box=1:boxcolor=black@0.6:boxborderw=8,"
        "fps=4/48.5,scale=800:-2,tile=1x4",
        "-frames:v", "1", "-update", "1", "/r/rviz_frames.png",
    ]


def test_frame_strip_command_options_and_bad_input():
    vf = ffmpeg_frame_strip_command("v.mp4", "o.png", 10.0, frames=3, width=None, fontsize=12)
    vf = vf[vf.index("-vf") + 1]
    assert vf.endswith(",fps=3/10,tile=1x3") and "scale" not in vf and "fontsize=12" in vf
    # the time is drawn before fps= picks the frames: it is each frame's own time
    assert vf.index("drawtext") < vf.index("fps=")
    for bad in ({"frames": 0}, {"duration": 0.0}, {"duration": float("nan")}, {"width": 801}, {"width": 0}):
        kw = dict({"duration": 10.0}, **bad)
        with pytest.raises(ValueError):
            ffmpeg_frame_strip_command("v.mp4", "o.png", **kw)


def test_frame_strip_command_crops_before_labelling():
    cmd = ffmpeg_frame_strip_command("v.mp4", "o.png", 20.0, frames=2, width=None, crop=(352, 179, 924, 396))
    vf = cmd[cmd.index("-vf") + 1]
    assert vf.startswith("crop=924:396:352:179,drawtext=") and vf.endswith(",fps=2/20,tile=1x2")
    for bad in ((0, 0, 0, 10), (-1, 0, 10, 10)):
        with pytest.raises(ValueError):
            ffmpeg_frame_strip_command("v.mp4", "o.png", 20.0, crop=bad)


def test_content_box_is_the_map_region_without_stray_pixels():
    img = np.zeros((100, 200, 3), dtype=np.uint8)
    img[20:61, 50:151] = MAP_FREE_RGB          # the map: x 50..150, y 20..60
    img[90, 5] = MAP_FREE_RGB                  # a stray pixel of the same colour (panel text)
    img[30:40, 60:70] = (0, 255, 0)            # points on the map do not matter
    assert content_box(img, margin=0) == (50, 20, 100, 40)  # 101 x 41 px rounded down to even
    assert content_box(img, margin=10) == (40, 10, 120, 60)
    assert content_box(img, margin=100) == (0, 0, 200, 100)  # clipped to the image
    assert content_box(np.zeros((10, 10, 3), dtype=np.uint8)) is None


def test_frame_strip_times_are_the_middles_of_equal_parts():
    assert frame_strip_times(48.0, 4) == [6.0, 18.0, 30.0, 42.0]
    assert frame_strip_times(10.0, 1) == [5.0]
    with pytest.raises(ValueError):
        frame_strip_times(0.0, 4)
    with pytest.raises(ValueError):
        frame_strip_times(10.0, 0)


needs_ffmpeg = pytest.mark.skipif(shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None,
                                  reason="ffmpeg not installed")


@needs_ffmpeg
def test_make_frame_strip_tiles_evenly_spaced_frames(tmp_path):
    """A 4 s video, red / green / blue / white for 1 s each: the 4-frame strip shows them in order."""
    video = str(tmp_path / "v.mp4")
    parts = "".join("color=c=%s:s=160x120:r=10:d=1[c%d];" % (c, i) for i, c in enumerate(["red", "green", "blue", "white"]))
    subprocess.run(["ffmpeg", "-nostdin", "-loglevel", "error", "-y", "-filter_complex",
                    parts + "[c0][c1][c2][c3]concat=n=4:v=1:a=0", "-c:v", "mpeg4", "-q:v", "2", video],
                   check=True, timeout=60)
    out = tmp_path / "strip.png"
    info = make_frame_strip(video, str(out), frames=4, width=None, fontsize=10)
    assert info["path"] == str(out) and info["video_duration"] == pytest.approx(4.0, abs=0.11) and info["crop"] is None
    assert info["times"] == pytest.approx([0.5, 1.5, 2.5, 3.5], abs=0.02)
    assert probe_video(str(out))["width"] == 160 and probe_video(str(out))["height"] == 480
    img = read_image_rgb(str(out))
    colours = [(255, 0, 0), (0, 128, 0), (0, 0, 255), (255, 255, 255)]
    for k, rgb in enumerate(colours):
        tile = img[120 * k + 40: 120 * (k + 1)]  # below the time label
        assert colour_pixel_count(tile, rgb, 40) == tile.shape[0] * tile.shape[1], "tile %d is not %s" % (k, rgb)
    assert not list(tmp_path.glob(".tmp-frame-strip-*"))


@needs_ffmpeg
def test_make_frame_strip_of_a_missing_video_fails_cleanly(tmp_path):
    with pytest.raises(RecorderError):
        make_frame_strip(str(tmp_path / "missing.mp4"), str(tmp_path / "s.png"))
    assert not (tmp_path / "s.png").exists()
