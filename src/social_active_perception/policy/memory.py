"""ID assignment and memory list of visited points (thesis 5.6.1).

* *ID assignment*: every newly acquired point is coupled with the first integer not assigned
  yet (a monotonically increasing counter, thesis footnote 8: no duplicates, IDs never reused).
* *Memory list*: the visited points as ``(ID, point)`` couples; a point seen again is
  "remembered" when its ID is already in the memory list.

The thesis does not say how a point seen again is recognised as the same point. Here an input
point keeps the ID of a known point within ``association_radius`` metres (default 0.45 m, the
Hall intimate-space radius: the thesis' own assumption, Eq 5.9, that two people are never closer),
with a one-to-one optimal assignment (Hungarian, ``scipy.optimize.linear_sum_assignment``): two
points of the same frame never share an ID. The ID list and the memory hold points of both the
LIKELY and the UNDEFINED class in one ID space: an ID names a place in the world (global frame
``map`` / ``odom``), whatever class the classifier gives it in a particular scan.

``x`` of a group (Eq 5.12) = number of its points whose ID is not in the memory list
(:meth:`PointMemory.count_unvisited`).
"""
from __future__ import annotations

from typing import Dict, Optional, Tuple

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

DEFAULT_ASSOCIATION_RADIUS = 0.45
"""Metres; Hall intimate-space radius (thesis Eq 5.9). Not specified by the thesis for IDs."""


def as_points(points) -> np.ndarray:
    """Validate an (N, 2) array of finite points (empty input -> shape (0, 2))."""
    p = np.asarray(points, dtype=float)
    if p.size == 0:
        return np.empty((0, 2), dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError("points must have shape (N, 2), got %s" % (p.shape,))
    if not np.isfinite(p).all():
        raise ValueError("points must be finite")
    return p


def gated_assignment(a: np.ndarray, b: np.ndarray, radius: float) -> Tuple[np.ndarray, np.ndarray]:
    """One-to-one matching of rows of ``a`` (N, 2) to rows of ``b`` (M, 2) within ``radius``.

    Maximises the number of pairs closer than or at ``radius``, then minimises their summed
    distance (Hungarian algorithm with a prohibitive cost for pairs beyond the gate). Only the
    rows / columns that have a neighbour within the gate enter the assignment. Returns index
    arrays ``(ia, ib)`` of the matched pairs, sorted by ``ia``.
    """
    empty = (np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64))
    if len(a) == 0 or len(b) == 0:
        return empty
    dist = cdist(a, b)
    gate = dist <= radius
    rows = np.flatnonzero(gate.any(axis=1))
    if rows.size == 0:
        return empty
    cols = np.flatnonzero(gate.any(axis=0))
    sub = dist[np.ix_(rows, cols)]
    sub_gate = gate[np.ix_(rows, cols)]
    # Any infeasible pair costs more than a full set of feasible ones: cardinality first.
    big = (min(len(rows), len(cols)) + 1) * (radius + 1.0)
    cost = np.where(sub_gate, sub, big)
    r, c = linear_sum_assignment(cost)
    keep = sub_gate[r, c]
    ia, ib = rows[r[keep]], cols[c[keep]]
    order = np.argsort(ia, kind="stable")
    return ia[order].astype(np.int64), ib[order].astype(np.int64)


class PointMemory:
    """ID list (every point ever seen) and memory list (the visited ones), thesis 5.6.1.

    Positions are in the global frame (``map`` or ``odom``). ``update_positions`` (default True)
    moves a known ID to where it was matched last, so a walking person keeps its ID; the memory
    list keeps the position at the time of the visit, as the thesis' ``(ID, point)`` couple.
    """

    def __init__(self, association_radius: float = DEFAULT_ASSOCIATION_RADIUS, first_id: int = 0,
                 update_positions: bool = True) -> None:
        if not association_radius >= 0:
            raise ValueError("association_radius must be >= 0, got %r" % (association_radius,))
        self.association_radius = float(association_radius)
        self.update_positions = bool(update_positions)
        self._next_id = int(first_id)
        self._ids = np.empty(0, dtype=np.int64)
        self._positions = np.empty((0, 2), dtype=float)
        self._visited: Dict[int, Tuple[float, float]] = {}

    @property
    def next_id(self) -> int:
        """The first integer not assigned yet (the ID the next new point gets)."""
        return self._next_id

    @property
    def ids(self) -> np.ndarray:
        """All assigned IDs (ascending)."""
        return self._ids.copy()

    @property
    def positions(self) -> np.ndarray:
        """Last known position of every assigned ID, aligned with :attr:`ids`."""
        return self._positions.copy()

    @property
    def memory_list(self) -> Dict[int, Tuple[float, float]]:
        """Visited points: ``{ID: (x, y)}`` at the time of the visit."""
        return dict(self._visited)

    def __len__(self) -> int:
        return len(self._visited)

    def assign_ids(self, points) -> np.ndarray:
        """IDs of ``points`` (N, 2): known IDs within the association radius, else new ones.

        New IDs are given in input order, each the first integer not assigned yet.
        """
        p = as_points(points)
        out = np.empty(len(p), dtype=np.int64)
        ia, ib = gated_assignment(p, self._positions, self.association_radius)
        out[ia] = self._ids[ib]
        if self.update_positions and len(ia):
            self._positions[ib] = p[ia]
        new_rows = np.setdiff1d(np.arange(len(p)), ia, assume_unique=True)
        if new_rows.size:
            new_ids = np.arange(self._next_id, self._next_id + new_rows.size, dtype=np.int64)
            out[new_rows] = new_ids
            self._next_id += int(new_rows.size)
            self._ids = np.concatenate([self._ids, new_ids])
            self._positions = np.concatenate([self._positions, p[new_rows]], axis=0)
        return out

    def mark_visited(self, ids, points=None) -> int:
        """Insert ``ids`` into the memory list; returns how many were not there before.

        ``points`` (same length) are stored as the values; by default the last known positions.
        """
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        if points is None:
            idx = np.searchsorted(self._ids, ids)
            idx = np.clip(idx, 0, max(len(self._ids) - 1, 0))
            if len(ids) and (len(self._ids) == 0 or not np.array_equal(self._ids[idx], ids)):
                raise KeyError("mark_visited: unknown ID among %s" % (ids.tolist(),))
            pts = self._positions[idx] if len(ids) else np.empty((0, 2))
        else:
            pts = as_points(points)
            if len(pts) != len(ids):
                raise ValueError("ids and points differ in length")
        before = len(self._visited)
        for i, q in zip(ids.tolist(), pts.tolist()):
            self._visited.setdefault(int(i), (float(q[0]), float(q[1])))
        return len(self._visited) - before

    def is_visited(self, ids) -> np.ndarray:
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        if not self._visited:
            return np.zeros(len(ids), dtype=bool)
        return np.isin(ids, np.fromiter(self._visited.keys(), dtype=np.int64, count=len(self._visited)))

    def count_unvisited(self, ids, labels, n_clusters: Optional[int] = None) -> np.ndarray:
        """``x`` per group: how many of its points are not in the memory list (Eq 5.12 input).

        ``labels[i]`` is the group of point ``i`` (0..K-1). Returns an int array of length K.
        """
        labels = np.asarray(labels, dtype=np.int64).reshape(-1)
        if n_clusters is None:
            n_clusters = int(labels.max()) + 1 if labels.size else 0
        if n_clusters == 0:
            return np.zeros(0, dtype=np.int64)
        unvisited = (~self.is_visited(ids)).astype(float)
        return np.bincount(labels, weights=unvisited, minlength=n_clusters).astype(np.int64)
