"""The ``saropt study`` and ``saropt report`` subcommands (registered by saropt.cli)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["cmd_report", "cmd_study", "register_report", "register_study"]


def cmd_study(args: argparse.Namespace) -> int:
    from saropt.cli import cut_line
    from saropt.studies.execute import WorkerDied
    from saropt.studies.runner import run_study
    from saropt.studies.spec import load_study

    study = load_study(args.file)
    out = Path(args.out) if args.out else Path("saropt-out") / study.name
    try:
        res = run_study(study, out, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler,
                        resume=args.resume, n_seeds=args.seeds, steps=args.steps,
                        progress=not args.quiet,
                        report=lambda line: print(f"saropt: {line}", file=sys.stderr))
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
        off = res.offline
        if off is not None and (off.computed or off.kept):
            what = "solved now" if off.computed else "already stored"
            print(f"offline: {off.problems} problems x {off.settings} settings ({what}, "
                  f"{off.elapsed_s:.1f} s); tables in {out}/offline/")
    if res.offline is not None and not (res.offline.computed or res.offline.kept):
        print(f"saropt: offline comparison not run: {res.offline.reason}", file=sys.stderr)
    for f in res.failures:
        print(cut_line(f"saropt: run {f.name} failed: {f.error}"), file=sys.stderr)
    if res.failures:
        print(f"saropt: details in {out}/failures.json; fix and run again with --resume",
              file=sys.stderr)
        return 1
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from saropt.studies.report import write_report

    path, status = write_report(args.dir, with_status=True)
    for name, why in status.damaged.items():
        print(f"saropt: report: run {name} is damaged and left out ({why})", file=sys.stderr)
    missing = [n for n in status.missing if n not in status.damaged]
    if not status.finished and missing and path.parent.joinpath("outcomes.csv").is_file():
        print(f"saropt: report: no run folders; the claims were judged again from the stored "
              f"tables of {path.parent}", file=sys.stderr)
    elif missing:
        failed = sum(n in status.failed for n in missing)
        print(f"saropt: report: {len(missing)} of {len(status.planned)} planned runs are not "
              f"finished ({failed} failed); listed at the top of {path}", file=sys.stderr)
    if not args.quiet:
        print(f"wrote {path}")
    return 0


MAX_JOBS = 1024
"""The most parallel runs ``--jobs`` accepts."""


def _bounded(high: int):
    def parse(text: str) -> int:
        t = text.strip()
        if not t.isdigit() or len(t) > 12:
            raise argparse.ArgumentTypeError(f"{text!r} is not a positive integer")
        v = int(t)
        if not 1 <= v <= high:
            raise argparse.ArgumentTypeError(f"{v} must be in 1..{high}")
        return v

    parse.__name__ = "integer"
    return parse


_positive = _bounded(100000)


def register_study(sub) -> None:
    """Add ``saropt study FILE ...`` to the subparsers ``sub``."""
    p = sub.add_parser("study", help="run every run of a study file (resumable, parallel)",
                       epilog="""examples:
  saropt study my_study.yaml --jobs 2
  saropt study my_study.yaml --steps 50 --seeds 2 --out runs/smoke
  saropt study my_study.yaml --resume      # finish an interrupted study
the paper's study files are in the source repository's studies/ folder""")
    p.add_argument("file", help="study YAML (its keys: docs/study-format.md)")
    p.add_argument("--jobs", type=_bounded(MAX_JOBS), default=1, help="runs in parallel")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local processes or dask.distributed")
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
    p = sub.add_parser("report", help="tables, figures and report.md from a study's stored results",
                       epilog="""examples:
  saropt report saropt-out/paper-random      # writes saropt-out/paper-random/report/""")
    p.add_argument("dir", help="the study output directory (holding results.csv)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=cmd_report)
