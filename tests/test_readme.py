"""README's Python snippets run as written (they are the first code a new user copies)."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.DOTALL)


def test_readme_has_python_snippets():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_snippet_runs(code, capsys):
    import matplotlib

    matplotlib.use("Agg")
    namespace: dict = {}
    exec(compile(code, str(README), "exec"), namespace)
    # it ran to its end (every top-level name it assigns exists) and printed what it promises to print
    tree = ast.parse(code)
    assigned = {t.id for n in tree.body if isinstance(n, ast.Assign) for t in n.targets
                if isinstance(t, ast.Name)}
    assert assigned <= set(namespace), assigned - set(namespace)
    if "print(" in code:
        assert capsys.readouterr().out.strip()
