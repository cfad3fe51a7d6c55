"""Ground-floor file helpers: atomic writes and JSON reading (used by every layer)."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from b1ctrl.errors import DataError

__all__ = ["write_atomic", "read_json"]


def write_atomic(path, text: str | bytes) -> Path:
    """Write ``text`` to ``path`` atomically (temporary file in the same folder, then rename).

    A crash or a full disk never leaves a half-written file behind.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(text, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8", "newline": ""})) as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def read_json(path, missing_hint=""):
    """Parse a JSON file; :class:`DataError` names the file (and line/column of a syntax error)."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataError(f"{path}: file not found{missing_hint}") from None
    except json.JSONDecodeError as exc:
        raise DataError(f"{path.name}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
