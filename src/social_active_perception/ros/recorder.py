"""Headless RViz recording: Xvfb + rviz (software OpenGL) + ffmpeg x11grab -> MP4 and PNG snapshots.

Used as a library against a running ROS master::

    with RvizRecorder("runs/x") as rec:        # Xvfb, rviz, ffmpeg are running from here
        time.sleep(5.0)
        rec.snapshot("approach")                # runs/x/approach.png
    # leaving the block stops ffmpeg with SIGINT (the MP4 is finalised), then rviz and Xvfb

and as the command ``record_rviz --out DIR --duration S [--snapshots t1,t2]`` (``main`` below).

Each child runs in its own process group and is stopped by group (SIGINT / SIGTERM, then SIGKILL),
so nothing is left running. Times (duration, snapshots) are wall-clock seconds since the video
started: the video is grabbed from the screen in real time, whatever the ROS clock does. RViz itself
follows ``/use_sim_time`` (it reads the parameter from the master), so recording a simulation works
like recording the robot.

The robot footprint (a disc of ``footprint_radius`` around ``base_footprint``, topic
``footprint_marker``) is published, latched and frame-locked, by a ``rostopic pub`` child, because
RViz has no display that draws a circle around a frame without a topic.

This module does not import rospy: only subprocesses, plus ``rosgraph`` to check the master.
Pure helpers (display choice, command lines, image checks) are unit-tested in
``test/unit/test_recorder.py``; the frame strip of a finished video (:func:`make_frame_strip`, used
by ``make demo`` for ``rviz_frames.png``) in ``test/unit/test_recorder_frame_strip.py``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np
import yaml

from social_active_perception.io_utils import atomic_write_json, atomic_write_text, package_path

DEFAULT_CONFIG = package_path("rviz", "active_perception.rviz")
DEFAULT_SIZE = (1280, 720)
DEFAULT_FPS = 10.0
FOOTPRINT_TOPIC = "footprint_marker"
FOOTPRINT_RADIUS = 0.275
"""m, TIAGo base (PMB-2) footprint radius (config/sim.yaml robot/footprint_radius)."""
MAP_FREE_RGB = (104, 104, 110)
"""Colour of the map's free cells in ``rviz/active_perception.rviz`` (measured on the demo's PNG
snapshots): :func:`content_box` crops the frame strip to the map with it."""
X11_SOCKET_DIR = "/tmp/.X11-unix"
X_LOCK_DIR = "/tmp"


class RecorderError(RuntimeError):
    """A recording could not start or did not finish (missing program, crashed child, ...)."""


# --------------------------------------------------------------------------- pure helpers


def display_is_free(number: int, socket_dir: str = X11_SOCKET_DIR, lock_dir: str = X_LOCK_DIR) -> bool:
    """True when neither the X socket ``socket_dir/X<n>`` nor the lock ``lock_dir/.X<n>-lock`` exists."""
    return not (
        os.path.exists(os.path.join(socket_dir, "X%d" % number))
        or os.path.exists(os.path.join(lock_dir, ".X%d-lock" % number))
    )


def free_display(
    start: int = 90,
    count: int = 400,
    socket_dir: str = X11_SOCKET_DIR,
    lock_dir: str = X_LOCK_DIR,
    exclude: Iterable[int] = (),
) -> int:
    """The first display number >= ``start`` (of ``count``) that no X server uses and not in ``exclude``."""
    skip = set(int(e) for e in exclude)
    for n in range(int(start), int(start) + int(count)):
        if n not in skip and display_is_free(n, socket_dir, lock_dir):
            return n
    raise RecorderError("no free X display number in [%d, %d)" % (start, start + count))


def parse_size(text: str) -> Tuple[int, int]:
    """``'1280x720'`` -> ``(1280, 720)``; both even (yuv420p) and positive."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not m:
        raise ValueError("size must look like 1280x720, got %r" % (text,))
    w, h = int(m.group(1)), int(m.group(2))
    if w <= 0 or h <= 0 or w % 2 or h % 2:
        raise ValueError("size %dx%d: width and height must be positive and even (yuv420p)" % (w, h))
    return w, h


def parse_times(text: str) -> List[float]:
    """``'2,5.5'`` -> ``[2.0, 5.5]`` (sorted, non-negative, finite); ``''`` -> ``[]``."""
    out: List[float] = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        t = float(part)
        if not math.isfinite(t) or t < 0.0:
            raise ValueError("snapshot time must be a finite number >= 0, got %r" % part)
        out.append(t)
    return sorted(out)


def pick_video_codec(encoders_text: str) -> str:
    """``libx264`` when ``ffmpeg -encoders`` lists it, else ``mpeg4`` (always built into ffmpeg)."""
    for line in encoders_text.splitlines():
        fields = line.split()
        if len(fields) >= 2 and fields[0].startswith("V") and fields[1] == "libx264":
            return "libx264"
    return "mpeg4"


def xvfb_command(display: int, size: Tuple[int, int] = DEFAULT_SIZE, depth: int = 24, xvfb: str = "Xvfb") -> List[str]:
    """Xvfb on ``:display`` with one screen of ``size`` (no TCP, GLX for RViz's software OpenGL)."""
    return [
        xvfb, ":%d" % display, "-screen", "0", "%dx%dx%d" % (size[0], size[1], depth),
        "-nolisten", "tcp", "-noreset", "+extension", "GLX",
    ]


def resolve_auto_frame(env: Dict[str, str], wait: float = 5.0) -> str:
    """``map`` if the robot is localised in it, else ``odom`` (ros/fixed_frame.py, in a child: no rospy here)."""
    cmd = [sys.executable, "-m", "social_active_perception.ros.fixed_frame", "--print", "--wait", str(wait)]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, env=env,
                             timeout=wait + 30.0)
    except subprocess.TimeoutExpired:
        raise RecorderError("choosing the fixed frame (%s) did not finish" % " ".join(cmd)) from None
    frame = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else ""
    if out.returncode != 0 or not frame:
        raise RecorderError("choosing the fixed frame failed (exit %d): %s" % (out.returncode, out.stderr.strip()[-500:]))
    return frame


def rviz_command(config: str, fixed_frame: Optional[str] = None, rviz: str = "rviz") -> List[str]:
    """``rviz -d config [-f frame]``."""
    cmd = [rviz, "-d", config]
    if fixed_frame:
        cmd += ["-f", fixed_frame]
    return cmd


def ffmpeg_record_command(
    display: int,
    out_path: str,
    fps: float = DEFAULT_FPS,
    size: Tuple[int, int] = DEFAULT_SIZE,
    codec: str = "libx264",
    ffmpeg: str = "ffmpeg",
) -> List[str]:
    """x11grab of the whole screen at ``fps`` into an MP4 (yuv420p, plays everywhere).

    libx264: ``-preset veryfast -crf 23`` (cheap on 2 cores); mpeg4: ``-q:v 4``. ``+faststart``
    moves the index to the front when ffmpeg finalises the file on SIGINT / ``q``.
    """
    if fps <= 0:
        raise ValueError("fps must be > 0, got %r" % fps)
    cmd = [
        ffmpeg, "-nostdin", "-hide_banner", "-loglevel", "error", "-y",
        "-f", "x11grab", "-draw_mouse", "0", "-framerate", "%g" % fps,
        "-video_size", "%dx%d" % size, "-i", ":%d.0+0,0" % display,
        "-c:v", codec,
    ]
    if codec == "libx264":
        cmd += ["-preset", "veryfast", "-crf", "23"]
    else:
        cmd += ["-q:v", "4"]
    cmd += ["-pix_fmt", "yuv420p", "-r", "%g" % fps, "-movflags", "+faststart", out_path]
    return cmd


def ffmpeg_snapshot_command(
    display: int, out_path: str, size: Tuple[int, int] = DEFAULT_SIZE, ffmpeg: str = "ffmpeg"
) -> List[str]:
    """One frame of the screen as PNG."""
    return [
        ffmpeg, "-nostdin", "-hide_banner", "-loglevel", "error", "-y",
        "-f", "x11grab", "-draw_mouse", "0", "-video_size", "%dx%d" % size, "-i", ":%d.0+0,0" % display,
        "-frames:v", "1", "-update", "1", out_path,
    ]


def ffmpeg_grab_raw_command(display: int, size: Tuple[int, int] = DEFAULT_SIZE, ffmpeg: str = "ffmpeg") -> List[str]:
    """One frame of the screen as raw rgb24 on stdout (:func:`rgb_from_raw`)."""
    return [
        ffmpeg, "-nostdin", "-hide_banner", "-loglevel", "error",
        "-f", "x11grab", "-draw_mouse", "0", "-video_size", "%dx%d" % size, "-i", ":%d.0+0,0" % display,
        "-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "rgb24", "-",
    ]


def frame_strip_times(duration: float, frames: int = 4) -> List[float]:
    """Video times (s) of the frames :func:`ffmpeg_frame_strip_command` picks: the middle of each of
    ``frames`` equal parts of ``duration`` (within one video frame: ffmpeg's ``fps=N/duration``
    keeps, for output slot k, the last input frame nearest to ``k * duration / N``)."""
    if not (duration > 0 and math.isfinite(duration)):
        raise ValueError("duration must be a finite number > 0, got %r" % (duration,))
    if int(frames) < 1:
        raise ValueError("frames must be >= 1, got %r" % (frames,))
    step = float(duration) / int(frames)
    return [round((k + 0.5) * step, 3) for k in range(int(frames))]


def content_box(
    image: np.ndarray, rgb: Sequence[int] = MAP_FREE_RGB, tolerance: int = 6, min_share: float = 0.3, margin: int = 12
) -> Optional[Tuple[int, int, int, int]]:
    """``(x, y, w, h)`` (px, w and h even) of the region where colour ``rgb`` fills the image: the
    columns and rows holding at least ``min_share`` of the best column's / row's pixels of that
    colour (stray anti-aliased pixels elsewhere do not count), grown by ``margin`` and clipped to
    the image. None when the colour is absent."""
    img = np.asarray(image)
    m = np.max(np.abs(img[..., :3].astype(np.int16) - np.asarray(rgb, dtype=np.int16)), axis=-1) <= tolerance
    cols, rows = m.sum(axis=0), m.sum(axis=1)
    if cols.max(initial=0) == 0:
        return None
    xs = np.nonzero(cols >= min_share * cols.max())[0]
    ys = np.nonzero(rows >= min_share * rows.max())[0]
    h_img, w_img = m.shape
    x0, x1 = max(0, int(xs[0]) - margin), min(w_img, int(xs[-1]) + 1 + margin)
    y0, y1 = max(0, int(ys[0]) - margin), min(h_img, int(ys[-1]) + 1 + margin)
    w, h = (x1 - x0) // 2 * 2, (y1 - y0) // 2 * 2
    if w <= 0 or h <= 0:
        return None
    return x0, y0, w, h


def ffmpeg_frame_strip_command(
    video: str,
    out_path: str,
    duration: float,
    frames: int = 4,
    width: Optional[int] = 800,
    fontsize: int = 36,
    crop: Optional[Tuple[int, int, int, int]] = None,
    ffmpeg: str = "ffmpeg",
) -> List[str]:
    """One PNG of ``frames`` frames evenly spaced over ``video`` (``duration`` s, from ffprobe), tiled
    top to bottom, each labelled with its video time (``t = HH:MM:SS.mmm``, drawn before the frames
    are picked, so it is the frame's own time; times: :func:`frame_strip_times`).

    Filters: ``crop=w:h:x:y`` (only with ``crop`` = (x, y, w, h) px, e.g. :func:`content_box`),
    ``drawtext`` (the time, top left on a dark box), ``fps=N/duration`` (one frame per part),
    ``scale=width:-2`` (omitted when ``width`` is None), ``tile=1xN``; ``-frames:v 1`` keeps the
    first tile.
    """
    n = int(frames)
    if n < 1:
        raise ValueError("frames must be >= 1, got %r" % (frames,))
    if not (duration > 0 and math.isfinite(duration)):
        raise ValueError("duration must be a finite number > 0, got %r" % (duration,))
    if width is not None and (int(width) <= 0 or int(width) % 2):
        raise ValueError("width must be positive and even, got %r" % (width,))
    filters = []
    if crop is not None:
        x, y, w, h = (int(v) for v in crop)
        if w <= 0 or h <= 0 or x < 0 or y < 0:
            raise ValueError("crop must be (x >= 0, y >= 0, w > 0, h > 0), got %r" % (crop,))
        filters.append("crop=%d:%d:%d:%d" % (w, h, x, y))
    filters += [
        "drawtext=text='t = %%{pts\\:hms}':x=12:y=12:fontsize=%d:fontcolor=white:box=1:boxcolor=black@0.6:boxborderw=8"
        % int(fontsize),
        "fps=%d/%s" % (n, "%.6g" % float(duration)),
    ]
    if width is not None:
        filters.append("scale=%d:-2" % int(width))
    filters.append("tile=1x%d" % n)
    return [
        ffmpeg, "-nostdin", "-hide_banner", "-loglevel", "error", "-y", "-i", video,
        "-vf", ",".join(filters), "-frames:v", "1", "-update", "1", out_path,
    ]


def footprint_marker_yaml(radius: float = FOOTPRINT_RADIUS, frame: str = "base_footprint") -> str:
    """visualization_msgs/Marker (YAML for ``rostopic pub``): a flat translucent disc of ``radius``.

    Frame-locked, so RViz moves it with ``frame`` at every frame; drawn 5 cm below the floor so
    the scan points (z ~ 0) stay on top in the top-down view.
    """
    msg = {
        "header": {"frame_id": frame},
        "ns": "footprint", "id": 0, "type": 3, "action": 0,  # CYLINDER, ADD
        "pose": {"position": {"x": 0.0, "y": 0.0, "z": -0.05}, "orientation": {"w": 1.0}},
        "scale": {"x": 2.0 * radius, "y": 2.0 * radius, "z": 0.02},
        "color": {"r": 1.0, "g": 0.65, "b": 0.0, "a": 0.45},
        "frame_locked": True,
    }
    return json.dumps(msg, sort_keys=True)  # JSON is YAML


def footprint_command(radius: float = FOOTPRINT_RADIUS, topic: str = FOOTPRINT_TOPIC, rostopic: str = "rostopic") -> List[str]:
    """``rostopic pub -l`` of :func:`footprint_marker_yaml` (latched; stays up until stopped)."""
    return [rostopic, "pub", "-l", topic, "visualization_msgs/Marker", footprint_marker_yaml(radius)]


PLAN_DISPLAY_CLASS = "rviz/Path"
FIXED_FRAME_TARGET = "<Fixed Frame>"
"""RViz's ``Target Frame`` value for a view that stays where it is put (no frame followed)."""


def _displays(displays: List[Dict[str, Any]]) -> Iterable[Dict[str, Any]]:
    for d in displays or []:
        yield d
        yield from _displays(d.get("Displays", []))


def view_config(
    text: str,
    fixed_frame: Optional[str] = None,
    center: Optional[Tuple[float, float]] = None,
    scale: Optional[float] = None,
    size: Optional[Tuple[int, int]] = None,
    frame_rate: Optional[float] = None,
    target_frame: Optional[str] = None,
    plan_topic: Optional[str] = None,
    hide_docks: bool = False,
) -> str:
    """An RViz config (YAML text) with overrides; unchanged keys keep their values.

    ``fixed_frame``; the top-down view's ``target_frame`` (the frame it follows, e.g.
    ``base_footprint``; :data:`FIXED_FRAME_TARGET` = a fixed view) and ``center`` (m: the view's
    X, Y, an offset from the target frame when one is followed) and ``scale`` (px per m); the
    window ``size``; the render ``frame_rate`` (Hz); the topic of every ``rviz/Path`` display
    (``plan_topic``, e.g. PAL's ``/move_base/GlobalPlanner/plan``); ``hide_docks`` removes the
    panels (Displays; a recording shows the 3D view only)."""
    cfg = yaml.safe_load(text)
    if not isinstance(cfg, dict) or "Visualization Manager" not in cfg:
        raise ValueError("not an RViz config (no 'Visualization Manager')")
    vm = cfg["Visualization Manager"]
    if fixed_frame:
        vm.setdefault("Global Options", {})["Fixed Frame"] = fixed_frame
    if frame_rate is not None:
        vm.setdefault("Global Options", {})["Frame Rate"] = int(math.ceil(frame_rate))
    view = vm.setdefault("Views", {}).setdefault("Current", {})
    if target_frame:
        view["Target Frame"] = target_frame
    if center is not None:
        view["X"], view["Y"] = float(center[0]), float(center[1])
    if scale is not None:
        view["Scale"] = float(scale)
    if plan_topic:
        for d in _displays(vm.get("Displays", [])):
            if d.get("Class") == PLAN_DISPLAY_CLASS:
                d["Topic"] = plan_topic
    geom = cfg.setdefault("Window Geometry", {})
    if size is not None:
        geom["Width"], geom["Height"], geom["X"], geom["Y"] = int(size[0]), int(size[1]), 0, 0
    if hide_docks:  # RViz does not apply "Hide Left Dock" at load time: drop the panels instead
        cfg["Panels"] = []
        geom["Hide Left Dock"] = True
        geom["Hide Right Dock"] = True
    return yaml.safe_dump(cfg, sort_keys=False, default_flow_style=False)


def black_share(image: np.ndarray, level: int = 8) -> float:
    """Fraction of pixels whose every channel is <= ``level`` (near black)."""
    img = np.asarray(image)
    return float(np.count_nonzero(np.max(img[..., :3], axis=-1) <= level)) / float(img.shape[0] * img.shape[1])


def frame_is_rendered(image: np.ndarray, max_black: float = 0.25) -> bool:
    """True when less than ``max_black`` of the screen is near black: before RViz's first render the
    X screen and the empty 3D view are black (the black first frame of the old recordings); after
    it the view shows its background (40; 40; 48 here), the map and the panels (thin black map
    walls are a small share)."""
    return black_share(image) < max_black


def rgb_from_raw(data: bytes, size: Tuple[int, int]) -> np.ndarray:
    """Raw rgb24 bytes -> (height, width, 3) uint8 array."""
    w, h = size
    arr = np.frombuffer(data, dtype=np.uint8)
    if arr.size != w * h * 3:
        raise ValueError("expected %d bytes for %dx%d rgb24, got %d" % (w * h * 3, w, h, arr.size))
    return arr.reshape(h, w, 3)


def colour_pixel_count(image: np.ndarray, rgb: Sequence[int], tolerance: int = 40) -> int:
    """Number of pixels within ``tolerance`` (max abs difference per channel) of colour ``rgb``."""
    diff = np.abs(image[..., :3].astype(np.int16) - np.asarray(rgb, dtype=np.int16)[None, None, :])
    return int(np.count_nonzero(np.max(diff, axis=-1) <= tolerance))


def differing_pixel_fraction(a: np.ndarray, b: np.ndarray, tolerance: int = 8) -> float:
    """Fraction of pixels whose colour differs by more than ``tolerance`` in some channel."""
    if a.shape != b.shape:
        raise ValueError("images differ in shape: %s vs %s" % (a.shape, b.shape))
    diff = np.max(np.abs(a[..., :3].astype(np.int16) - b[..., :3].astype(np.int16)), axis=-1)
    return float(np.count_nonzero(diff > tolerance)) / float(diff.size)


def parse_ffprobe(text: str) -> Dict[str, Any]:
    """``ffprobe -show_streams -count_frames -of json`` output -> {codec, width, height, frames, duration}."""
    data = json.loads(text)
    streams = [s for s in data.get("streams", []) if s.get("codec_type") == "video"]
    if not streams:
        raise ValueError("no video stream")
    s = streams[0]
    frames = s.get("nb_read_frames", s.get("nb_frames", 0))
    duration = s.get("duration", data.get("format", {}).get("duration", 0.0))
    return {
        "codec": str(s.get("codec_name", "")),
        "width": int(s.get("width", 0)),
        "height": int(s.get("height", 0)),
        "frames": int(frames or 0),
        "duration": float(duration or 0.0),
        "pix_fmt": str(s.get("pix_fmt", "")),
    }


# --------------------------------------------------------------------------- tools around files


def require_program(name: str, package: str) -> str:
    """Absolute path of ``name`` on PATH, or RecorderError naming the Debian package to install."""
    path = shutil.which(name)
    if path is None:
        raise RecorderError(
            "%s not found on PATH: install it (apt-get install %s; `make setup` does)" % (name, package)
        )
    return path


def probe_video(path: str, ffprobe: str = "ffprobe") -> Dict[str, Any]:
    """Codec, size, decoded frame count and duration of the first video stream of ``path``."""
    exe = require_program(ffprobe, "ffmpeg")
    out = subprocess.run(
        [exe, "-v", "error", "-count_frames", "-show_streams", "-show_format", "-of", "json", path],
        capture_output=True, text=True, timeout=120,
    )
    if out.returncode != 0:
        raise RecorderError("ffprobe %s failed: %s" % (path, out.stderr.strip()))
    return parse_ffprobe(out.stdout)


def make_frame_strip(video: str, out_path: str, frames: int = 4, width: Optional[int] = 800, fontsize: int = 36,
                     crop: Optional[Tuple[int, int, int, int]] = None, ffmpeg: str = "ffmpeg",
                     ffprobe: str = "ffprobe") -> Dict[str, Any]:
    """Write the frame strip of ``video`` (:func:`ffmpeg_frame_strip_command`) to ``out_path``
    (atomically: a temporary PNG beside it, then renamed). Returns ``{"path", "video_duration",
    "times", "crop"}`` (times in s of video)."""
    exe = require_program(ffmpeg, "ffmpeg")
    duration = probe_video(video, ffprobe)["duration"]
    if duration <= 0:
        raise RecorderError("%s has no duration (empty video?)" % video)
    out_dir = os.path.dirname(os.path.abspath(out_path))
    tmp = os.path.join(out_dir, ".tmp-frame-strip-%d.png" % os.getpid())
    try:
        out = subprocess.run(ffmpeg_frame_strip_command(video, tmp, duration, frames, width, fontsize, crop, ffmpeg=exe),
                             stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300)
        if out.returncode != 0 or not os.path.isfile(tmp) or os.path.getsize(tmp) == 0:
            raise RecorderError("frame strip of %s failed: %s" % (video, out.stderr.strip()))
        os.replace(tmp, out_path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return {"path": out_path, "video_duration": round(float(duration), 3), "times": frame_strip_times(duration, frames),
            "crop": None if crop is None else [int(v) for v in crop]}


def read_image_rgb(path: str, ffmpeg: str = "ffmpeg") -> np.ndarray:
    """An image file (PNG, ...) as an (h, w, 3) uint8 array, decoded by ffmpeg (no imaging library)."""
    exe = require_program(ffmpeg, "ffmpeg")
    info = probe_video(path)
    out = subprocess.run(
        [exe, "-v", "error", "-i", path, "-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
        capture_output=True, timeout=60,
    )
    if out.returncode != 0:
        raise RecorderError("ffmpeg could not decode %s: %s" % (path, out.stderr.decode(errors="replace").strip()))
    return rgb_from_raw(out.stdout, (info["width"], info["height"]))


def _tail(path: str, lines: int = 15) -> str:
    try:
        with open(path, "rb") as f:
            text = f.read()[-8000:].decode("utf-8", errors="replace")
    except OSError:
        return "(no log)"
    return "\n".join("    " + s for s in text.splitlines()[-lines:])


def _default_sigint() -> None:
    """In the child, between fork and exec: SIGINT and SIGQUIT back to their default action."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGQUIT, signal.SIG_DFL)


class Child:
    """A subprocess in its own process group (session), output to a log file."""

    def __init__(self, name: str, cmd: List[str], log_path: str, env: Dict[str, str]) -> None:
        self.name = name
        self.cmd = cmd
        self.log_path = log_path
        self._log = open(log_path, "ab")
        try:
            # Started from a background job (`nohup ... &`), we inherit SIGINT ignored, and so would the
            # children: their SIGINT stop (ffmpeg's trailer, the footprint publisher) would not work.
            ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
            self.proc = subprocess.Popen(
                cmd, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT, env=env,
                start_new_session=True, preexec_fn=_default_sigint if ignored else None,
            )
        except OSError as e:
            self._log.close()
            raise RecorderError("could not start %s (%s): %s" % (name, cmd[0], e)) from e

    @property
    def pid(self) -> int:
        return int(self.proc.pid)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def _group_alive(self) -> bool:
        try:
            os.killpg(self.proc.pid, 0)
        except (ProcessLookupError, PermissionError):
            return False
        return True

    def _signal(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def stop(self, first: int = signal.SIGTERM, timeout: float = 10.0) -> Optional[int]:
        """``first`` to the group, wait ``timeout`` for the leader and the group, then SIGKILL."""
        if self.alive():
            self._signal(first)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self._signal(signal.SIGKILL)
                self.proc.wait(5.0)
        deadline = time.time() + 2.0
        while self._group_alive() and time.time() < deadline:
            time.sleep(0.05)
        if self._group_alive():
            self._signal(signal.SIGKILL)
        if not self._log.closed:
            self._log.close()
        return self.proc.returncode

    def log_tail(self, lines: int = 15) -> str:
        if not self._log.closed:
            self._log.flush()
        return _tail(self.log_path, lines)


def master_online(uri: Optional[str] = None) -> bool:
    """True when the ROS master at ``uri`` (default ROS_MASTER_URI) answers."""
    import rosgraph

    return bool(rosgraph.is_master_online(master_uri=uri))


# --------------------------------------------------------------------------- the recorder


class RvizRecorder:
    """Records RViz headlessly: Xvfb on a free display, rviz with ``config``, ffmpeg x11grab -> MP4.

    Args:
        out_dir: folder for ``video_name``, snapshots, the child logs and ``recording.json``.
        config: RViz config (default ``rviz/active_perception.rviz``). A copy with the overrides
            below (``view_center`` (x, y) m, ``view_scale`` px/m, ``target_frame`` the view follows,
            ``plan_topic`` of the Path display, ``fixed_frame``, window = ``size``, Displays panel
            hidden, RViz renders at ``fps`` to save CPU; :func:`view_config`) is written to
            ``out_dir/rviz.rviz`` and used.
        fixed_frame: also passed as ``rviz -f``.
        fps, size: capture rate (Hz) and screen size (px); the video has exactly this size.
        codec: None = libx264 if ffmpeg has it, else mpeg4.
        display: X display number; None = the first free one from 90.
        footprint: publish the footprint disc (``rostopic pub``, needs the master).
        check_master: fail early (RecorderError) when no ROS master answers; rviz would hang.
        startup_timeout: s to wait for the X socket and for the RViz window.
        settle: s between the RViz window appearing and the first check that the 3D view has
            rendered (RViz connects, the latched map arrives); the video starts only once a screen
            grab is no longer mostly black (:func:`frame_is_rendered`), so its first frame is
            drawn (``startup_timeout`` bounds the wait; ``render_wait`` records it).
    """

    def __init__(
        self,
        out_dir: str,
        config: str = DEFAULT_CONFIG,
        fixed_frame: Optional[str] = None,
        fps: float = DEFAULT_FPS,
        size: Tuple[int, int] = DEFAULT_SIZE,
        video_name: str = "rviz.mp4",
        codec: Optional[str] = None,
        display: Optional[int] = None,
        view_center: Optional[Tuple[float, float]] = None,
        view_scale: Optional[float] = None,
        target_frame: Optional[str] = None,
        plan_topic: Optional[str] = None,
        footprint: bool = True,
        footprint_radius: float = FOOTPRINT_RADIUS,
        check_master: bool = True,
        startup_timeout: float = 60.0,
        settle: float = 2.0,
        env: Optional[Dict[str, str]] = None,
    ) -> None:
        if fps <= 0:
            raise ValueError("fps must be > 0")
        parse_size("%dx%d" % tuple(size))
        self.out_dir = os.path.abspath(out_dir)
        self.config = os.path.abspath(config)
        self.fixed_frame = fixed_frame
        self.fps = float(fps)
        self.size = (int(size[0]), int(size[1]))
        self.video_path = os.path.join(self.out_dir, video_name)
        self.codec = codec
        self.display = display
        self.view_center = view_center
        self.view_scale = view_scale
        self.target_frame = target_frame
        self.plan_topic = plan_topic
        self.render_wait: Optional[float] = None
        self.footprint = footprint
        self.footprint_radius = float(footprint_radius)
        self.check_master = check_master
        self.startup_timeout = float(startup_timeout)
        self.settle = float(settle)
        self.env = dict(os.environ if env is None else env)
        self.snapshots: List[str] = []
        self.started_at: Optional[float] = None
        self.stopped_at: Optional[float] = None
        self._children: Dict[str, Child] = {}
        self._stopped = False
        self.rviz_crashed = False

    # ---- lifecycle

    def __enter__(self) -> RvizRecorder:
        self.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.stop(raise_errors=exc_type is None)

    def start(self) -> None:
        """Start Xvfb, rviz (and the footprint publisher), wait for the window, start the video."""
        if not os.path.isfile(self.config):
            raise RecorderError("RViz config %s does not exist" % self.config)
        xvfb = require_program("Xvfb", "xvfb")
        ffmpeg = require_program("ffmpeg", "ffmpeg")
        rviz = require_program("rviz", "rviz")
        if self.check_master and not master_online(self.env.get("ROS_MASTER_URI")):
            raise RecorderError(
                "no ROS master at %s: start roscore / roslaunch first (RViz waits for a master)"
                % self.env.get("ROS_MASTER_URI", "http://localhost:11311 (ROS_MASTER_URI unset)")
            )
        os.makedirs(self.out_dir, exist_ok=True)
        if self.fixed_frame == "auto":
            self.fixed_frame = resolve_auto_frame(self.env)
        if self.codec is None:
            self.codec = pick_video_codec(
                subprocess.run([ffmpeg, "-hide_banner", "-encoders"], stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True, timeout=30).stdout
            )
        try:
            self._start_xvfb(xvfb)
            self._start_rviz(rviz)
            time.sleep(self.settle)
            self._check_rviz()
            self._wait_for_render(ffmpeg)
            self._children["ffmpeg"] = Child(
                "ffmpeg", ffmpeg_record_command(self.display, self.video_path, self.fps, self.size, self.codec, ffmpeg),
                os.path.join(self.out_dir, "ffmpeg.log"), self.env,
            )
            self.started_at = time.time()
            time.sleep(0.5)
            if not self._children["ffmpeg"].alive():
                raise RecorderError("ffmpeg exited at once; its log:\n%s" % self._children["ffmpeg"].log_tail())
        except BaseException:
            self.stop(raise_errors=False)
            raise

    def _start_xvfb(self, xvfb: str) -> None:
        tried: List[int] = []
        for _ in range(5):
            number = self.display if self.display is not None else free_display(exclude=tried)
            tried.append(number)
            child = Child("Xvfb", xvfb_command(number, self.size, xvfb=xvfb), os.path.join(self.out_dir, "xvfb.log"), self.env)
            self._children["Xvfb"] = child
            sock = os.path.join(X11_SOCKET_DIR, "X%d" % number)
            deadline = time.time() + self.startup_timeout
            while time.time() < deadline and child.alive() and not os.path.exists(sock):
                time.sleep(0.05)
            if child.alive() and os.path.exists(sock):
                self.display = number
                return
            child.stop()
            if self.display is not None:  # the caller's display: do not try others
                break
        raise RecorderError(
            "Xvfb did not start (tried displays %s); its log:\n%s"
            % (", ".join(":%d" % n for n in tried), _tail(os.path.join(self.out_dir, "xvfb.log")))
        )

    def _start_rviz(self, rviz: str) -> None:
        with open(self.config, encoding="utf-8") as f:
            text = view_config(f.read(), self.fixed_frame, self.view_center, self.view_scale, self.size,
                               frame_rate=self.fps, target_frame=self.target_frame, plan_topic=self.plan_topic,
                               hide_docks=True)
        config = os.path.join(self.out_dir, "rviz.rviz")
        atomic_write_text(config, text)
        env = dict(self.env)
        env.update({"DISPLAY": ":%d" % self.display, "LIBGL_ALWAYS_SOFTWARE": "1", "QT_X11_NO_MITSHM": "1"})
        env.pop("WAYLAND_DISPLAY", None)
        env["QT_QPA_PLATFORM"] = "xcb"
        if self.footprint:
            rostopic = require_program("rostopic", "python3-rostopic (ROS)")
            self._children["footprint"] = Child(
                "footprint", footprint_command(self.footprint_radius, rostopic=rostopic),
                os.path.join(self.out_dir, "footprint.log"), self.env,
            )
        self._children["rviz"] = Child("rviz", rviz_command(config, self.fixed_frame, rviz),
                                       os.path.join(self.out_dir, "rviz.log"), env)
        deadline = time.time() + self.startup_timeout
        xwininfo = shutil.which("xwininfo")
        blind_until = time.time() + min(5.0, self.startup_timeout)
        while time.time() < deadline:
            self._check_rviz()
            if xwininfo is None:  # no way to see the window: give RViz a fixed start-up time
                if time.time() >= blind_until:
                    return
                time.sleep(0.1)
                continue
            tree = subprocess.run([xwininfo, "-root", "-tree"], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, text=True, timeout=10).stdout
            if "RViz" in tree:
                return
            time.sleep(0.2)
        raise RecorderError("the RViz window did not appear within %.0f s; rviz log:\n%s"
                            % (self.startup_timeout, self._children["rviz"].log_tail()))

    def grab(self, ffmpeg: str = "ffmpeg") -> np.ndarray:
        """The screen now, as an (h, w, 3) uint8 array."""
        out = subprocess.run(ffmpeg_grab_raw_command(self.display, self.size, ffmpeg), stdin=subprocess.DEVNULL,
                             capture_output=True, timeout=30, env=self.env)
        if out.returncode != 0:
            raise RecorderError("screen grab failed: %s" % out.stderr.decode(errors="replace").strip())
        return rgb_from_raw(out.stdout, self.size)

    def _wait_for_render(self, ffmpeg: str) -> None:
        """Until a grab shows a drawn screen (:func:`frame_is_rendered`), bounded by startup_timeout."""
        t0 = time.time()
        deadline = t0 + self.startup_timeout
        while True:
            self._check_rviz()
            image = self.grab(ffmpeg)
            if frame_is_rendered(image):
                self.render_wait = round(time.time() - t0, 3)
                return
            if time.time() >= deadline:
                raise RecorderError("RViz did not render its view within %.0f s (%.0f%% of the screen still "
                                    "black); rviz log:\n%s" % (self.startup_timeout, 100 * black_share(image),
                                                               self._children["rviz"].log_tail()))
            time.sleep(0.2)

    def _check_rviz(self) -> None:
        child = self._children.get("rviz")
        if child is not None and not child.alive():
            self.rviz_crashed = True
            raise RecorderError("rviz exited (code %s); its log %s:\n%s"
                                % (child.proc.returncode, child.log_path, child.log_tail()))

    def check(self) -> None:
        """Raise RecorderError when rviz, ffmpeg or Xvfb is no longer running."""
        self._check_rviz()
        for name in ("ffmpeg", "Xvfb"):
            child = self._children.get(name)
            if child is not None and not child.alive():
                raise RecorderError("%s exited (code %s); its log:\n%s" % (name, child.proc.returncode, child.log_tail()))

    @property
    def elapsed(self) -> float:
        """Wall-clock seconds since the video started (0 before)."""
        return 0.0 if self.started_at is None else time.time() - self.started_at

    def snapshot(self, name: str) -> str:
        """Grab the screen now into ``out_dir/<name>.png``; returns the path."""
        self.check()
        path = os.path.join(self.out_dir, name if name.endswith(".png") else name + ".png")
        tmp = os.path.join(self.out_dir, ".tmp-snapshot.png")
        out = subprocess.run(ffmpeg_snapshot_command(self.display, tmp, self.size, require_program("ffmpeg", "ffmpeg")),
                             stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=30, env=self.env)
        if out.returncode != 0 or not os.path.isfile(tmp):
            raise RecorderError("snapshot %s failed: %s" % (path, out.stderr.strip()))
        os.replace(tmp, path)
        self.snapshots.append(path)
        return path

    def stop(self, raise_errors: bool = True) -> None:
        """Stop ffmpeg (SIGINT: it writes the MP4 trailer), rviz, the footprint publisher, Xvfb.

        Idempotent. With ``raise_errors``, a missing / empty video or a crashed rviz raises
        RecorderError after everything is stopped. Writes ``out_dir/recording.json``.
        """
        if self._stopped:
            return
        self._stopped = True
        errors: List[str] = []
        ff = self._children.get("ffmpeg")
        rviz = self._children.get("rviz")
        if rviz is not None and not rviz.alive():
            self.rviz_crashed = True
            errors.append("rviz exited during the recording (code %s); log:\n%s" % (rviz.proc.returncode, rviz.log_tail()))
        if ff is not None:
            if not ff.alive():
                errors.append("ffmpeg exited during the recording (code %s); log:\n%s" % (ff.proc.returncode, ff.log_tail()))
            ff.stop(first=signal.SIGINT, timeout=20.0)
            self.stopped_at = time.time()
        for name in ("rviz", "footprint", "Xvfb"):
            child = self._children.get(name)
            if child is not None:
                child.stop(first=signal.SIGTERM if name != "footprint" else signal.SIGINT, timeout=10.0)
        self._remove_stale_x_files()
        if ff is not None and (not os.path.isfile(self.video_path) or os.path.getsize(self.video_path) == 0):
            errors.append("no video written to %s; ffmpeg log:\n%s" % (self.video_path, ff.log_tail()))
        if os.path.isdir(self.out_dir):
            atomic_write_json(os.path.join(self.out_dir, "recording.json"), self.manifest())
        if errors and raise_errors:
            raise RecorderError("\n".join(errors))

    def _remove_stale_x_files(self) -> None:
        """Xvfb removes its socket and lock on SIGTERM; after a SIGKILL they would block the display."""
        x = self._children.get("Xvfb")
        if x is None or self.display is None or x.alive():
            return
        lock = os.path.join(X_LOCK_DIR, ".X%d-lock" % self.display)
        try:
            with open(lock) as f:
                owner = f.read().strip()
        except (OSError, UnicodeDecodeError):
            owner = None
        if owner not in (None, str(x.pid)):
            return  # another server took the display since
        for p in (lock, os.path.join(X11_SOCKET_DIR, "X%d" % self.display)):
            try:
                os.unlink(p)
            except OSError:
                pass

    def manifest(self) -> Dict[str, Any]:
        """What was recorded: files, settings, the children's pids (all stopped after :meth:`stop`)."""
        return {
            "video": self.video_path if os.path.isfile(self.video_path) else None,
            "snapshots": list(self.snapshots),
            "codec": self.codec,
            "fps": self.fps,
            "size": list(self.size),
            "display": self.display,
            "config": self.config,
            "fixed_frame": self.fixed_frame,
            "target_frame": self.target_frame,
            "plan_topic": self.plan_topic,
            "render_wait": self.render_wait,
            "wall_duration": (None if self.started_at is None or self.stopped_at is None
                              else round(self.stopped_at - self.started_at, 3)),
            "pids": {name: c.pid for name, c in self._children.items()},
            "rviz_crashed": self.rviz_crashed,
        }


# --------------------------------------------------------------------------- command line


def _parse_center(text: str) -> Optional[Tuple[float, float]]:
    """``X,Y`` (m); empty = not given (record.launch passes empty arguments)."""
    if not text.strip():
        return None
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 2 or not all(math.isfinite(v) for v in parts):
        raise argparse.ArgumentTypeError("--center must be X,Y (m), got %r" % text)
    return parts[0], parts[1]


def _parse_scale(text: str) -> Optional[float]:
    """Pixels per metre > 0; empty = not given."""
    if not text.strip():
        return None
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError("--scale must be a number of pixels per metre > 0, got %r" % text)
    return v


def _optional(text: str) -> Optional[str]:
    return text.strip() or None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="record_rviz",
        description="Record RViz headlessly (Xvfb + software OpenGL + ffmpeg) against a running ROS master: "
        "an MP4 of the screen and PNG snapshots. Times are wall-clock seconds since the video started.",
    )
    p.add_argument("--out", default="", help="output folder (default/empty: runs/rviz-<timestamp> in the package)")
    p.add_argument("--duration", type=float, default=10.0, help="seconds to record; 0 = until Ctrl-C / SIGTERM")
    p.add_argument("--snapshots", type=parse_times, default=[], help="comma-separated times (s) for PNG snapshots")
    p.add_argument("--config", default=DEFAULT_CONFIG, help="RViz config (default rviz/active_perception.rviz)")
    p.add_argument("-f", "--fixed-frame", type=_optional, default=None,
                   help="override the fixed frame (rviz -f; the config's is map; odom works without a map; "
                   "auto: map if tf map -> base_footprint is fresh within 5 s, else odom)")
    p.add_argument("--target-frame", type=_optional, default=None,
                   help="frame the top-down view follows (the config's: base_footprint); '<Fixed Frame>' = a fixed view")
    p.add_argument("--plan-topic", type=_optional, default=None,
                   help="topic of the planned-path display (the config's: move_base/plan; PAL: /move_base/GlobalPlanner/plan)")
    p.add_argument("--fps", type=float, default=DEFAULT_FPS, help="frames per second (default 10)")
    p.add_argument("--size", type=parse_size, default=DEFAULT_SIZE, help="screen/video size WxH (default 1280x720)")
    p.add_argument("--center", type=_parse_center, default=None,
                   help="top-down view centre X,Y in m (an offset from the followed frame, see --target-frame)")
    p.add_argument("--scale", type=_parse_scale, default=None, help="top-down view scale in pixels per metre")
    p.add_argument("--codec", default=None, help="video encoder (default libx264 if available, else mpeg4)")
    p.add_argument("--display", type=int, default=None, help="X display number (default: first free from :90)")
    p.add_argument("--no-footprint", action="store_true", help="do not publish the footprint marker")
    p.add_argument("--video-name", default="rviz.mp4", help="file name of the video in --out")
    return p


class _Interrupted(Exception):
    pass


def _raise_interrupted(signum, frame):
    raise _Interrupted()


def main(argv: Optional[List[str]] = None) -> int:
    args_in = sys.argv[1:] if argv is None else list(argv)
    args_in = [a for a in args_in if ":=" not in a]  # roslaunch's __name:= / __log:= remaps
    args = build_parser().parse_args(args_in)
    out = args.out or package_path("runs", time.strftime("rviz-%Y%m%d-%H%M%S"))
    rec = RvizRecorder(
        out, config=args.config, fixed_frame=args.fixed_frame, fps=args.fps, size=args.size,
        video_name=args.video_name, codec=args.codec, display=args.display, view_center=args.center,
        view_scale=args.scale, target_frame=args.target_frame, plan_topic=args.plan_topic,
        footprint=not args.no_footprint,
    )
    old = {s: signal.signal(s, _raise_interrupted) for s in (signal.SIGINT, signal.SIGTERM)}
    status = 0
    try:
        rec.start()
        print("[record_rviz] recording display :%d (%s, %g fps, %dx%d) to %s; RViz drew its view %.1f s after "
              "its window appeared" % (rec.display, rec.codec, rec.fps, rec.size[0], rec.size[1], rec.video_path,
                                       (rec.render_wait or 0.0) + rec.settle), flush=True)
        pending = list(args.snapshots)
        while args.duration <= 0 or rec.elapsed < args.duration:
            if pending and rec.elapsed >= pending[0]:
                t = pending.pop(0)
                path = rec.snapshot("snapshot_%06.1fs" % t)
                print("[record_rviz] snapshot %s" % path, flush=True)
            rec.check()
            time.sleep(0.05)
        if pending:
            print("[record_rviz] skipped snapshots after the end: %s" % pending, file=sys.stderr)
    except _Interrupted:
        print("[record_rviz] interrupted: stopping", flush=True)
    except RecorderError as e:
        print("[record_rviz] ERROR: %s" % e, file=sys.stderr)
        status = 1
    finally:
        for s in old:
            signal.signal(s, signal.SIG_IGN)  # a second Ctrl-C must not leave the children running
        try:
            rec.stop(raise_errors=status == 0)
        except RecorderError as e:
            print("[record_rviz] ERROR: %s" % e, file=sys.stderr)
            status = 1
        for s, h in old.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)
    if status == 0:
        try:
            info = probe_video(rec.video_path)
            print("[record_rviz] wrote %s (%s %dx%d, %d frames, %.1f s) and %d snapshot(s); manifest %s"
                  % (rec.video_path, info["codec"], info["width"], info["height"], info["frames"], info["duration"],
                     len(rec.snapshots), os.path.join(rec.out_dir, "recording.json")), flush=True)
        except RecorderError as e:
            print("[record_rviz] ERROR: %s" % e, file=sys.stderr)
            status = 1
    return status
