"""Ground-floor file helpers: atomic writes and JSON reading (used by every layer).

Guarantees of :func:`write_atomic` (README, "Error handling"):

* the target is either the old file or the complete new one, never half written (temporary file in
  the same folder, ``fsync``, rename);
* the new file gets the mode a plain ``open(path, "w")`` would give it: ``0o666`` minus the umask,
  or the mode of the file it replaces (``mkstemp`` alone would leave ``0o600``);
* a symbolic link is written through (its target is replaced, the link kept); a character device
  (``/dev/null``, ``/dev/full``, a terminal) is written in place, as ``cp`` does, never replaced by
  a regular file; directories, FIFOs and sockets are refused;
* the temporary file is removed on any exception, ``KeyboardInterrupt`` (SIGINT) included, and on
  SIGTERM when the command line installed its handler (:func:`b1ctrl.cli.main`); a temporary file
  left by a *killed* writer (SIGKILL, power loss) carries the writer's pid and is removed by the next
  write to the same target once that process is gone;
* an ``OSError`` names the target, never the internal temporary file.
"""
from __future__ import annotations

import errno
import json
import os
import stat
import tempfile
from pathlib import Path

from b1ctrl.errors import DataError

__all__ = ["check_regular_file", "write_atomic", "read_json", "check_output_path", "json_dumps", "json_safe", "MAX_JSON_BYTES",
           "MAX_JSON_DEPTH"]

#: Largest JSON file :func:`read_json` accepts, bytes (a data file is a few kB).
MAX_JSON_BYTES = 1_000_000
#: Deepest nesting of objects/arrays :func:`read_json` accepts.
MAX_JSON_DEPTH = 32


def _umask() -> int:
    # Linux reports the umask in /proc without changing it (no window in which another thread
    # would create files with a wrong mask); elsewhere set and restore it at once
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    m = os.umask(0o022)
    os.umask(m)
    return m


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _clean_stale(folder: Path, name: str) -> None:
    """Remove ``.<name>.<pid>.*.tmp`` files whose writer process no longer exists."""
    prefix = f".{name}."
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for e in entries:
        n = e.name
        if not (n.startswith(prefix) and n.endswith(".tmp")):
            continue
        pid_part = n[len(prefix):].split(".", 1)[0]
        if not pid_part.isdigit():
            continue
        pid = int(pid_part)
        if pid != os.getpid() and not _pid_alive(pid):
            try:
                os.unlink(e.path)
            except OSError:
                pass


def check_output_path(path, what="output file") -> Path:
    """Refuse an output path that cannot be written, *before* a long computation starts.

    Parameters
    ----------
    path : path-like
        The file to be written later by :func:`write_atomic`.
    what : str
        How the message names the file (e.g. ``"--csv"``).

    Returns
    -------
    Path

    Raises
    ------
    OSError
        With the target as ``filename``: the path is a directory, FIFO or socket, or its folder
        exists but is not writable, or a path component is not a directory.
    """
    path = Path(path)
    if path.exists():
        st = path.stat()
        if stat.S_ISDIR(st.st_mode):
            raise OSError(errno.EISDIR, f"{what} is a directory", str(path))
        if not (stat.S_ISREG(st.st_mode) or stat.S_ISCHR(st.st_mode)):
            raise OSError(errno.EINVAL, f"{what} is not a regular file or character device", str(path))
        if not os.access(path, os.W_OK):
            raise OSError(errno.EACCES, f"{what} is not writable", str(path))
        return path
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OSError(errno.ENOTDIR, f"{what}: a path component is not a directory", str(path))
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OSError(errno.EACCES, f"{what}: folder is not writable", str(path))
    return path


def write_atomic(path, text: str | bytes) -> Path:
    """Write ``text`` to ``path`` atomically (temporary file in the same folder, then rename).

    A crash or a full disk never leaves a half-written file behind; see the module docstring for
    modes, links, devices and temporary-file cleanup.

    Parameters
    ----------
    path : path-like
        Target file; missing parent folders are created.
    text : str or bytes
        Content (``str`` is written as UTF-8 with the newlines unchanged).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        Named after ``path`` (never the temporary file).
    """
    path = Path(path)
    if not isinstance(text, (str, bytes)):
        raise TypeError(f"write_atomic needs str or bytes, got {type(text).__name__}")
    data = text if isinstance(text, bytes) else text.encode("utf-8")
    try:
        target = path.resolve() if path.is_symlink() else path
        if target.exists():
            st = target.stat()
            if stat.S_ISCHR(st.st_mode):
                # a device is written in place (cp semantics): replacing /dev/null by a file is wrong
                with open(target, "wb") as fh:
                    fh.write(data)
                    fh.flush()
                return path
            if not stat.S_ISREG(st.st_mode):
                kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
                raise OSError(errno.EISDIR if stat.S_ISDIR(st.st_mode) else errno.EINVAL,
                              f"output path is {kind}", str(path))
            mode = stat.S_IMODE(st.st_mode)
        else:
            mode = 0o666 & ~_umask()
        target.parent.mkdir(parents=True, exist_ok=True)
        _clean_stale(target.parent, target.name)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
    try:
        try:
            os.fchmod(fd, mode)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, target)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def check_regular_file(path, max_bytes: int, *, error=DataError, what: str = "file", hint: str = "") -> os.stat_result:
    """Refuse a missing, unreadable, non-regular (FIFO, device, directory) or oversized input file.

    Checked on the path's ``stat`` before it is opened, so a FIFO can never block a read.

    Parameters
    ----------
    path : Path
        The input file.
    max_bytes : int
        Largest accepted size.
    error : type
        The :class:`~b1ctrl.errors.B1ctrlError` subclass raised.
    what : str
        What the file is, for the messages ("table", "schedule", ...).
    hint : str
        Appended to the "not found" message (how to create the file, where it was named).

    Returns
    -------
    os.stat_result
    """
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: file not found{hint}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{path}: not a regular file; a {what} must be a plain file")
    if st.st_size > max_bytes:
        raise error(f"{path.name}: {st.st_size} bytes, larger than the {max_bytes} accepted for a {what}")
    return st


def read_json(path, missing_hint=""):
    """Parse a JSON file; :class:`DataError` names the file (and line/column of a syntax error).

    The file must be a regular file of at most :data:`MAX_JSON_BYTES` bytes nesting at most
    :data:`MAX_JSON_DEPTH` levels (so a hostile file cannot exhaust memory or the recursion limit);
    ``NaN``/``Infinity`` literals are refused (they are not JSON).

    Parameters
    ----------
    path : path-like
        The JSON file.
    missing_hint : str
        Appended to the "file not found" message (e.g. what the file is for).
    """
    path = Path(path)
    check_regular_file(path, MAX_JSON_BYTES, what="JSON file", hint=missing_hint)
    try:
        raw = path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{path.name}: cannot read as UTF-8 text ({type(exc).__name__})") from None

    def no_constant(name):
        raise ValueError(f"{name} is not valid JSON")

    # depth is checked on the raw text first: json's recursive parser would hit RecursionError
    depth = level = 0
    in_str = esc = False
    for ch in raw:
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            level += 1
            if level > depth:
                depth = level
                if depth > MAX_JSON_DEPTH:
                    raise DataError(f"{path.name}: JSON nested deeper than {MAX_JSON_DEPTH} levels")
        elif ch in "]}":
            level -= 1
    try:
        return json.loads(raw, parse_constant=no_constant)
    except json.JSONDecodeError as exc:
        raise DataError(f"{path.name}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except ValueError as exc:
        raise DataError(f"{path.name}: {exc}") from None


def json_safe(obj):
    """``obj`` with every non-finite float replaced by ``None`` and numpy/complex/Path values converted.

    JSON has no NaN or Infinity; Python's ``json`` would print them as bare ``NaN`` tokens that
    strict parsers (``jq``, JavaScript) reject. A missing number is ``null``.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numbers, strings, numpy scalars/arrays, complex, Path.
    """
    import math

    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a dependency
        np = None
    if obj is None or isinstance(obj, (bool, str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, complex):
        return [json_safe(obj.real), json_safe(obj.imag)]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if np is not None:
        if isinstance(obj, np.bool_):
            return bool(obj)
        if isinstance(obj, (np.integer, np.floating, np.complexfloating)):
            return json_safe(obj.item())
        if isinstance(obj, np.ndarray):
            return json_safe(obj.tolist())
    if hasattr(obj, "item") and callable(obj.item):   # pandas scalars
        return json_safe(obj.item())
    return str(obj)


def json_dumps(obj, indent=1) -> str:
    """Strictly valid JSON text of ``obj`` (non-finite numbers as ``null``, see :func:`json_safe`).

    Parameters
    ----------
    obj : object
        Value to encode.
    indent : int or None
        As for :func:`json.dumps`.
    """
    return json.dumps(json_safe(obj), indent=indent, allow_nan=False)
