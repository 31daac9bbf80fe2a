"""Reading the user's input files safely: regular files only, a size cap, a strict YAML 1.2 loader.

:func:`read_input_bytes` refuses anything that is not a regular file (a FIFO would
block, ``/dev/zero`` never ends) and files larger than :func:`max_input_bytes`
(parsing a multi-megabyte YAML file takes minutes).  :func:`load_yaml_text` is a
YAML 1.2 safe loader (ruamel.yaml): no Python objects, no base-60 numbers
(``1:10`` is the string ``"1:10"``, not 70), no ``yes``/``no`` booleans, duplicate
keys refused, merge keys (``<<``) refused, a document whose aliases expand to more
than :data:`MAX_YAML_NODES` values refused (a "billion laughs" file).  Line ends
(``\r\n``, a bare ``\r``, and the Unicode line separators) are normalised to ``\n``
before the ``%YAML`` version directive is looked for, so no line-end trick hides one.  Every failure is an
:class:`~saropt.errors.InputError` of one line that names the file.
"""

from __future__ import annotations

import os
import re
import stat
import sys
from pathlib import Path

from saropt.errors import InputError

__all__ = ["DEFAULT_MAX_INPUT_BYTES", "MAX_YAML_NODES", "SIZE_VARIABLE", "load_yaml_text",
           "max_input_bytes", "normalise_line_ends", "read_input_bytes", "read_input_yaml"]

DEFAULT_MAX_INPUT_BYTES = 512 * 1024
"""The largest input file read (scenario and study files), unless SAROPT_MAX_INPUT_BYTES says."""

SIZE_VARIABLE = "SAROPT_MAX_INPUT_BYTES"
"""The environment variable that raises or lowers the input size cap (a number of bytes)."""

MAX_YAML_NODES = 1_000_000
"""The most values a YAML document may hold once its aliases are expanded."""

_DIRECTIVE = re.compile(r"^%YAML[ \t]+(\S+)", re.MULTILINE)
_LINE_ENDS = re.compile("\r\n|[\r\x85\u2028\u2029]")


class _MergeKey(Exception):
    """A ``<<`` merge key met while constructing a mapping (carries its line)."""

    def __init__(self, line: int, column: int) -> None:
        super().__init__(line, column)
        self.line, self.column = line, column


def _constructor():
    """ruamel.yaml's safe constructor without merge keys (``<<``: a YAML 1.1 type)."""
    from ruamel.yaml.constructor import SafeConstructor

    class NoMergeConstructor(SafeConstructor):
        def flatten_mapping(self, node):
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    mark = key_node.start_mark
                    raise _MergeKey(mark.line + 1, mark.column + 1)
            return super().flatten_mapping(node)

    return NoMergeConstructor


def normalise_line_ends(text: str) -> str:
    """``text`` with every line end (``\r\n``, ``\r``, NEL, LS, PS) written as ``\n``."""
    return _LINE_ENDS.sub("\n", text)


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

    text = normalise_line_ends(text)
    for version in _DIRECTIVE.findall(text):
        if version != "1.2":
            raise InputError(f"{source}: `%YAML {version}` directive: saropt reads YAML 1.2 only; "
                             "remove the directive")
    loader = YAML(typ="safe", pure=True)
    loader.Constructor = _constructor()
    try:
        data = loader.load(text)
    except _MergeKey as exc:
        raise InputError(f"{source}: merge key `<<` at line {exc.line}, column {exc.column}: "
                         "saropt reads YAML 1.2, which has no merge keys; write the keys out") from None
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
    except ValueError as exc:  # an integer of more digits than Python converts (4300)
        if "digits" not in str(exc):
            raise
        raise InputError(f"{source}: a number has more digits than saropt reads "
                         f"({sys.get_int_max_str_digits()}); no key takes such a number") from None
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
