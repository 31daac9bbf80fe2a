"""Writing a run to disk: the output contract of ``saropt solve`` (README, "Outputs"), all or nothing.

Every file is written to a temporary name in its folder and moved into place with
``os.replace``, so a file is either the old one or the complete new one, never
half-written.  A whole output folder is written the same way
(:class:`StagedFolder`): into a temporary sibling ``.<name>.tmp-<pid>-<random>``,
finished by ``manifest.json`` (every file with its size and SHA-256, written
last), then renamed into place; an existing folder is swapped out in one step
where the system can (``renameat2(RENAME_EXCHANGE)`` on Linux).  A folder with a
valid manifest is complete (:func:`manifest_problems`, :func:`run_folder_problems`).
Files are created with the process umask.
"""

from __future__ import annotations

import csv
import ctypes
import errno
import hashlib
import io
import json
import os
import shutil
import stat
import uuid
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.metrics import certainty_percent, run_metrics
from saropt.simulation import RunRecord

__all__ = [
    "MANIFEST_FILE",
    "RUN_FILES",
    "TIMESERIES_COLUMNS",
    "StagedFolder",
    "TargetAppeared",
    "atomic_write_bytes",
    "check_file_target",
    "commit_file",
    "new_temp_file",
    "remove_stale_temps",
    "check_folder_path",
    "manifest_problems",
    "prepare_output",
    "prepare_output_file",
    "run_folder_problems",
    "sha256_file",
    "write_manifest",
    "write_run",
]

MANIFEST_FILE = "manifest.json"
RUN_FILES = ("metrics.json", "timeseries.csv", "trajectories.csv", "victims.csv", "final_state.npz")
"""The files every run folder holds (the PNGs only when plots are on)."""

RENDER_FILES = ("animation.gif", "animation.mp4")
"""What ``saropt render`` writes into a run folder by default (``solve --force`` replaces them)."""

TIMESERIES_COLUMNS = ("step", "total_certainty", "certainty_percent", "victims_found",
                      "victims_deceased", "decision_time_s", "conflict")


def _temp_name(path: Path, suffix: str = "") -> Path:
    """A temporary sibling of ``path`` that names this process: ``.<name>.tmp-<pid>-<random>``
    (one a killed process left is recognised and removed by :func:`remove_stale_temps`)."""
    return path.parent / f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}{suffix}"


def remove_stale_temps(path: Path) -> None:
    """Remove the temporary siblings of ``path`` whose process is no longer alive (files a
    kill left behind; folders are left to :class:`StagedFolder`)."""
    try:
        siblings = list(Path(path).parent.glob(f".{Path(path).name}.tmp-*"))
    except OSError:
        return
    for p in siblings:
        pid_text = p.name.rsplit(".tmp-", 1)[-1].split("-", 1)[0]
        if pid_text.isdigit() and int(pid_text) != os.getpid() and not _alive(int(pid_text)) \
                and p.is_file() and not p.is_symlink():
            _unlink_quietly(p)


def new_temp_file(path: Path, suffix: str = "") -> tuple[int, Path]:
    """An open descriptor and the name of a new temporary sibling of ``path`` (ending in
    ``suffix``), created with mode 0666 less the umask (so the finished file follows the
    umask too)."""
    path = Path(path)
    remove_stale_temps(path)
    tmp = _temp_name(path, suffix)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    return fd, tmp


def check_file_target(path: Path, flag: str = "--out") -> None:
    """InputError naming ``flag`` if ``path`` exists and is not a regular file (a device node,
    a FIFO, a folder, a link to one): saropt never replaces such a thing."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise InputError(f"{flag} {path}: cannot be checked ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{flag} {path}: exists and is not a regular file; saropt does not "
                         "replace it; choose another file")


def commit_file(tmp: Path, path: Path, replace: bool = True, flag: str = "--out") -> None:
    """Move the finished temporary file ``tmp`` to ``path`` in one step.

    With ``replace`` an existing regular file is replaced (``os.replace``); without, the
    move fails if ``path`` exists, however late it appeared (a hard link, then the
    temporary name removed): :class:`TargetAppeared`, the other file kept."""
    path = Path(path)
    check_file_target(path, flag)
    if replace:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)
    except FileExistsError:
        _unlink_quietly(tmp)
        raise TargetAppeared(f"{flag} {path}: another file appeared there while this one was "
                             "written; it is kept and this one discarded (pass --force to "
                             "replace it)") from None
    except OSError as exc:  # a file system without hard links: check, then rename
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EXDEV,
                             errno.EMLINK):
            raise
        if os.path.lexists(path):
            _unlink_quietly(tmp)
            raise TargetAppeared(f"{flag} {path}: another file appeared there while this one "
                                 "was written; it is kept (pass --force to replace it)") from None
        os.rename(tmp, path)
        return
    _unlink_quietly(tmp)


def atomic_write_bytes(path: Path, data: bytes, replace: bool = True, flag: str = "--out") -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename).

    The file is created with mode 0666 less the process umask.  An OSError (a full
    disk, a read-only folder) names ``path``.  Without ``replace`` an existing file is
    kept (:class:`TargetAppeared`); a device node or other non-regular file is never
    replaced (InputError).
    """
    path = Path(path)
    tmp = path.parent / ".unset"
    try:
        fd, tmp = new_temp_file(path)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)
        commit_file(tmp, path, replace, flag)
    except OSError as exc:
        _unlink_quietly(tmp)
        if exc.filename is None:
            raise OSError(exc.errno, exc.strerror, str(path)) from exc
        raise
    except BaseException:
        _unlink_quietly(tmp)
        raise


def _unlink_quietly(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


# --- manifests ---------------------------------------------------------------------------------


def sha256_file(path: Path) -> str:
    """The SHA-256 hex digest of the file at ``path``, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def write_manifest(folder: str | Path) -> dict:
    """Write ``folder/manifest.json``: every file under ``folder`` with its size and SHA-256.

    Written last: a folder whose manifest matches its files is complete.
    """
    from saropt import __version__

    folder = Path(folder)
    files = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        if p.is_file() and rel != MANIFEST_FILE and not p.name.startswith("."):
            files[rel] = {"bytes": p.stat().st_size, "sha256": sha256_file(p)}
    manifest = {"format": 1, "saropt_version": __version__, "files": files}
    atomic_write_bytes(folder / MANIFEST_FILE, (json.dumps(manifest, indent=2) + "\n").encode())
    return manifest


def manifest_problems(folder: str | Path, check_sums: bool = True) -> list[str]:
    """Why ``folder`` is not a complete folder (empty list if its manifest matches its files)."""
    folder = Path(folder)
    path = folder / MANIFEST_FILE
    if not path.is_file():
        return [f"no {MANIFEST_FILE} (the folder was never completed)"]
    try:
        with open(path, encoding="utf-8") as fh:
            files = json.load(fh)["files"]
        items = [(str(rel), int(info["bytes"]), str(info["sha256"])) for rel, info in files.items()]
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        return [f"{MANIFEST_FILE} is unreadable or corrupt ({exc.__class__.__name__})"]
    out = []
    for rel, size, digest in items:
        p = folder / rel
        if ".." in Path(rel).parts or Path(rel).is_absolute():
            out.append(f"{MANIFEST_FILE} names {rel!r}, outside the folder")
        elif not p.is_file():
            out.append(f"{rel} is missing")
        elif p.stat().st_size != size:
            out.append(f"{rel} has {p.stat().st_size} bytes, not {size}")
        elif check_sums and sha256_file(p) != digest:
            out.append(f"{rel} does not match its checksum")
    return out


# --- all-or-nothing folders ------------------------------------------------------------------


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_stages(target: Path) -> None:
    """Remove temporary siblings of ``target`` left by a killed process (its pid is not alive)."""
    parent = target.parent
    if not parent.is_dir():
        return
    for p in parent.glob(f".{target.name}.tmp-*"):
        pid_text = p.name.rsplit(".tmp-", 1)[-1].split("-", 1)[0]
        if pid_text.isdigit() and int(pid_text) != os.getpid() and not _alive(int(pid_text)):
            shutil.rmtree(p, ignore_errors=True)


def check_folder_path(target: str | Path, flag: str = "--out") -> Path:
    """``target`` as a folder that can be written: InputError naming ``flag`` if it is a file,
    lies under a file, or its nearest existing ancestor is not writable.  Content is not looked at."""
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise InputError(f"{flag} {target}: exists and is not a directory")
    parent = target.parent
    ancestor = next((p for p in (parent, *parent.parents) if p.exists()), Path("."))
    if not ancestor.is_dir():
        raise InputError(f"{flag} {target}: {ancestor} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {target}: {ancestor} is not writable")
    return target


def _is_saropt_output(folder: Path, names: set[str]) -> bool:
    """Whether ``folder`` (holding ``names``) holds only what saropt wrote: the files of its
    manifest, or (no manifest) the files of a run, or only problem files."""
    names = {n for n in names if not n.startswith(".")}
    if MANIFEST_FILE in names:
        try:
            with open(folder / MANIFEST_FILE, encoding="utf-8") as fh:
                listed = {str(rel).split("/", 1)[0] for rel in json.load(fh)["files"]}
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return False
        return all(n in listed or n == MANIFEST_FILE or _problem_file(n) or n in RENDER_FILES
                   for n in names)
    if "metrics.json" in names:
        return names <= {*RUN_FILES, "scenario.json", "certainty.png", "paths.png", "run.json",
                         *RENDER_FILES}
    return all(_problem_file(n) for n in names)


def _problem_file(name: str) -> bool:
    return name.startswith("problem_") and name.endswith(".npz")


def prepare_output(target: str | Path, force: bool = False, flag: str = "--out") -> Path:
    """``target`` checked as a new output folder before any work: InputError naming ``flag`` if it
    is a file, lies under a file, cannot be created, or already holds files (unless ``force``).

    Even with ``force`` a folder is replaced only if it holds nothing but what saropt wrote
    there (the files of its manifest, of a run, or problem files) and not the current
    directory: a scenario file or notes kept in it are never deleted.
    """
    target = check_folder_path(target, flag)
    if target.is_dir():
        try:
            names = {p.name for p in target.iterdir()}
        except OSError as exc:
            raise InputError(f"{flag} {target}: cannot be read ({exc.strerror})") from None
        if names and not force:
            raise InputError(f"{flag} {target}: already holds files; pass --force to replace "
                             "the folder whole, or choose another folder")
        if names and not _is_saropt_output(target, names):
            raise InputError(f"{flag} {target}: holds files saropt did not write; it is not "
                             "replaced, not even with --force; choose another folder")
        if Path.cwd().resolve().is_relative_to(target.resolve()):
            raise InputError(f"{flag} {target}: holds the current directory; choose another folder")
    return target


def prepare_output_file(path: str | Path, flag: str = "--out") -> Path:
    """``path`` checked as a file to write before any work: InputError naming ``flag`` if it is a
    directory or its folder lies under a file or is not writable."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{flag} {path}: is a directory; give the file to write")
    ancestor = next((p for p in (path.parent, *path.parent.parents) if p.exists()), Path("."))
    if not ancestor.is_dir():
        raise InputError(f"{flag} {path}: {ancestor} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {path}: {ancestor} is not writable")
    return path


def _exchange(a: Path, b: Path) -> bool:
    """Swap the paths ``a`` and ``b`` in one step (Linux renameat2); False where not supported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    renameat2.restype = ctypes.c_int
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EPERM):
        return False
    raise OSError(err, os.strerror(err), str(b))


class TargetAppeared(InputError):
    """An output folder or file that was free when the work started holds a result now
    (another process finished first): it is kept, and this result is discarded."""


class StagedFolder:
    """An output folder written all or nothing: files go to :attr:`path`, a temporary sibling
    of ``target``; :meth:`commit` writes the manifest and renames the folder into place;
    :meth:`discard` removes it.

    Without ``replace`` the commit is a plain ``rename``, which the system refuses when
    ``target`` has meanwhile become a non-empty folder (another process committed first):
    :class:`TargetAppeared`, the other result kept.  With ``replace`` (``--force``) an
    existing folder is swapped out whole in one step where the system can.

    Use as a context manager: leaving the block by an exception discards the folder.
    """

    def __init__(self, target: str | Path, replace: bool = False, flag: str = "--out") -> None:
        self.target = Path(target)
        self.replace = replace
        self.flag = flag
        self.target.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale_stages(self.target)
        self.path = self.target.parent / f".{self.target.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self.path.mkdir()
        self.committed = False

    def commit(self) -> Path:
        """Write the manifest, then rename the folder into place; returns ``target``."""
        write_manifest(self.path)
        try:
            os.rename(self.path, self.target)  # no target, or an empty one
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR, errno.EISDIR):
                raise
            if not self.replace or exc.errno in (errno.ENOTDIR, errno.EISDIR):
                raise TargetAppeared(
                    f"{self.flag} {self.target}: another result appeared there while this one was "
                    "computed; it is kept and this result is discarded (pass --force to replace, "
                    "or choose another folder)") from None
            if _exchange(self.path, self.target):
                self.committed = True
                shutil.rmtree(self.path, ignore_errors=True)  # the old folder, now under our name
                return self.target
            old = self.target.parent / f".{self.target.name}.tmp-{os.getpid()}-old{uuid.uuid4().hex[:8]}"
            os.rename(self.target, old)
            os.rename(self.path, self.target)
            shutil.rmtree(old, ignore_errors=True)
        self.committed = True
        return self.target

    def discard(self) -> None:
        """Remove the temporary folder (nothing happens to ``target``)."""
        if not self.committed:
            shutil.rmtree(self.path, ignore_errors=True)

    def __enter__(self) -> StagedFolder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None or not self.committed:
            self.discard()


def _csv(rows, header) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue().encode()


def timeseries_rows(rec: RunRecord):
    pct = certainty_percent(rec)
    for k in range(len(rec.certainty)):
        yield (k, repr(float(rec.certainty[k])), repr(float(pct[k])), int(rec.found[k]),
               int(rec.deceased[k]), f"{rec.decision_time[k]:.6f}", int(rec.conflict[k]))


def trajectory_rows(rec: RunRecord):
    steps, n, _ = rec.positions.shape
    for k in range(steps):
        for i in range(n):
            yield (k, i, int(rec.positions[k, i, 0]), int(rec.positions[k, i, 1]))


def victim_rows(rec: RunRecord):
    steps, n, _ = rec.victim_track.shape
    for k in range(steps):
        for v in range(n):
            yield (k, v, int(rec.victim_track[k, v, 0]), int(rec.victim_track[k, v, 1]),
                   repr(float(rec.health_track[k, v])))


def write_run(rec: RunRecord, out: str | Path, plots: bool = True) -> dict:
    """Write metrics.json, timeseries.csv, trajectories.csv, victims.csv, final_state.npz,
    scenario.json, plots.

    ``victims.csv`` (``step,victim,x,y,health``: the victims' true cells and health
    after each step) is part of the contract too; the case-study report counts
    visits from it.  ``scenario.json`` (the scenario as run, after command-line
    overrides) is part of it too: ``saropt render`` reads the robots' sensors from it.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    metrics = run_metrics(rec)
    atomic_write_bytes(out / "metrics.json", (json.dumps(metrics, indent=2) + "\n").encode())
    atomic_write_bytes(out / "timeseries.csv", _csv(timeseries_rows(rec), TIMESERIES_COLUMNS))
    atomic_write_bytes(out / "trajectories.csv", _csv(trajectory_rows(rec), ("step", "robot", "x", "y")))
    atomic_write_bytes(out / "victims.csv", _csv(victim_rows(rec), ("step", "victim", "x", "y", "health")))
    buf = io.BytesIO()
    np.savez_compressed(buf, certainty=1.0 - rec.final_z, obstacles=rec.layout.obstacles,
                        initial_certainty=1.0 - rec.layout.z0,
                        victim_positions=rec.victim_positions, victim_health=rec.final_health)
    atomic_write_bytes(out / "final_state.npz", buf.getvalue())
    scenario = rec.scenario.model_dump(by_alias=True, mode="json")
    atomic_write_bytes(out / "scenario.json", (json.dumps(scenario, indent=2) + "\n").encode())
    if plots:
        from saropt.plots import plot_certainty, plot_paths

        atomic_write_bytes(out / "certainty.png", plot_certainty(rec))
        atomic_write_bytes(out / "paths.png", plot_paths(rec))
    return metrics


# --- checking a stored run -------------------------------------------------------------------


def _csv_rows(path: Path, header: tuple[str, ...], ints: int) -> list[list[str]]:
    """The data rows of a CSV file written by :func:`write_run`; ValueError if it is malformed."""
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(rows[0]) != header:
        raise ValueError(f"{path.name}: wrong header")
    for k, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"{path.name}: line {k} has {len(row)} fields, not {len(header)}")
        for v in row[:ints]:
            int(v)
    return rows[1:]


def run_folder_problems(folder: str | Path, check_sums: bool = True) -> list[str]:
    """Why ``folder`` is not a complete, plausible run (empty list if it is).

    Checks the manifest, then the content: metrics.json with values in range
    (certainty percentages in [0, 100], counts that fit), and CSV files with one
    row per step (and robot or victim).
    """
    folder = Path(folder)
    problems = manifest_problems(folder, check_sums)
    if problems:
        return problems
    try:
        with open(folder / "metrics.json", encoding="utf-8") as fh:
            m = json.load(fh)
        steps, robots, total = m["steps"], m["robots"], m["victims_total"]
        ints = (steps, robots, total, m["victims_found"], m["victims_deceased"], m["conflict_steps"],
                m["supervisor_calls"], m["supervisor_failures"])
        if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in ints):
            return ["metrics.json: a count is not a non-negative integer"]
        pct = m["final_certainty_percent"]
        if not isinstance(pct, (int, float)) or not 0.0 <= pct <= 100.0 + 1e-9:
            return [f"metrics.json: final_certainty_percent {pct!r} is not in [0, 100]"]
        if m["victims_found"] > total or m["victims_deceased"] > total:
            return ["metrics.json: more victims found or deceased than there are"]
        if m["supervisor_failures"] > m["supervisor_calls"] or m["conflict_steps"] > steps:
            return ["metrics.json: more supervisor failures than calls, or conflicts than steps"]
        for lvl, k in m["rise_times"].items():
            if k is not None and (not isinstance(k, int) or not 0 <= k <= steps):
                return [f"metrics.json: rise time {lvl} % = {k!r} is not a step of the run"]
        if not isinstance(m["mean_decision_time_s"], (int, float)) or not m["mean_decision_time_s"] >= 0:
            return ["metrics.json: mean_decision_time_s is not a non-negative number"]
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        return [f"metrics.json is unreadable or incomplete ({exc.__class__.__name__}: {exc})"]
    expect = {"timeseries.csv": (TIMESERIES_COLUMNS, steps + 1, 1),
              "trajectories.csv": (("step", "robot", "x", "y"), (steps + 1) * robots, 4),
              "victims.csv": (("step", "victim", "x", "y", "health"), (steps + 1) * total, 4)}
    for name, (header, n, ints_) in expect.items():
        try:
            rows = _csv_rows(folder / name, header, ints_)
        except (OSError, ValueError) as exc:
            return [f"{name} is unreadable or malformed ({exc})"]
        if len(rows) != n:
            return [f"{name} has {len(rows)} rows, not {n} (steps {steps})"]
        if name == "timeseries.csv":
            for row in rows:
                if not 0.0 <= float(row[2]) <= 100.0 + 1e-9:
                    return [f"timeseries.csv: certainty_percent {row[2]} is not in [0, 100]"]
    try:
        with np.load(folder / "final_state.npz", allow_pickle=False) as data:
            cert = data["certainty"]
            if cert.ndim != 2 or not np.all((cert >= -1e-9) & (cert <= 1 + 1e-9)):
                return ["final_state.npz: certainty is not a map of values in [0, 1]"]
    except Exception as exc:  # noqa: BLE001 - any failure to read the archive is damage
        return [f"final_state.npz is unreadable ({exc.__class__.__name__})"]
    return []
