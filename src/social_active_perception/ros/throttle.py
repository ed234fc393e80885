"""Throttled logging per *fault kind*, not per line of code (issue 16).

``rospy.logwarn_throttle(period, msg)`` keys its throttle by the calling line, so two different
faults reported from one line share a window (the second prints nothing), and how many messages
were dropped is never said. :class:`FaultLog` keys by a kind the caller names (``"bad_scan"``,
``"map_nan_origin"``, ...): the first fault of a kind is logged at once, the next ones within
``period`` seconds are counted, and the first one after the window says how many were suppressed::

    faults = FaultLog(period=10.0)
    faults.warn("too_many_beams", "scan has 100000 beams > max_beams 4096: skipped")

The clock is wall time (``time.monotonic``; a stalled ``/clock`` must not silence a node) unless
one is given; the log function defaults to ``rospy.logwarn`` / ``rospy.logerr`` (rospy is imported
only then), so the class is unit-testable with a fake clock and a list.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass
from typing import Callable, Dict, Optional


@dataclass
class _Kind:
    last: float  # clock time of the last logged message of this kind
    suppressed: int = 0  # messages of this kind dropped since


def _rospy_log(level: str) -> Callable[[str], None]:
    import rospy

    return {"warn": rospy.logwarn, "error": rospy.logerr, "info": rospy.loginfo}[level]


class FaultLog:
    """Throttled log lines per fault kind (see the module docstring).

    Args:
        period: seconds between two lines of one kind (> 0).
        clock: callable returning seconds (default ``time.monotonic``).
        log: ``log(level, text)`` sink (default: rospy's logwarn / logerr / loginfo by level).
        prefix: prepended to every line (e.g. the node name ``"/nav_server: "``).
    """

    def __init__(self, period: float = 10.0, clock: Optional[Callable[[], float]] = None,
                 log: Optional[Callable[[str, str], None]] = None, prefix: str = "") -> None:
        if not period > 0:
            raise ValueError("FaultLog period must be > 0 s, got %r" % (period,))
        self.period = float(period)
        self.clock = clock or time.monotonic
        self._log = log
        self.prefix = prefix
        self._kinds: Dict[str, _Kind] = {}

    def _emit(self, level: str, text: str) -> None:
        if self._log is not None:
            self._log(level, text)
        else:
            _rospy_log(level)(text)

    def report(self, level: str, kind: str, msg: str, period: Optional[float] = None) -> bool:
        """Log ``msg`` at ``level`` ("warn" | "error" | "info") unless ``kind`` was logged less than
        ``period`` s (default: the log's) ago, then it is counted; returns whether a line was written."""
        now = float(self.clock())
        k = self._kinds.get(kind)
        if k is not None and now - k.last < (self.period if period is None else float(period)):
            k.suppressed += 1
            return False
        text = self.prefix + msg
        if k is not None and k.suppressed:
            text += " (%d more '%s' in the last %.0f s)" % (k.suppressed, kind, now - k.last)
        self._kinds[kind] = _Kind(last=now)
        self._emit(level, text)
        return True

    def warn(self, kind: str, msg: str, period: Optional[float] = None) -> bool:
        """:meth:`report` at warning level."""
        return self.report("warn", kind, msg, period)

    def error(self, kind: str, msg: str, period: Optional[float] = None) -> bool:
        """:meth:`report` at error level."""
        return self.report("error", kind, msg, period)

    def suppressed(self, kind: str) -> int:
        """Messages of ``kind`` dropped since its last line."""
        k = self._kinds.get(kind)
        return k.suppressed if k is not None else 0


_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|\bnan\b|\binf\b")


def fault_kind(reason: str) -> str:
    """The kind of a free-text fault reason: the text with its numbers replaced by ``#``, so
    ``"scan has 100000 beams > max_beams 4096: skipped"`` and the same with 99999 beams are one kind."""
    return _NUMBER.sub("#", reason)
