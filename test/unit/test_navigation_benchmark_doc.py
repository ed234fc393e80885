"""benchmarks/bench_navigation.py rewrites only its own section of docs/BENCHMARKS.md."""
from __future__ import annotations

import importlib.util
import os

import numpy as np

from social_active_perception.io_utils import package_path


def _bench():
    spec = importlib.util.spec_from_file_location("bench_navigation",
                                                  package_path("benchmarks", "bench_navigation.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_write_section_keeps_the_other_sections(tmp_path):
    bench = _bench()
    path = os.path.join(str(tmp_path), "BENCHMARKS.md")
    with open(path, "w", encoding="utf-8") as f:
        f.write("# Benchmarks\n\n## Policy\n\npolicy table\n")
    bench.write_section(path, "## Navigation\n\nfirst\n")
    with open(path, encoding="utf-8") as f:
        assert f.read() == "# Benchmarks\n\n## Policy\n\npolicy table\n\n## Navigation\n\nfirst\n"
    with open(path, "a", encoding="utf-8") as f:
        f.write("\n## Simulator\n\nsim\n")
    bench.write_section(path, "## Navigation\n\nsecond\n")
    with open(path, encoding="utf-8") as f:
        assert f.read() == "# Benchmarks\n\n## Policy\n\npolicy table\n\n## Navigation\n\nsecond\n\n## Simulator\n\nsim\n"


def test_benchmark_maps_are_the_stated_size():
    bench = _bench()
    for kind in ("hall", "rooms"):
        g = bench.make_map(kind)
        assert g.shape == (1200, 1200) and g.resolution == 0.05
        assert g.data[0].min() == 100 and (g.data == 0).mean() > 0.8
    np.testing.assert_array_equal(bench.make_map("hall").data, bench.make_map("hall").data)  # seeded
