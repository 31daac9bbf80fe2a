"""Reading the user's input files safely: regular files only, a size cap, a strict YAML 1.2 loader.

:func:`read_input_bytes` refuses anything that is not a regular file (a FIFO would
block, ``/dev/zero`` never ends) and files larger than :func:`max_input_bytes`
(parsing a multi-megabyte YAML file takes minutes).  :func:`load_yaml_text` is a
YAML 1.2 safe loader (ruamel.yaml): no Python objects, no base-60 numbers
(``1:10`` is the string ``"1:10"``, not 70), no ``yes``/``no`` booleans, duplicate
keys refused, a document whose aliases expand to more than :data:`MAX_YAML_NODES`
values refused (a "billion laughs" file).  Every failure is an
:class:`~saropt.errors.InputError` of one line that names the file.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

from saropt.errors import InputError

__all__ = ["DEFAULT_MAX_INPUT_BYTES", "MAX_YAML_NODES", "SIZE_VARIABLE", "load_yaml_text",
           "max_input_bytes", "read_input_bytes", "read_input_yaml"]

DEFAULT_MAX_INPUT_BYTES = 512 * 1024
"""The largest input file read (scenario and study files), unless SAROPT_MAX_INPUT_BYTES says."""

SIZE_VARIABLE = "SAROPT_MAX_INPUT_BYTES"
"""The environment variable that raises or lowers the input size cap (a number of bytes)."""

MAX_YAML_NODES = 1_000_000
"""The most values a YAML document may hold once its aliases are expanded."""

_DIRECTIVE = re.compile(r"^%YAML[ \t]+(\S+)", re.MULTILINE)


def max_input_bytes() -> int:
    """The input size cap in bytes: SAROPT_MAX_INPUT_BYTES if set (a positive integer), else 512 KiB."""
    text = os.environ.get(SIZE_VARIABLE)
    if text is None:
        return DEFAULT_MAX_INPUT_BYTES
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"{SIZE_VARIABLE}={text!r}: not a number of bytes") from None
    if value < 1:
        raise InputError(f"{SIZE_VARIABLE}={text!r}: must be at least 1")
    return value


def _size_text(n: int) -> str:
    return f"{n / 1024:.0f} KiB" if n < 1024 * 1024 else f"{n / 1024 / 1024:.1f} MiB"


def read_input_bytes(path: str | Path) -> bytes:
    """The content of the regular file ``path``; InputError for anything else or a file over the cap.

    The file is opened without following it into a blocking read (``O_NONBLOCK``)
    and checked with ``fstat`` on the open descriptor, so a FIFO, a device or a
    directory is refused at once, whatever the path names.
    """
    p = Path(path)
    cap = max_input_bytes()
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{p}: is a directory, not a file") from None
    except NotADirectoryError:
        raise InputError(f"{p}: no such file (a parent of it is not a directory)") from None
    except PermissionError:
        raise InputError(f"{p}: cannot read the file (permission denied)") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot open the file ({exc.strerror or exc.__class__.__name__})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"{p}: is a directory, not a file")
        if not stat.S_ISREG(st.st_mode):
            kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device" if
                    stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                    "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
            raise InputError(f"{p}: is {kind}; give a regular file")
        if st.st_size > cap:
            raise InputError(f"{p}: the file is {_size_text(st.st_size)}, larger than the input size "
                             f"cap of {_size_text(cap)} ({SIZE_VARIABLE}={cap})")
        chunks, total = [], 0
        while True:  # read at most cap + 1 bytes: a file that grows while read is caught too
            try:
                chunk = os.read(fd, min(1 << 20, cap + 1 - total))
            except BlockingIOError:  # pragma: no cover - regular files do not block
                continue
            except OSError as exc:
                raise InputError(f"{p}: cannot read the file ({exc.strerror or exc})") from None
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > cap:
                raise InputError(f"{p}: the file is larger than the input size cap of "
                                 f"{_size_text(cap)} ({SIZE_VARIABLE}={cap})")
        return b"".join(chunks)
    finally:
        os.close(fd)


def _count_nodes(data: object, limit: int) -> int:
    """Values in ``data`` with aliases expanded (shared containers counted each time), up to ``limit``."""
    memo: dict[int, int] = {}

    def size(node: object, depth: int) -> int:
        if isinstance(node, (dict, list, tuple)):
            key = id(node)
            if key in memo:
                return memo[key]
            memo[key] = limit + 1  # a cycle (a recursive alias) counts as too large
            items = list(node.keys()) + list(node.values()) if isinstance(node, dict) else node
            total = 1
            for item in items:
                total += size(item, depth + 1)
                if total > limit:
                    break
            memo[key] = total
            return total
        return 1

    return size(data, 0)


def load_yaml_text(text: str, source: str) -> object:
    """Parse ``text`` as YAML 1.2 (safe types only); InputError naming ``source`` and the line."""
    from ruamel.yaml import YAML
    from ruamel.yaml.error import MarkedYAMLError, YAMLError

    for version in _DIRECTIVE.findall(text):
        if version != "1.2":
            raise InputError(f"{source}: `%YAML {version}` directive: saropt reads YAML 1.2 only; "
                             "remove the directive")
    loader = YAML(typ="safe", pure=True)
    try:
        data = loader.load(text)
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = " ".join(str(exc.problem or exc.context or "malformed YAML").split())
        if exc.__class__.__name__ == "DuplicateKeyError":
            raise InputError(f"{source}: duplicate key{where}: {problem}") from None
        raise InputError(f"{source}: broken YAML{where}: {problem}") from None
    except YAMLError as exc:
        raise InputError(f"{source}: broken YAML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise InputError(f"{source}: broken YAML: nested too deeply") from None
    if _count_nodes(data, MAX_YAML_NODES) > MAX_YAML_NODES:
        raise InputError(f"{source}: the YAML document expands to more than {MAX_YAML_NODES:,} "
                         "values (aliases repeated too often)")
    return data


def read_input_yaml(path: str | Path) -> object:
    """Parsed YAML 1.2 of the regular file ``path`` (checked by :func:`read_input_bytes`)."""
    raw = read_input_bytes(path)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    if "\0" in text:
        raise InputError(f"{path}: not a text file (it holds NUL bytes)")
    return load_yaml_text(text.removeprefix("\ufeff"), str(path))
