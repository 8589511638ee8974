"""The README's "Python API" blocks run as written, in order, in one namespace (a fresh working directory).

Guards against documentation that drifts from the API: a renamed function, a changed return type or a
wrong claim in an ``assert`` of the README fails here.
"""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def python_api_blocks() -> list[str]:
    text = README.read_text(encoding="utf-8")
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_readme_python_api_blocks_run(tmp_path, monkeypatch, capsys):
    blocks = python_api_blocks()
    assert len(blocks) >= 4
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"README.md python block {i + 1}", "exec"), namespace)
    out = capsys.readouterr().out
    assert "True" in out and "allowed: 0 < m <= 20" in out
    assert list(tmp_path.iterdir()) == []  # only the block with out= writes, and it writes to a temp dir
