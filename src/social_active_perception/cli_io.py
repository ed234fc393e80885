"""Input / output handling shared by the offline commands (``detect_bag``, ``evaluate_detector``, ...).

- :func:`run_cli`: a bad input (a ``ConfigError`` / ``BagError`` / any ValueError naming the file,
  topic or value, an ``OSError`` of a file, a YAML error) ends the command with ONE line
  ``"<prog>: error: <what>"`` on stderr and exit status 2, Ctrl-C with 130, SIGTERM with 143; any
  other exception is a bug and keeps its traceback.
- :func:`check_input_file` / :func:`check_output_path`: checked *before* the work starts, so an
  unwritable ``--out`` does not cost a whole run.
- :class:`ChunkedJsonlWriter`: JSON lines written as the run goes, in chunks: each chunk is one
  ``write`` of complete lines + ``fsync`` to ``<out>.part``; :meth:`ChunkedJsonlWriter.close` (also
  on an error or an interruption) renames it atomically to ``<out>``. An interrupted run keeps
  every chunk done; no file ever ends in half a line.
"""
from __future__ import annotations

import json
import os
import signal
import sys
import tempfile
import time
from typing import Any, Callable, List, Optional, Sequence

import yaml

from social_active_perception.config_checks import ConfigError, error_line

INPUT_ERRORS = (ValueError, OSError, yaml.YAMLError)
"""Exception types :func:`run_cli` reports as a bad input: ConfigError, BagError, WorldError and the
core's other validation errors are ValueErrors whose messages name what is wrong."""


class _Terminated(Exception):
    """SIGTERM, turned into an exception so that ``finally`` blocks (chunk writers) run."""


def run_cli(prog: str, main: Callable[..., Any], argv: Optional[Sequence[str]] = None) -> Any:
    """``main(argv)`` (``main()`` when ``argv`` is None) with the error handling of the module
    docstring (exit 2 / 130 / 143); returns what ``main`` returns."""
    def on_term(signum, frame):
        raise _Terminated()

    old = signal.signal(signal.SIGTERM, on_term) if hasattr(signal, "SIGTERM") else None
    try:
        return main() if argv is None else main(list(argv))
    except KeyboardInterrupt:
        sys.stderr.write("%s: interrupted\n" % prog)
        raise SystemExit(130) from None
    except _Terminated:
        sys.stderr.write("%s: terminated\n" % prog)
        raise SystemExit(143) from None
    except INPUT_ERRORS as e:
        sys.stderr.write("%s: error: %s\n" % (prog, error_line(e)))
        raise SystemExit(2) from None
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def check_input_file(path: str, flag: str) -> str:
    """``path`` if it is an existing readable regular file, else ConfigError ``"FLAG PATH: why"``."""
    if not os.path.exists(path):
        raise ConfigError("%s %s: no such file" % (flag, path))
    if os.path.isdir(path):
        raise ConfigError("%s %s: is a directory" % (flag, path))
    if not os.access(path, os.R_OK):
        raise ConfigError("%s %s: permission denied" % (flag, path))
    return path


def check_output_path(path: str, flag: str = "--out") -> str:
    """Check that ``path`` can be written (atomically: a file in its folder, then a rename) before a
    run: not a directory, its folder exists or can be made, and a file can be created there.
    Returns the absolute path; ConfigError ``"FLAG PATH: why"`` otherwise."""
    if not path:
        raise ConfigError("%s: empty path" % flag)
    full = os.path.abspath(path)
    if os.path.isdir(full):
        raise ConfigError("%s %s: is a directory" % (flag, path))
    folder = os.path.dirname(full)
    parent = folder
    while parent and not os.path.exists(parent):  # the deepest existing folder on the way
        parent = os.path.dirname(parent) if os.path.dirname(parent) != parent else ""
    if parent and not os.path.isdir(parent):
        raise ConfigError("%s %s: %s is not a directory" % (flag, path, parent))
    try:
        os.makedirs(folder, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise ConfigError("%s %s: cannot write in %s (%s)" % (flag, path, folder, e.strerror or e)) from None
    return full


class ChunkedJsonlWriter:
    """JSON lines to ``path`` in chunks of ``chunk_lines`` records or ``chunk_seconds`` s (see the
    module docstring); use as a context manager. ``written`` counts the records on disk."""

    def __init__(self, path: str, chunk_lines: int = 100, chunk_seconds: float = 5.0) -> None:
        if chunk_lines < 1 or not chunk_seconds > 0:
            raise ValueError("chunk_lines must be >= 1 and chunk_seconds > 0")
        self.path = check_output_path(path)
        self.part = self.path + ".part"
        self.chunk_lines = int(chunk_lines)
        self.chunk_seconds = float(chunk_seconds)
        self.written = 0
        self._pending: List[str] = []
        self._last_flush = time.monotonic()
        self._fd: Optional[int] = os.open(self.part, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)

    def write(self, record: Any) -> None:
        """Queue one record (a JSON-serialisable object); a full chunk goes to disk."""
        self._pending.append(json.dumps(record))
        if len(self._pending) >= self.chunk_lines or time.monotonic() - self._last_flush >= self.chunk_seconds:
            self.flush()

    def flush(self) -> None:
        """Write the queued records as one chunk (one ``write`` of complete lines, then fsync)."""
        if self._fd is None or not self._pending:
            return
        data = ("\n".join(self._pending) + "\n").encode("utf-8")
        view = memoryview(data)
        while view:  # a regular file takes it in one write; loop only on a short write
            view = view[os.write(self._fd, view):]
        os.fsync(self._fd)
        self.written += len(self._pending)
        self._pending = []
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Flush and rename ``<path>.part`` to ``path`` (atomic)."""
        if self._fd is None:
            return
        try:
            self.flush()
        finally:
            os.close(self._fd)
            self._fd = None
            os.replace(self.part, self.path)

    def __enter__(self) -> ChunkedJsonlWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
