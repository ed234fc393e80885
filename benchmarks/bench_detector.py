"""Per-scan time of the DROW3 / DR-SPAAM detector on one CPU thread.

Measures ``Detector.detect`` end to end (sanitise, cutouts, network, votes, NMS) on a 626-beam
TIAGo scan (thesis Listing 5.1 layout: +-1.8044 rad, 0.005774 rad) of a synthetic room with
people, and on a 768-beam real scan (leg_tracker ``negative_2.bag`` when ../shared/data is
present, else a synthetic 768-beam / 270 deg scan), for DROW3 and DR-SPAAM, widths
1.0 / 0.5 / 0.25 (+ 0.125) and strides 1 / 2 (+ 4). Untrained networks: the cost does not
depend on the weights. Prints a table and rewrites the ``## Detector`` section of
docs/BENCHMARKS.md (other sections are left as they are).

Speed goal (DESIGN.md, Targets): every per-scan step leaves >= 10x headroom at 10-15 Hz on one core,
i.e. <= 1 / (15 Hz * 10) = 6.67 ms per scan; the issue's minimum is >= 30 scans/s (33.3 ms).

Usage: ``.venv/bin/python benchmarks/bench_detector.py [--repeats N] [--no-write]``
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "src"))

from social_active_perception.io_utils import BENCHMARKS_HEADER, package_path, write_markdown_section  # noqa: E402
from social_active_perception.perception.dr_spaam import data  # noqa: E402
from social_active_perception.perception.dr_spaam.cutouts import (  # noqa: E402
    sanitize_ranges,
    scan_angles,
    scan_cutouts,
)
from social_active_perception.perception.dr_spaam.detector import Detector  # noqa: E402

GOAL_MS = 1000.0 / (15.0 * 10.0)  # 10x headroom at 15 Hz
MIN_MS = 1000.0 / 30.0  # issue: >= 30 scans/s
SECTION = "## Detector"


def synthetic_scan(angles: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A 6 m x 8 m room seen from its middle, five people (two legs each), a near box, a doorway."""
    d = np.stack([np.cos(angles), np.sin(angles)], 1)
    with np.errstate(divide="ignore"):
        tx = np.where(d[:, 0] > 1e-9, 6.0 / d[:, 0], np.where(d[:, 0] < -1e-9, -2.0 / d[:, 0], np.inf))
        ty = np.where(np.abs(d[:, 1]) > 1e-9, 4.0 / np.abs(d[:, 1]), np.inf)
    r = np.minimum(tx, ty)
    people = np.stack([rng.uniform(0.8, 5.0, 5), rng.uniform(-3.0, 3.0, 5)], 1)
    for p in people:
        for leg in (p + [0.0, 0.1], p - [0.0, 0.1]):
            b = d @ leg
            disc = b * b - (leg @ leg - 0.06 ** 2)
            hit = (disc > 0) & (b > 0)
            t = b - np.sqrt(np.where(hit, disc, 0.0))
            r = np.where(hit & (t < r), t, r)
    r[np.abs(angles - 0.9) < 0.05] = 0.5  # a box 0.5 m away (wide cutout windows: area sampling)
    r[np.abs(angles + 0.4) < 0.06] = np.inf  # a doorway: no return
    return r + rng.normal(0.0, 0.01, r.shape)


def real_768_scan() -> Tuple[np.ndarray, np.ndarray, str]:
    bags = data.training_bags()
    if bags["negative"]:
        scan = data.read_scans(bags["negative"][0], "/left_scan")[10]
        bad = int(np.sum(~np.isfinite(scan.ranges) | (scan.ranges <= 0)))
        return scan.ranges.astype(np.float64), scan.angles, "real (negative_2.bag /left_scan, %d of 768 without return)" % bad
    a = scan_angles(-2.356194496154785, 0.006135923322290182, 768)
    return synthetic_scan(a, np.random.default_rng(1)), a, "synthetic"


def time_call(fn: Any, repeats: int, warmup: int) -> Tuple[float, float]:
    """(median, 90th percentile) wall time in ms."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(ts)), float(np.percentile(ts, 90))


def measure_one(
    model: str, width: float, stride: int, scan626: Tuple[np.ndarray, np.ndarray],
    scan768: Tuple[np.ndarray, np.ndarray], repeats: int, warmup: int,
) -> Dict[str, Any]:
    """Median / p90 ms of ``detect`` on the 626-beam scan, cutouts alone, and ``detect`` on 768 beams."""
    r626, a626 = scan626
    r768, a768 = scan768
    det = Detector(network={"model": model, "width": width}, stride=stride, seed=0)
    reps = max(5, repeats // 3) if width >= 1.0 and stride == 1 else repeats
    med, p90 = time_call(lambda: det.detect(r626, a626), reps, warmup)
    rs = sanitize_ranges(r626)
    cut, _ = time_call(lambda: scan_cutouts(rs, a626, stride, det.cutout_config), reps, warmup)
    det.reset()
    med768, _ = time_call(lambda: det.detect(r768, a768, 0.03, 11.0), reps, warmup)
    return {"model": model, "width": width, "stride": stride, "ms": med, "p90": p90,
            "cutout_ms": cut, "ms768": med768, "cutouts": len(range(0, 626, stride))}


def measure(
    models: Sequence[str], widths: Sequence[float], strides: Sequence[int], repeats: int, warmup: int
) -> Tuple[List[Dict[str, Any]], str]:
    a626 = scan_angles(-1.80437970161, 0.00577401509508, 626)
    r626 = synthetic_scan(a626, np.random.default_rng(0))
    r768, a768, src768 = real_768_scan()
    rows = []
    for model in models:
        for width in widths:
            for stride in strides:
                row = measure_one(model, width, stride, (r626, a626), (r768, a768), repeats, warmup)
                rows.append(row)
                print("  %-8s width %-5g stride %d: %8.2f ms (p90 %.2f), 768 beams %8.2f ms"
                      % (model, width, stride, row["ms"], row["p90"], row["ms768"]), flush=True)
    return rows, src768


def table(rows: List[Dict[str, Any]]) -> str:
    ref = {(r["model"]): r["ms"] for r in rows if r["width"] == 1.0 and r["stride"] == 1}
    lines = [
        "| model | width | stride | cutouts | ms / scan (626 beams, median) | p90 | of which cutouts | "
        "scans/s | speed-up vs published | <= 6.67 ms (10x @ 15 Hz) | >= 30 scans/s | ms / scan (768 beams) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        base = ref.get(r["model"])
        lines.append(
            "| %s | %g | %d | %d | %.2f | %.2f | %.2f | %.0f | %s | %s | %s | %.2f |"
            % (
                "DR-SPAAM" if r["model"] == "dr_spaam" else "DROW3",
                r["width"], r["stride"], r["cutouts"], r["ms"], r["p90"], r["cutout_ms"], 1000.0 / r["ms"],
                ("%.1fx" % (base / r["ms"])) if base else "-",
                "yes" if r["ms"] <= GOAL_MS else "no",
                "yes" if r["ms"] <= MIN_MS else "no",
                r["ms768"],
            )
        )
    return "\n".join(lines)


def verdict(rows: List[Dict[str, Any]]) -> str:
    out = []
    for model in ("drow3", "dr_spaam"):
        name = "DR-SPAAM" if model == "dr_spaam" else "DROW3"
        ok = [r for r in rows if r["model"] == model and r["ms"] <= GOAL_MS]
        ok30 = [r for r in rows if r["model"] == model and r["ms"] <= MIN_MS]
        if ok:
            best = max(ok, key=lambda r: (r["width"], -r["stride"]))
            out.append("- %s meets the 10x-headroom goal (<= %.2f ms) at width %g / stride %d (%.2f ms)."
                       % (name, GOAL_MS, best["width"], best["stride"], best["ms"]))
        else:
            out.append("- %s: no measured configuration meets <= %.2f ms." % (name, GOAL_MS))
        if ok30:
            best = max(ok30, key=lambda r: (r["width"], -r["stride"]))
            out.append("- %s reaches >= 30 scans/s (<= %.1f ms) at width %g / stride %d (%.2f ms)."
                       % (name, MIN_MS, best["width"], best["stride"], best["ms"]))
    return "\n".join(out)


def section(rows: List[Dict[str, Any]], src768: str, repeats: int) -> str:
    return "\n".join([
        SECTION,
        "",
        "`benchmarks/bench_detector.py`: `Detector.detect` end to end (sanitise, cutouts, network, votes, "
        "NMS) per scan, `torch.set_num_threads(1)`, torch %s, %s, Python %s, %s repeats (median). "
        "626-beam TIAGo layout (thesis Listing 5.1) on a synthetic room with five people; 768-beam column: %s. "
        "Untrained networks (the cost does not depend on the weights), BatchNorm folded into the "
        "convolutions. Goal: <= %.2f ms per scan (10x headroom at 15 Hz on one core); issue minimum "
        ">= 30 scans/s. Speed-up is the ratio to the published width 1.0 / stride 1 of the same model."
        % (torch.__version__, platform.machine(), platform.python_version(), repeats, src768, GOAL_MS),
        "",
        table(rows),
        "",
        verdict(rows),
        "",
        "DROW3 does not run the network on beams without a return (its cutouts are independent), which is "
        "why its 768-beam real scan (about a quarter zero ranges) can cost less than the 626-beam one; "
        "DR-SPAAM runs every centre (its memory is aligned by cutout). "
        "Stride k runs the network on every k-th beam (the cutouts still sample the full scan); it must be "
        "matched by training (DR-SPAAM's attention window then spans k times more angle). Width 0.125 and "
        "stride 4 are measured beyond the required grid to find a configuration that meets the goal.",
        "",
    ])



def write_section(path: str, body: str, title: str = SECTION) -> None:
    """Replace (or append) the ``title`` section of ``path`` atomically; other sections are kept."""
    write_markdown_section(path, title, body, BENCHMARKS_HEADER)


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--widths", type=float, nargs="+", default=[1.0, 0.5, 0.25, 0.125])
    p.add_argument("--strides", type=int, nargs="+", default=[1, 2, 4])
    p.add_argument("--models", nargs="+", default=["drow3", "dr_spaam"])
    p.add_argument("--out", default=package_path("docs", "BENCHMARKS.md"))
    p.add_argument("--no-write", action="store_true", help="print only")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    print("detector benchmark, one CPU thread (torch %s)" % torch.__version__, flush=True)
    rows, src768 = measure(args.models, args.widths, args.strides, args.repeats, args.warmup)
    print()
    print(table(rows))
    print()
    print(verdict(rows))
    if not args.no_write:
        write_section(args.out, section(rows, src768, args.repeats))
        print("\nwrote %s (section %r)" % (args.out, SECTION))
    return 0


if __name__ == "__main__":
    sys.exit(main())
