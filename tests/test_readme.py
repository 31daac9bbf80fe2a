"""The README's Python examples run as written."""

from __future__ import annotations

import os
import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_readme_has_python_examples():
    assert python_blocks()


def test_readme_python_examples_run(tmp_path, capsys):
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        for block in python_blocks():
            exec(compile(block, str(README), "exec"), {"__name__": "readme"})
    finally:
        os.chdir(cwd)
    assert (tmp_path / "saropt-out" / "python-example" / "metrics.json").is_file()
    out = capsys.readouterr().out
    assert re.search(r"^\d+\.\d+ \d+$", out, flags=re.M)
    assert re.search(r"^\{'robot_0': .*\} \(200, 320, 3\)$", out, flags=re.M)
