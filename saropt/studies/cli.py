"""The ``saropt study`` and ``saropt report`` subcommands (registered by saropt.cli)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["cmd_report", "cmd_study", "register_report", "register_study"]


def cmd_study(args: argparse.Namespace) -> int:
    from saropt.studies.executors import WorkerDied
    from saropt.studies.runner import run_study
    from saropt.studies.spec import load_study

    study = load_study(args.file)
    out = Path(args.out) if args.out else Path("saropt-out") / study.name
    try:
        res = run_study(study, out, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler,
                        resume=args.resume, n_seeds=args.seeds, steps=args.steps,
                        progress=not args.quiet)
    except WorkerDied as exc:
        print(f"saropt: {exc}; the finished runs are kept in {out}/, run again with --resume",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"saropt: the finished runs are kept in {out}/; run again with --resume to finish",
              file=sys.stderr)
        raise
    if not args.quiet:
        print(f"{study.name}: {res.planned} runs ({res.already_done} already stored, {res.ran} run now, "
              f"{len(res.failures)} failed) in {res.elapsed_s:.1f} s; results in {out}/results.csv")
    for f in res.failures:
        print(f"saropt: run {f.name} failed: {f.error}", file=sys.stderr)
    if res.failures:
        print(f"saropt: details in {out}/failures.json; fix and run again with --resume",
              file=sys.stderr)
        return 1
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from saropt.studies.report import write_report

    path = write_report(args.dir)
    if not args.quiet:
        print(f"wrote {path}")
    return 0


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{v} must be at least 1")
    return v


def register_study(sub) -> None:
    """Add ``saropt study FILE ...`` to the subparsers ``sub``."""
    p = sub.add_parser("study", help="run every run of a study file (resumable, parallel)")
    p.add_argument("file", help="study YAML (see studies/)")
    p.add_argument("--jobs", type=_positive, default=1, help="runs in parallel (default 1)")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local processes (default) or dask.distributed")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="dask scheduler address (default: a LocalCluster of --jobs workers)")
    p.add_argument("--out", help="output directory (default: saropt-out/<study name>)")
    p.add_argument("--resume", action="store_true", help="run only what is missing in --out")
    p.add_argument("--seeds", type=_positive, metavar="N", help="keep the first N seeds")
    p.add_argument("--steps", type=_positive, metavar="N", help="N steps per run")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.set_defaults(func=cmd_study)


def register_report(sub) -> None:
    """Add ``saropt report DIR`` to the subparsers ``sub``."""
    p = sub.add_parser("report", help="tables, figures and report.md from a study's stored results")
    p.add_argument("dir", help="the study output directory (holding results.csv)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=cmd_report)
