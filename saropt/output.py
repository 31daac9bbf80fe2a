"""Writing a run to disk: the output contract of ``saropt solve`` (README, "Outputs").

Every file is written to a temporary name in the output directory and moved into
place with ``os.replace``, so a file is either the old one or the complete new
one, never half-written.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from saropt.metrics import certainty_percent, run_metrics
from saropt.simulation import RunRecord

__all__ = ["TIMESERIES_COLUMNS", "atomic_write_bytes", "write_run"]

TIMESERIES_COLUMNS = ("step", "total_certainty", "certainty_percent", "victims_found",
                      "victims_deceased", "decision_time_s", "conflict")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
    """Write metrics.json, timeseries.csv, trajectories.csv, victims.csv, final_state.npz, plots.

    ``victims.csv`` (``step,victim,x,y,health``: the victims' true cells and health
    after each step) is part of the contract too; the case-study report counts
    visits from it.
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
    if plots:
        from saropt.plots import plot_certainty, plot_paths

        atomic_write_bytes(out / "certainty.png", plot_certainty(rec))
        atomic_write_bytes(out / "paths.png", plot_paths(rec))
    return metrics
