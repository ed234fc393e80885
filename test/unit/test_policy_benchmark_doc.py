"""benchmarks/bench_policy.py rewrites only its own section of docs/BENCHMARKS.md."""
from __future__ import annotations

import importlib.util
import os

import numpy as np

from social_active_perception.io_utils import package_path


def _bench():
    spec = importlib.util.spec_from_file_location("bench_policy", package_path("benchmarks", "bench_policy.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_write_section_keeps_the_other_sections(tmp_path):
    bench = _bench()
    path = os.path.join(str(tmp_path), "BENCHMARKS.md")
    bench.write_section(path, "## Policy\n\nfirst\n")
    with open(path, encoding="utf-8") as f:
        first = f.read()
    assert first.startswith("# Benchmarks\n") and first.endswith("\n\n## Policy\n\nfirst\n")
    header = first[: -len("## Policy\n\nfirst\n")]
    with open(path, "a", encoding="utf-8") as f:
        f.write("\n## Simulator\n\nsim table\n")
    bench.write_section(path, "## Policy\n\nsecond\n")
    with open(path, encoding="utf-8") as f:
        text = f.read()
    assert text == header + "## Policy\n\nsecond\n\n## Simulator\n\nsim table\n"
    # Policy last in the file is replaced too, the Simulator section above it untouched.
    with open(path, "w", encoding="utf-8") as f:
        f.write("# Benchmarks\n\n## Simulator\n\nsim\n\n## Policy\n\nold\n")
    bench.write_section(path, "## Policy\n\nnew\n")
    with open(path, encoding="utf-8") as f:
        assert f.read() == "# Benchmarks\n\n## Simulator\n\nsim\n\n## Policy\n\nnew\n"


def test_scene_has_the_state_size_of_table_5_4():
    pl, pu, _ = _bench().make_scene(0)
    assert pl.shape == (106, 2) and pu.shape == (106, 2) and np.isfinite(pl).all()
