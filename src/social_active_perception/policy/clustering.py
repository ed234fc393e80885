"""Grouping of points into (potential) social groups, thesis 5.5.

Hierarchical agglomerative clustering with Ward linkage and a distance threshold of 2.4 m (two
Hall personal spaces of 1.2 m, Fig 5.7), number of clusters free, groups of size 1 allowed. The
thesis runs it separately on the LIKELY points and on the UNDEFINED points.

Backends:

* ``"sklearn"`` (the thesis): ``sklearn.cluster.AgglomerativeClustering(n_clusters=None,
  distance_threshold=2.4, linkage="ward")``. Clusters are not merged when their Ward linkage
  distance is ``>=`` the threshold; for two single points the Ward distance is their Euclidean
  distance, so two points exactly 2.4 m apart stay in different groups (thesis 5.5: "greater
  than or equal to").
* ``"scipy"``: ``scipy.cluster.hierarchy.linkage(method="ward")`` + ``fcluster(criterion=
  "distance")`` with the threshold moved one ulp down (fcluster merges at ``<=``), the same
  partition without scikit-learn's estimator overhead (see benchmarks/bench_policy.py).

Ward is variance-minimising, not single-linkage: two points closer than 2.4 m can end in
different groups when they belong to larger groups whose centroids are far apart.

Labels are renumbered by first appearance (the group of point 0 is group 0, ...), so a result
does not depend on the backend's internal numbering.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

DISTANCE_THRESHOLD = 2.4
"""Metres, thesis 5.5 and Table 5.23 (distance_clustering)."""

BACKENDS = ("sklearn", "scipy")


@dataclass(frozen=True)
class ClusterResult:
    """Groups of an (N, 2) point set: ``labels`` (N,) in 0..K-1, ``centroids`` (K, 2), ``sizes`` (K,)."""

    labels: np.ndarray
    centroids: np.ndarray
    sizes: np.ndarray

    @property
    def n_clusters(self) -> int:
        return int(len(self.sizes))


def _relabel_by_first_appearance(labels: np.ndarray) -> np.ndarray:
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[inverse.reshape(-1)]


def _raw_labels(points: np.ndarray, threshold: float, backend: str) -> np.ndarray:
    # scipy warns when an (N, 2) observation array happens to look like a 2x2 distance matrix
    # (e.g. [[0, a], [a, 0]]); the input is always observations here.
    from scipy.cluster.hierarchy import ClusterWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClusterWarning)
        return _fit(points, threshold, backend)


def _fit(points: np.ndarray, threshold: float, backend: str) -> np.ndarray:
    if backend == "sklearn":
        from sklearn.cluster import AgglomerativeClustering

        model = AgglomerativeClustering(n_clusters=None, distance_threshold=threshold, linkage="ward")
        return model.fit_predict(points)
    if backend == "scipy":
        from scipy.cluster.hierarchy import fcluster, linkage

        z = linkage(points, method="ward")
        return fcluster(z, t=np.nextafter(threshold, -np.inf), criterion="distance")
    raise ValueError("unknown clustering backend %r (expected one of %s)" % (backend, BACKENDS))


def cluster_points(points, distance_threshold: float = DISTANCE_THRESHOLD, backend: str = "sklearn") -> ClusterResult:
    """Ward agglomerative clustering of ``points`` (N, 2) [m] with a merge threshold [m].

    0 points give 0 groups and 1 point gives one singleton group (scikit-learn needs >= 2
    samples, so these are handled here). Non-finite points are rejected with ValueError.
    """
    if backend not in BACKENDS:
        raise ValueError("unknown clustering backend %r (expected one of %s)" % (backend, BACKENDS))
    if not distance_threshold > 0:
        raise ValueError("distance_threshold must be > 0, got %r" % (distance_threshold,))
    p = np.asarray(points, dtype=float)
    if p.size == 0:
        return ClusterResult(np.empty(0, dtype=np.int64), np.empty((0, 2)), np.empty(0, dtype=np.int64))
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError("points must have shape (N, 2), got %s" % (p.shape,))
    if not np.isfinite(p).all():
        raise ValueError("points must be finite")
    if len(p) == 1:
        labels = np.zeros(1, dtype=np.int64)
    else:
        labels = _relabel_by_first_appearance(_raw_labels(p, float(distance_threshold), backend))
    sizes = np.bincount(labels).astype(np.int64)
    centroids = np.stack([np.bincount(labels, weights=p[:, 0]), np.bincount(labels, weights=p[:, 1])],
                         axis=1) / sizes[:, None]
    return ClusterResult(labels, centroids, sizes)
