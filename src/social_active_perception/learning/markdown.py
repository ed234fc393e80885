"""Read-modify-write of one ``## `` section of a shared Markdown file (docs/BENCHMARKS.md, docs/RESULTS.md)."""
from __future__ import annotations

from social_active_perception.io_utils import write_markdown_section


def replace_section(path: str, title: str, body: str, header: str = "# Results") -> str:
    """Replace the ``title`` section of ``path`` by ``body`` (or append it), atomically; returns the new text.

    Kept for the learning commands; the implementation is :func:`io_utils.write_markdown_section`.
    """
    return write_markdown_section(path, title, body, header.rstrip("\n") + "\n")
