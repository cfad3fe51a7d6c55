"""The test suite itself: every test asserts something, and no test hides behind a skip on a shipped file."""
import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent
CHECKS = {"raises", "warns", "approx", "fail"}


def _checks(node, helpers):
    for n in ast.walk(node):
        if isinstance(n, ast.Assert):
            return True
        if isinstance(n, ast.Call):
            f = n.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name.startswith("assert") or name in CHECKS or name in helpers:
                return True
    return False


def test_every_test_function_asserts():
    missing = []
    for path in sorted(TESTS.glob("test_*.py")):
        tree = ast.parse(path.read_text())
        funcs = [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)]
        # helpers that assert (fixtures and module functions called by tests); two passes for helper chains
        helpers = set()
        for _ in range(2):
            helpers |= {f.name for f in funcs if not f.name.startswith("test_") and _checks(f, helpers)}
        missing += [f"{path.name}::{f.name}" for f in funcs if f.name.startswith("test_") and not _checks(f, helpers)]
    assert not missing, missing


def test_no_skip_guard_on_a_shipped_file():
    bad = []
    for path in sorted(TESTS.glob("test_*.py")):
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if ("skip" in line and ("exists()" in line or "not generated" in line or "HAVE_" in line)
                    and "line" not in line):
                bad.append(f"{path.name}:{k}: {line.strip()}")
    assert not bad, bad
