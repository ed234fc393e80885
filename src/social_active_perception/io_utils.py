"""Small I/O helpers shared by every part: atomic writes, YAML config loading."""
from __future__ import annotations

import json
import os
import tempfile
from typing import Any, Dict, List, Optional

import yaml

PACKAGE_NAME = "social_active_perception"


def find_package_root(module_file: str = __file__) -> str:
    """The folder that holds the package's data (config/, launch/, models/, rviz/, worlds/).

    In this order: ``$SAP_PACKAGE_ROOT`` if set; the source tree (also what the catkin devel space
    imports), i.e. two levels above ``src/social_active_perception/``, when it holds package.xml and
    config/; a catkin install space, ``<prefix>/share/social_active_perception`` for this module at
    ``<prefix>/lib/python3/dist-packages/social_active_perception/``; rospkg's answer (the package
    found on ROS_PACKAGE_PATH). Falls back to the source-tree guess, so that a missing file is
    reported with a full path.
    """
    env = os.environ.get("SAP_PACKAGE_ROOT")
    if env:
        return os.path.realpath(env)
    here = os.path.dirname(os.path.realpath(module_file))
    source = os.path.realpath(os.path.join(here, "..", ".."))
    if os.path.isfile(os.path.join(source, "package.xml")) and os.path.isdir(os.path.join(source, "config")):
        return source
    d = here
    while os.path.dirname(d) != d:
        d = os.path.dirname(d)
        share = os.path.join(d, "share", PACKAGE_NAME)
        if os.path.isfile(os.path.join(share, "package.xml")):
            return share
    try:
        import rospkg

        return os.path.realpath(rospkg.RosPack().get_path(PACKAGE_NAME))
    except Exception:  # rospkg missing or the package not on ROS_PACKAGE_PATH
        return source


PACKAGE_ROOT = find_package_root()
"""Package data root (see :func:`find_package_root`): the repository in a source / devel set-up,
``share/social_active_perception`` in a catkin install space."""


def package_path(*parts: str) -> str:
    """Absolute path of a file shipped with the package (e.g. ``package_path('config', 'x.yaml')``)."""
    return os.path.join(PACKAGE_ROOT, *parts)


def atomic_write_bytes(path: str, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename.

    A reader (or an interrupted run) never sees a half-written file.
    """
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str, text: str) -> None:
    """Atomic text write (UTF-8); see :func:`atomic_write_bytes`."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str, obj: Any) -> None:
    """Atomic JSON write with sorted keys and indentation."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def atomic_write_yaml(path: str, obj: Any, header: Optional[str] = None) -> None:
    """Atomic YAML write; ``header`` lines are prepended as comments."""
    text = yaml.safe_dump(obj, sort_keys=False, default_flow_style=False)
    if header:
        text = "".join("# %s\n" % line for line in header.splitlines()) + text
    atomic_write_text(path, text)


def load_yaml(path: str) -> Dict[str, Any]:
    """Load a YAML mapping; raise ValueError naming the file when it is not a mapping."""
    with open(path, encoding="utf-8") as f:
        data = yaml.safe_load(f)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError("%s: expected a mapping at top level, got %s" % (path, type(data).__name__))
    return data


def replace_markdown_section(text: str, title: str, body: str, header: str = "") -> str:
    """Replace the ``title`` section (a ``## `` line up to the next ``## ``) of Markdown ``text`` with
    ``body`` (which starts with that title line), or append it; ``header`` starts an empty document."""
    if not text.strip():
        text = header
    lines = text.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if line.rstrip() == title.rstrip()), None)
    body = body.rstrip("\n") + "\n"
    if start is None:
        head = text.rstrip("\n")
        return (head + "\n\n" if head else "") + body
    end = next((j for j in range(start + 1, len(lines)) if lines[j].startswith("## ")), len(lines))
    tail = "".join(lines[end:])
    return "".join(lines[:start]) + body + ("\n" + tail if tail else "")


def write_markdown_section(path: str, title: str, body: str, header: str = "") -> str:
    """:func:`replace_markdown_section` on the file at ``path``, written atomically; returns the new text."""
    text = ""
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            text = f.read()
    new = replace_markdown_section(text, title, body, header)
    atomic_write_text(path, new)
    return new


def publish_results_section(results_md: str, title: str, lines: List[str]) -> str:
    """Print a docs/RESULTS.md section (``lines``, its first line the ``## `` title) and write it into
    ``results_md`` (``''``: print only); returns the text. What the report tools end with."""
    text = "\n".join(lines)
    print(text)
    if results_md:
        write_markdown_section(results_md, title, text, "# Results\n")
    return text


BENCHMARKS_HEADER = "# Benchmarks\n\nEach section is written by its benchmark script; numbers are measured, never typed.\n"
"""First lines of docs/BENCHMARKS.md when a benchmark creates it."""


def read_jsonl(path: str) -> List[Any]:
    """Records of a JSON-lines file; blank lines and a last line cut by an interruption are skipped."""
    out: List[Any] = []
    if not os.path.exists(path):
        return out
    with open(path, encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                out.append(json.loads(line))
            except ValueError:
                continue
    return out
