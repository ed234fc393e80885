"""The ``## Goals`` table at the top of docs/RESULTS.md, rebuilt from small JSON files (ROS-free).

Every command that measures goals of an issue writes its rows to ``docs/results/<name>.json``
(:func:`write_goal_file`; ``run_experiments`` writes ``experiments_<split>.json``, the detection
commands their own); ``tools/results_summary.py`` (:func:`update_results_md`) renders all of them
into one table, the first section of docs/RESULTS.md, and leaves every other section as it is. A
number in the table is never typed by hand: it comes from the file its command wrote.

File schema (one JSON object)::

    {"command": "<the command line that measured the rows>", "date": "YYYY-MM-DD",
     "section": "<title of the docs/RESULTS.md section with the long tables, or null>",
     "rows": [{"issue": 17, "goal": "...", "value": "<measured value>", "ci": "<its 95 % interval, or ->",
               "split": "<where it comes from: test (world seeds 20000-20019 ...), real bag, ...>",
               "met": true | false | null}]}
"""
from __future__ import annotations

import glob
import json
import os
import re
import time
from typing import Any, Dict, List, Optional, Tuple

from social_active_perception.io_utils import (
    PACKAGE_ROOT,
    atomic_write_json,
    atomic_write_text,
    replace_markdown_section,
)

GOALS_DIR = os.path.join(PACKAGE_ROOT, "docs", "results")
RESULTS_MD = os.path.join(PACKAGE_ROOT, "docs", "RESULTS.md")
TITLE = "## Goals"
ROW_KEYS = ("issue", "goal", "value", "ci", "split", "met")


PENDING: Tuple[Tuple[str, int, Tuple[str, ...], str], ...] = (
    ("detection", 15, ("real bag general_tracking_moving_1, annotated span: AP0.5 >= 1.5x the geometric floor "
                       "(about 0.59; stretch 0.75)",
                       "real bag, whole bag: AP0.5 above the geometric floor",
                       "held-out simulated worlds: AP0.5 >= 0.90 (768-beam layout and TIAGo layout)",
                       "generated worlds with clutter: no cone / table leg / bin above the threshold in more than 5% "
                       "of scans"),
     "scripts/evaluate_detector (docs/results/detection.json, docs/RESULTS.md ## Detection)"),
    ("pipeline_speed", 15, ("shipped detector >= 30 scans/s on one thread (goal 100/s)",),
     "benchmarks/bench_pipeline.py (docs/BENCHMARKS.md; no goal file yet)"),
    ("experiments_test", 17, ("everyone confirmed in >= 95% of runs", "<= 0.1 false people per run",
                              "0 robot-driven collisions",
                              "DANGER reaches its first confirmed person in fewer actions than DISCOVER",
                              "the default beats every baseline on the fraction confirmed, hall family and airport"),
     "run_experiments --suite all --split test ... (README Experiments)"),
    ("campaign_speedup", 17, ("a 2-worker Ray run >= 1.7x the throughput of 1 worker",),
     "benchmarks/bench_campaign.py"),
)
"""Goal files expected in ``docs/results``: (name, issue, goals, command). While ``<name>.json`` is absent its
goals are rows ``pending: <command>`` (nothing measured yet, nothing typed in)."""


class GoalFileError(ValueError):
    """A goal file that does not follow the schema (the message names the file)."""


def check_rows(rows: List[Dict[str, Any]], where: str = "rows") -> List[Dict[str, Any]]:
    """The rows with exactly :data:`ROW_KEYS` (``met`` True / False / None); GoalFileError otherwise."""
    out = []
    for i, r in enumerate(rows):
        if not isinstance(r, dict) or set(r) != set(ROW_KEYS):
            raise GoalFileError("%s: row %d must have the keys %s, got %s" % (
                where, i, ", ".join(ROW_KEYS), sorted(r) if isinstance(r, dict) else type(r).__name__))
        if r["met"] not in (True, False, None):
            raise GoalFileError("%s: row %d: met must be true, false or null, got %r" % (where, i, r["met"]))
        out.append({k: r[k] for k in ROW_KEYS})
    return out


def write_goal_file(path: str, rows: List[Dict[str, Any]], command: str, section: Optional[str] = None) -> str:
    """Write one command's goal rows (schema in the module docstring), atomically; returns ``path``."""
    data = {"command": command, "date": time.strftime("%Y-%m-%d"), "section": section,
            "rows": check_rows(rows, path)}
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    atomic_write_json(path, data)
    return path


def load_goal_files(directory: str = GOALS_DIR) -> List[Dict[str, Any]]:
    """Every goal file (a ``*.json`` object with ``rows``; other JSON data there is skipped) of ``directory``
    (sorted by name), each with its ``name`` (file stem) added."""
    out = []
    for path in sorted(glob.glob(os.path.join(directory, "*.json"))):
        try:
            with open(path, encoding="utf-8") as f:
                data = json.load(f)
        except ValueError as e:
            raise GoalFileError("%s: not JSON (%s)" % (path, e)) from e
        if isinstance(data, dict) and "rows" not in data and isinstance(data.get("goals"), list):
            data = detection_goal_file(data, path)
        if not isinstance(data, dict) or "rows" not in data:
            continue  # other data kept beside the goal files (e.g. threshold_choice.json), not a goal file
        if not isinstance(data.get("rows"), list) or "command" not in data:
            raise GoalFileError("%s: needs an object with `command` and a `rows` list" % path)
        data["rows"] = check_rows(data["rows"], path)
        data["name"] = os.path.splitext(os.path.basename(path))[0]
        out.append(data)
    return out


DETECTION_COMMAND = "scripts/evaluate_detector"
DETECTION_SPLITS = (("real_", "real bag general_tracking_moving_1 (evaluation only)"),
                    ("sim_", "held-out simulated worlds"), ("clutter_", "generated test worlds"))


def detection_goal_file(data: Dict[str, Any], where: str) -> Dict[str, Any]:
    """The detection report's JSON (perception/dr_spaam/report.py: ``goals`` = [{id, text, pipeline, value,
    target, op, met}]) as a goal file of issue 15 (its numbers as the report wrote them)."""
    rows = []
    for i, g in enumerate(data["goals"]):
        if not isinstance(g, dict) or not {"id", "text", "value", "target", "op", "met"} <= set(g):
            raise GoalFileError("%s: goals[%d] needs id, text, value, target, op, met" % (where, i))
        value = g["value"]
        rows.append({"issue": 15, "goal": "%s %s %s (pipeline %s)" % (g["text"], g["op"], g["target"],
                                                                      g.get("pipeline", "?")),
                     "value": "n/a" if value is None else "%.3f" % float(value), "ci": "-",
                     "split": next((label for prefix, label in DETECTION_SPLITS if str(g["id"]).startswith(prefix)),
                                   "-"),
                     "met": None if g["met"] is None else bool(g["met"])})
    return {"command": str(data.get("command") or DETECTION_COMMAND), "date": data.get("date", "?"),
            "section": "Detection", "rows": rows}


def anchor(title: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to dashes."""
    return re.sub(r"[^\w\- ]", "", title.strip().lower()).replace(" ", "-")


def render(files: List[Dict[str, Any]], directory_label: str = "docs/results") -> str:
    """The ``## Goals`` section: one row per goal row of every file, by issue, then file, then order."""
    lines = [TITLE, "",
             "Every goal of the open issues with its measured value, the 95%% interval, the data it comes from and "
             "whether it is met. Rebuilt by `tools/results_summary.py` from `%s/*.json`; each file is written by "
             "the command that measured its rows (named in *from*); the sections below hold the long tables. "
             "*split* `test`: generated worlds never used to choose anything, run once for the report; `tune`: the "
             "range every preset, threshold and rule was chosen on; `open`: the shipped worlds (also tuned on)."
             % directory_label, ""]
    have = {f["name"] for f in files}
    files = list(files) + [{"name": name, "command": command, "section": None, "pending": True,
                            "rows": [{"issue": issue, "goal": g, "value": "pending: `%s`" % command, "ci": "-",
                                      "split": "-", "met": None} for g in goals]}
                           for name, issue, goals, command in PENDING if name not in have]
    rows = [(r, f) for f in files for r in f["rows"]]
    if not rows:
        return "\n".join(lines + ["No goal rows yet.", ""])
    lines += ["| issue | goal | measured | 95% CI | split | met | from |", "|---:|---|---|---|---|---|---|"]
    order = {id(f): i for i, f in enumerate(files)}
    for r, f in sorted(rows, key=lambda rf: (int(rf[0]["issue"]), order[id(rf[1])])):
        where = "[%s](#%s)" % (f["name"], anchor(f["section"])) if f.get("section") else "`%s`" % f["name"]
        lines.append("| %s | %s | %s | %s | %s | %s | %s |" % (
            r["issue"], r["goal"], r["value"], r["ci"], r["split"],
            "-" if r["met"] is None else ("yes" if r["met"] else "**no**"), where))
    measured = [f for f in files if not f.get("pending")]
    lines += [""] + (["Commands: " + "; ".join("`%s`: `%s` (%s)" % (f["name"], f["command"], f.get("date", "?"))
                                               for f in measured), ""] if measured else [])
    return "\n".join(lines)


def with_goals(text: str, section: str) -> str:
    """``text`` (a Markdown document) with ``section`` as its ``## Goals``: replaced where it is, else
    inserted as the first section (after the ``# `` title)."""
    if any(line.rstrip() == TITLE for line in text.splitlines()):
        return replace_markdown_section(text, TITLE, section)
    lines = text.splitlines(keepends=True)
    head = 0
    if lines and lines[0].startswith("# "):
        head = 1
        while head < len(lines) and not lines[head].strip():
            head += 1
    body = section.rstrip("\n") + "\n\n"
    return "".join(lines[:head]) + ("\n" if head and lines[head - 1].strip() else "") + body + "".join(lines[head:])


def update_results_md(path: str = RESULTS_MD, directory: str = GOALS_DIR) -> bool:
    """Rewrite the ``## Goals`` section of ``path`` from ``directory``; True when the file changed."""
    text = ""
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            text = f.read()
    label = os.path.relpath(directory, PACKAGE_ROOT) if directory.startswith(PACKAGE_ROOT) else directory
    new = with_goals(text or "# Results\n", render(load_goal_files(directory), label))
    if new != text:
        atomic_write_text(path, new)
    return new != text


def is_current(path: str = RESULTS_MD, directory: str = GOALS_DIR) -> bool:
    """The ``## Goals`` section of ``path`` is what :func:`update_results_md` would write."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    label = os.path.relpath(directory, PACKAGE_ROOT) if directory.startswith(PACKAGE_ROOT) else directory
    return with_goals(text, render(load_goal_files(directory), label)) == text
