"""The library entry points the command line and the study runner share."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from saropt.errors import InputError
from saropt.output import StagedFolder, check_folder_path, prepare_output, write_manifest, write_run
from saropt.scenario import Scenario, parse_scenario
from saropt.simulation import RunRecord, simulate

__all__ = ["SolveOutcome", "check_output_dir", "run_scenario", "solve_to_folder", "with_overrides"]


def with_overrides(scn: Scenario, source: str = "scenario", **overrides) -> Scenario:
    """``scn`` with top-level keys replaced (None values ignored), validated again."""
    data = scn.model_dump(by_alias=True, mode="json")
    data.update({k: v for k, v in overrides.items() if v is not None})
    return parse_scenario(data, source)


def check_output_dir(out: str | Path, flag: str = "--out") -> Path:
    """``out`` as a directory that can be written; InputError (naming ``flag``) if it is a file,
    lies under a file, or is not writable.  An existing folder with files is accepted."""
    return check_folder_path(out, flag)


@dataclass
class SolveOutcome:
    """What :func:`solve_to_folder` did: the run, its metrics, where it wrote, how many problems."""

    record: RunRecord
    metrics: dict
    out: Path | None
    dump: Path | None
    problems_written: int


def _inside(path: Path, folder: Path) -> Path | None:
    """``path`` relative to ``folder`` if it lies inside it, else None."""
    try:
        return path.resolve().relative_to(folder.resolve())
    except ValueError:
        return None


def solve_to_folder(scn: Scenario, out: str | Path | None = None, progress=None,
                    dump_problems: str | Path | None = None, plots: bool = True,
                    force: bool = False, staged: bool = True) -> SolveOutcome:
    """Simulate ``scn``; write the output contract to ``out`` and every supervisor problem to
    ``dump_problems`` (both optional), each folder all or nothing.

    The paths are checked before the simulation starts (InputError naming ``--out`` or
    ``--dump-problems``); a folder that already holds files is refused unless ``force``,
    which replaces it whole.  With ``staged`` (the default) each folder is written into a
    temporary sibling, completed by its manifest and renamed into place
    (:class:`~saropt.output.StagedFolder`); ``staged=False`` writes straight into ``out``
    (a caller that stages the folder itself, as the study runner does) and writes no
    manifest.  A dump folder inside ``out`` is written as part of ``out``.
    """
    out_p = None if out is None else Path(out)
    dump_p = None if dump_problems is None else Path(dump_problems)
    nested = None
    if out_p is not None and dump_p is not None:
        nested = _inside(dump_p, out_p)
        if nested == Path("."):
            raise InputError(f"--dump-problems {dump_p}: is the --out folder; choose a sub-folder "
                             "or another folder")
        if nested is None and _inside(out_p, dump_p) is not None:
            raise InputError(f"--out {out_p}: lies inside --dump-problems {dump_p}")
    if staged:
        if out_p is not None:
            prepare_output(out_p, force, "--out")
        if dump_p is not None and nested is None:
            prepare_output(dump_p, force, "--dump-problems")
    stages: list[StagedFolder] = []
    try:
        out_dir = dump_dir = None
        if out_p is not None:
            if staged:
                stages.append(StagedFolder(out_p))
                out_dir = stages[-1].path
            else:
                out_dir = check_output_dir(out_p)
                out_dir.mkdir(parents=True, exist_ok=True)
        if dump_p is not None:
            if nested is not None:
                dump_dir = out_dir / nested
            elif staged:
                stages.insert(0, StagedFolder(dump_p))
                dump_dir = stages[0].path
            else:
                dump_dir = check_output_dir(dump_p, "--dump-problems")
            dump_dir.mkdir(parents=True, exist_ok=True)
        sink = None
        counter = {"n": 0}
        if dump_dir is not None:
            def sink(problem, warm) -> None:
                problem.save(dump_dir / f"problem_{problem.step:05d}_{counter['n']:03d}.npz",
                             warm_start=warm)
                counter["n"] += 1

        rec = simulate(scn, progress=progress, problem_sink=sink)
        if out_dir is not None:
            metrics = write_run(rec, out_dir, plots=plots)
        else:
            from saropt.metrics import run_metrics

            metrics = run_metrics(rec)
        if not staged and dump_dir is not None and nested is None:
            write_manifest(dump_dir)
        for stage in stages:  # the dump first: a complete --out implies its problems are there
            stage.commit()
    finally:
        for stage in stages:
            stage.discard()
    return SolveOutcome(record=rec, metrics=metrics, out=out_p, dump=dump_p,
                        problems_written=counter["n"])


def run_scenario(scn: Scenario, out: str | Path | None = None, progress=None,
                 dump_problems: str | Path | None = None, plots: bool = True,
                 force: bool = True) -> tuple[RunRecord, dict]:
    """Simulate ``scn``; write the output contract to ``out`` if given. Returns (record, metrics).

    The library form of :func:`solve_to_folder`: ``out`` (and ``dump_problems``) are
    written all or nothing and replace an existing folder (``force``, the default here).
    """
    res = solve_to_folder(scn, out, progress=progress, dump_problems=dump_problems, plots=plots,
                          force=force)
    return res.record, res.metrics
