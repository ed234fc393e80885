"""tools/param_table.py: the README's parameter tables are generated from config/*.yaml and current."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest
import yaml

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))

import param_table as pt  # noqa: E402

SAMPLE = """# header of the file: belongs to no key
top: 1            # inline comment
# block comment above
group:
  a: 0.5          # m, radius | with a pipe
  # about b
  b: [1, 2]
  c: 'x # not a comment'
  d: null

tail: true
"""


def test_readme_is_up_to_date():
    """`python tools/param_table.py --check` passes (run the tool after editing config/*.yaml)."""
    out = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "param_table.py"), "--check"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr


def test_check_fails_on_a_stale_readme(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("intro\n%s\nold table\n%s\noutro\n" % (pt.START, pt.END))
    assert pt.main(["--check", "--readme", str(readme)]) == 1
    assert pt.main(["--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("intro\n%s\n" % pt.START) and text.endswith("%s\noutro\n" % pt.END)
    assert "old table" not in text and "| `classifier/template/mu_r` | `0.0666` |" in text
    assert pt.main(["--check", "--readme", str(readme)]) == 0
    readme.write_text("no markers\n")
    assert pt.main(["--check", "--readme", str(readme)]) == 2


def test_comments_by_path():
    c = pt.comments_by_path(SAMPLE)
    assert "top" in c and c["top"] == "inline comment"  # the file header is not top's description
    assert c["group"] == "block comment above"
    assert c["group/a"] == "m, radius | with a pipe"
    assert c["group/b"] == "about b"
    assert c["group/c"] == "see `group/b`"  # follows a block-commented key without a break
    assert "tail" not in c


def test_split_comment_and_flatten():
    assert pt.split_comment("1.0   # m") == ("1.0", "m")
    assert pt.split_comment("'a # b'  # c") == ("'a # b'", "c")
    assert pt.split_comment("abc#def") == ("abc#def", "")
    rows = pt.flatten(yaml.safe_load(SAMPLE))
    assert rows == [("top", 1), ("group/a", 0.5), ("group/b", [1, 2]), ("group/c", "x # not a comment"),
                    ("group/d", None), ("tail", True)]


def test_every_config_key_is_in_the_generated_table():
    body = pt.generate()
    for path in sorted(os.listdir(os.path.join(ROOT, "config"))):
        if not path.endswith(".yaml"):
            continue
        assert "#### `config/%s`" % path in body
        with open(os.path.join(ROOT, "config", path)) as f:
            for key, value in pt.flatten(yaml.safe_load(f)):
                assert "| `%s` | %s |" % (key, pt.cell(pt.format_value(value))) in body, (path, key)


@pytest.mark.parametrize("value,text", [(None, "`null`"), (True, "`true`"), ("", '`""`'), (0.1, "`0.1`"),
                                        ([1, 2.5], "`[1, 2.5]`"), ("a|b", "`a|b`")])
def test_format_value(value, text):
    assert pt.format_value(value) == text
