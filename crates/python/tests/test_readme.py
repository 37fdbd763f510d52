"""The README's Python snippet runs as written (from the repository root)."""

import os
import re

from conftest import REPO


def test_the_readme_snippet_runs(capsys):
    text = (REPO / "README.md").read_text()
    m = re.search(r"<!-- python-snippet[^>]*-->\n```python\n(.*?)```", text, re.S)
    assert m, "README.md: no python snippet after the python-snippet marker"
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        exec(compile(m.group(1), "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("ok (")
    assert len(out) == 10 and all(line.endswith(" ok") or " no_" in line for line in out[1:])
