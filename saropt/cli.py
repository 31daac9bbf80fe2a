"""The ``saropt`` command line: solve, validate, schema, solvers, compare, study, report.

Exit codes: 0 success; 2 a problem of the user's input, files or environment (a bad
key or flag, a missing, unreadable, corrupt or wrong-type file, a full disk, a closed
pipe), with one line naming the key or path and the reason; 1 an internal error (a
bug), whose traceback is written to a log file named in the message; 130 (143)
interrupted by SIGINT (SIGTERM).
"""

from __future__ import annotations

import argparse
import datetime
import errno
import json
import math
import os
import signal
import sys
import traceback
from pathlib import Path

from saropt import __version__
from saropt.errors import InputError
from saropt.studies.cli import register_report, register_study
from saropt.world.names import COMPARE_SOLVERS, CONTROLLER_TARGETS, DEFAULT_SOLVER

__all__ = ["MAX_LINE", "OUTPUT_ROOT", "Terminated", "build_parser", "cut_line", "float_list_arg",
           "int_arg", "main"]

OUTPUT_ROOT = Path("saropt-out")
"""Where ``solve`` and ``study`` write without ``--out``: OUTPUT_ROOT/<name>."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C (temporary folders removed, workers stopped)."""


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Help with each option's default (where it has one) and an epilog kept as written."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default in (None, False, argparse.SUPPRESS) or "%(default)" in text:
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return f"{text} (default: %(default)s)"
        return text


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2), defaults in the help, the subcommand in errors."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        where = self.prog.removeprefix("saropt").strip()
        raise InputError(f"{where}: {message}" if where else message)


def int_arg(low: int, high: int | None = None):
    """An argparse type: an integer in [low, high] (decimal digits only)."""

    def parse(text: str) -> int:
        t = text.strip()
        if not (t.isdigit() or (t.startswith("-") and t[1:].isdigit())) or len(t) > 20:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer")
        v = int(t)
        if v < low or (high is not None and v > high):
            rng = f"at least {low}" if high is None else f"in {low}..{high}"
            raise argparse.ArgumentTypeError(f"{v} must be {rng}")
        return v

    parse.__name__ = "integer"
    return parse


def float_list_arg(low_exclusive: float, high: float):
    """An argparse type: comma-separated finite numbers in (low_exclusive, high]."""

    def parse(text: str) -> list[float]:
        items = [t.strip() for t in text.split(",") if t.strip()]
        if not items:
            raise argparse.ArgumentTypeError("give at least one value")
        out = []
        for t in items:
            try:
                v = float(t)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{t!r} is not a number of seconds") from None
            if not math.isfinite(v) or not low_exclusive < v <= high:
                raise argparse.ArgumentTypeError(
                    f"{t} must be a finite number of seconds in ({low_exclusive:g}, {high:g}]")
            out.append(v)
        return out

    parse.__name__ = "seconds"
    return parse


def _progress(total: int, quiet: bool, desc: str):
    if quiet or not sys.stderr.isatty():
        return None, (lambda: None)
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit="step", leave=False)
    return (lambda k: bar.update(1)), bar.close


def _load(path: str | None):
    from saropt.world.scenario import default_scenario, load_scenario

    return default_scenario() if path is None else load_scenario(path)


def default_output(name: str) -> Path:
    """OUTPUT_ROOT/name, refused (InputError) if it would leave OUTPUT_ROOT."""
    out = OUTPUT_ROOT / name
    if not out.resolve().is_relative_to(OUTPUT_ROOT.resolve()) or out.resolve() == OUTPUT_ROOT.resolve():
        raise InputError(f"name: {name!r} would write outside {OUTPUT_ROOT}/; give --out")
    return out


def cmd_solve(args) -> int:
    from saropt.api import solve_to_folder, with_overrides
    from saropt.checks import check_runnable, uses_solver

    source = args.scenario or "default scenario"
    scn = _load(args.scenario)
    scn = with_overrides(scn, source, controller=args.controller,
                         solver=args.solver, steps=args.steps, seed=args.seed)
    check_runnable(scn, source)
    out = Path(args.out) if args.out else default_output(scn.name)
    tick, close = _progress(scn.steps, args.quiet, f"{scn.controller}")
    try:
        res = solve_to_folder(scn, out, progress=tick, dump_problems=args.dump_problems,
                              plots=not args.no_plots, force=args.force, animate=args.animate)
    finally:
        close()
    if not args.quiet:
        from saropt.summary import run_summary_lines

        print("\n".join(run_summary_lines(res.metrics, uses_solver(scn.controller))))
        if res.dump is not None:
            n = res.problems_written
            why = "" if n else " (the supervisor was never called: no search conflict, or a " \
                "controller without one)"
            print(f"  wrote {n} supervisor problem{'s' if n != 1 else ''} to {res.dump}/{why}")
        print(f"  wrote {out}/" + (" (with animation.gif)" if args.animate else ""))
    return 0


RENDER_FLAGS = {"fps": "--fps", "fmt": "--format", "out": "--out"}
"""The flag of each parameter of :mod:`saropt.render` (its errors name the parameter)."""


def _fps(text: str) -> int:
    from saropt.render import check_fps

    try:
        fps = int(text)
    except ValueError:
        fps = text
    return check_fps(fps)


def cmd_render(args) -> int:
    from saropt.errors import ParameterError
    from saropt.render import resolve_output, write_animation
    from saropt.stored import load_run

    try:
        fps = _fps(args.fps)
        out, fmt = resolve_output(args.run_dir, args.out, args.format, args.force)
        run = load_run(args.run_dir)
        tick, close = _progress(run.steps + 1, args.quiet, "render")
        try:
            path = write_animation(run, out, fmt=fmt, fps=fps, progress=tick, force=args.force)
        finally:
            close()
    except ParameterError as exc:
        message = exc.named(RENDER_FLAGS.get(exc.parameter, exc.parameter))
        raise InputError(message.replace("pass force", "pass --force")) from None
    if not args.quiet:
        print(f"wrote {path}: {run.steps + 1} frames, {path.stat().st_size / 1e6:.1f} MB")
    return 0


def cmd_validate(args) -> int:
    from saropt.checks import runnable_problems, uses_solver
    from saropt.world.scenario import Scenario, read_yaml, scenario_problems

    data = read_yaml(args.scenario)
    problems = scenario_problems(data)
    if not problems:
        scn = Scenario.model_validate(data)
        problems = runnable_problems(scn)
    if problems:
        for key, reason in problems:
            where = f"{key}: " if key else ""
            print(cut_line(f"saropt: error: {args.scenario}: {where}{reason}"), file=sys.stderr)
        if len(problems) > 1:
            print(f"saropt: {args.scenario}: {len(problems)} problems", file=sys.stderr)
        return 2
    solver = f", solver {scn.solver}" if uses_solver(scn.controller) else ""
    print(f"{args.scenario}: valid ({scn.grid.width} x {scn.grid.height} grid, "
          f"{len(scn.robots)} robots, controller {scn.controller}{solver})")
    return 0


def cmd_schema(args) -> int:
    from saropt.scenario_schema import typed_scenario_schema

    print(json.dumps(typed_scenario_schema(), indent=2))
    return 0




def cmd_solvers(args) -> int:
    from saropt.solver_info import FLAGS_LEGEND, solver_infos

    print(FLAGS_LEGEND)
    print(f"{'name':8s} {'status':13s}  {'flags':4s}  description")
    for info in solver_infos():
        print(info.line())
    return 0


def _csv_list(text: str, flag: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise InputError(f"{flag}: give at least one value")
    return items


def cmd_compare(args) -> int:
    from saropt.compare import (
        check_compare_output,
        check_problem_files,
        check_solvers,
        compare_problems,
        compare_text,
        problem_files,
        write_compare,
    )
    from saropt.output import prepare_output_file
    from saropt.solvers.base import BUDGETS

    files = problem_files(*args.directory)
    solvers = _csv_list(args.solvers, "--solvers")
    budgets = _csv_list(args.budgets, "--budgets")
    bad = [b for b in budgets if b not in BUDGETS]
    if bad:
        raise InputError(f"--budgets: {bad[0]!r} is not one of {', '.join(BUDGETS)}")
    limits: list[float | None] = [None] if args.time_limit is None else list(args.time_limit)
    out = prepare_output_file(Path(args.out) if args.out else Path(args.directory[0]) / "compare.csv")
    check_solvers(solvers, budgets, limits)
    check_compare_output(out, args.directory, files, args.force)
    check_problem_files(files)
    tick, close = _progress(len(files) * len(solvers) * len(budgets) * len(limits), args.quiet,
                            "compare")
    try:
        rows = compare_problems(files, solvers, budgets, limits,
                                progress=(lambda: tick(1)) if tick else None)
    finally:
        close()
    summary, meas, png = write_compare(out, rows, replace=args.force)
    print(compare_text(len(files), out, summary, meas, png))
    return 0


_EXAMPLES = {
    "saropt": """examples:
  saropt solve                              # the paper's general case, cooperative controller
  saropt solve case.yaml --controller selfish --steps 100 --out runs/case
  saropt validate case.yaml                 # every problem of the file, one per line
  saropt study study.yaml --jobs 2 && saropt report saropt-out/<study name>""",
    "solve": """examples:
  saropt solve                                   # built-in general case -> saropt-out/general-case/
  saropt solve case.yaml --steps 50 --seed 3 --out runs/a
  saropt solve case.yaml --out runs/a --force    # replace runs/a whole
  saropt solve case.yaml --dump-problems probs/ && saropt compare probs/""",
    "validate": """examples:
  saropt validate case.yaml      # exit 0: valid; exit 2: every problem, one line each""",
    "schema": """examples:
  saropt schema > scenario.schema.json""",
    "solvers": """examples:
  saropt solvers""",
    "compare": """examples:
  saropt compare probs/                          # the default backends at the default budget
  saropt compare probs/ --solvers paths,milp,scip --budgets small,default,large
  saropt compare probs/ --out cmp.csv            # also cmp_summary.csv, cmp_measures.csv, cmp_profile.png""",
}


def _wrap(text: str) -> str:
    import textwrap

    return textwrap.fill(text, 79)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="saropt", description="Mission planning for search-and-rescue robots "
                "with imperfect sensors (de Koning & Jamshidnejad).", epilog=_EXAMPLES["saropt"])
    p.add_argument("--version", action="version", version=f"saropt {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")

    for register in (_add_solve, _add_render, _add_checks, _add_compare, *_EXTRA_COMMANDS):
        register(sub)
    for name in ("solve", "validate", "compare", "study", "report"):
        if name in sub.choices:
            sub.choices[name].add_argument(
                "--allow-plugin-imports", action="store_true",
                help="let 'module:Class' names in scenario and study files import their module "
                "(this runs code; default: only built-in, registered and entry-point names)")
    return p



def _add_solve(sub) -> None:
    s = sub.add_parser("solve", help="simulate a scenario and write its outputs",
                       description="Simulate a scenario and write its outputs (all or nothing).",
                       epilog=_EXAMPLES["solve"])
    s.add_argument("scenario", nargs="?", help="scenario YAML (default: the built-in general case)")
    s.add_argument("--controller", help=f"{' | '.join(CONTROLLER_TARGETS)}, a registered name or "
                   "'module:Class' (default: the scenario's)")
    s.add_argument("--solver", help="supervisor backend, see `saropt solvers` (default: the "
                   f"scenario's; {DEFAULT_SOLVER} for a scenario that names none)")
    s.add_argument("--steps", type=int_arg(0, 100000), help="number of simulation steps "
                   "(default: the scenario's)")
    s.add_argument("--seed", type=int_arg(0, 2**63 - 1), help="seed of every random draw "
                   "(default: the scenario's)")
    s.add_argument("--out", help="output directory (default: saropt-out/<scenario name>)")
    s.add_argument("--force", action="store_true",
                   help="replace an --out or --dump-problems folder that already holds files")
    s.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    s.add_argument("--dump-problems", metavar="DIR", help="write every supervisor problem to DIR")
    s.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    s.add_argument("--animate", action="store_true",
                   help="also write OUT/animation.gif (as `saropt render OUT`)")
    s.set_defaults(func=cmd_solve)


def _add_render(sub) -> None:
    r = sub.add_parser("render", help="animate a stored run (GIF or MP4)",
                       description=_wrap("Animate the run stored in RUN_DIR (an output directory "
                       "of `saropt solve`): one frame per step. Example: saropt render "
                       "saropt-out/general-case --fps 20"))
    r.add_argument("run_dir", metavar="RUN_DIR", help="output directory of `saropt solve`")
    r.add_argument("--format", choices=("gif", "mp4"),
                   help="gif (default) or mp4 (needs the video extra: imageio-ffmpeg); "
                   "default: the suffix of --out, else gif")
    r.add_argument("--fps", default="10", metavar="N", help="frames per second, 1..50")
    r.add_argument("--out", metavar="FILE",
                   help="output file (default: RUN_DIR/animation.gif or .mp4)")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    r.add_argument("--force", action="store_true", help="replace an existing output file")
    r.set_defaults(func=cmd_render)


def _add_checks(sub) -> None:
    """validate, schema and solvers."""
    v = sub.add_parser("validate", help="check a scenario file", epilog=_EXAMPLES["validate"],
                       description="Check a scenario file as `saropt solve` would, without "
                       "simulating: every problem is printed, one line each (exit 2).")
    v.add_argument("scenario", help="scenario YAML")
    v.set_defaults(func=cmd_validate)

    sc = sub.add_parser("schema", help="print the scenario JSON Schema", epilog=_EXAMPLES["schema"],
                        description=_wrap("Print the JSON Schema of a scenario file (every key, "
                        "its type, default and meaning) to stdout; editors validate YAML with it."))
    sc.set_defaults(func=cmd_schema)

    sv = sub.add_parser("solvers", help="list the supervisor backends and their availability",
                        epilog=_EXAMPLES["solvers"],
                        description=_wrap("List every supervisor backend (built-in, registered, "
                        "or published by an installed package), whether its library is installed, "
                        "what it proves, and what it is."))
    sv.set_defaults(func=cmd_solvers)


def _add_compare(sub) -> None:
    cp = sub.add_parser("compare", help="solve dumped supervisor problems with several backends",
                        epilog=_EXAMPLES["compare"])
    cp.add_argument("directory", nargs="+",
                    help="--dump-problems directories or study folders (searched recursively)")
    cp.add_argument("--solvers", default=",".join(COMPARE_SOLVERS),
                    help="comma-separated backends (any of `saropt solvers`)")
    cp.add_argument("--budgets", default="default",
                    help="work-budget presets, comma-separated: small,default,large")
    cp.add_argument("--time-limit", default=None, type=float_list_arg(0.0, 3600.0),
                    help="opt-in wall-clock limits in seconds per solve, comma-separated "
                         "(default: none, so results repeat exactly)")
    cp.add_argument("--out", help="CSV table (default: compare.csv in the first DIRECTORY)")
    cp.add_argument("--quiet", action="store_true", help="no progress bar")
    cp.add_argument("--force", action="store_true", help="replace existing --out tables")
    cp.set_defaults(func=cmd_compare)


_EXTRA_COMMANDS: list = [register_study, register_report]


def _crash_log(exc: BaseException) -> str | None:
    """Write the traceback of ``exc`` to a new log file; its path (None if it cannot be written)."""
    import tempfile

    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    path = Path(tempfile.gettempdir()) / f"saropt-crash-{stamp}-{os.getpid()}.log"
    try:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(f"saropt {__version__}, python {sys.version.split()[0]}\n")
            fh.write(f"argv: {sys.argv!r}\n\n")
            fh.write("".join(traceback.format_exception(exc)))
    except OSError:
        return None
    return str(path)


def _os_error_line(exc: OSError) -> str:
    name = errno.errorcode.get(exc.errno or 0, "")
    reason = exc.strerror or exc.__class__.__name__
    if exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", -1)):
        reason = "no space left on the device (disk full or quota reached)"
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{reason}" + (f" ({name})" if name and name not in reason else "")


MAX_LINE = 300
"""The longest error line printed: longer ones (a huge value quoted back) are cut."""


def cut_line(text: str, limit: int = MAX_LINE) -> str:
    """``text`` as one line (whitespace runs collapsed) of at most ``limit`` characters: a
    longer one keeps its start (where and what) and its end (the advice), and loses the
    middle, where a long value quoted back sits."""
    line = " ".join(str(text).split())
    if len(line) <= limit:
        return line
    head = limit // 2
    return line[:head] + " ... " + line[len(line) - (limit - head - 5):]


class _ClosedStream:
    """Stands for a standard stream the process was started without (``>&-``): writing
    to it is an OSError (EBADF), reported as an environment problem (exit 2)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def write(self, text: str) -> int:
        if not text:
            return 0
        raise OSError(errno.EBADF, f"{self.name} is closed (started with {self.name} shut)")

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


def _error(text: str) -> None:
    try:
        print(cut_line(f"saropt: {text}"), file=sys.stderr)
    except (OSError, ValueError, AttributeError):
        pass


def _internal_error(exc: BaseException) -> int:
    """Report a bug (exit 1): one line naming the log file that holds the traceback."""
    if os.environ.get("SAROPT_DEBUG"):
        raise exc
    log = _crash_log(exc)
    where = f"; the traceback is in {log}" if log else ""
    _error(f"internal error: {exc.__class__.__name__}: {cut_line(exc, 160)}{where} "
           "(a bug: please report it)")
    return 1


def _on_sigterm(signum, frame):
    raise Terminated()


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's last flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    old_term = None
    try:
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread
        pass
    if sys.stdout is None:
        sys.stdout = _ClosedStream("stdout")
    if sys.stderr is None:
        sys.stderr = _ClosedStream("stderr")
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "command", None):
            parser.print_help()
            return 2
        if getattr(args, "quiet", False):  # e.g. an unusable MPLCONFIGDIR: matplotlib copes, quietly
            import logging

            logging.getLogger("matplotlib").setLevel(logging.ERROR)
        if getattr(args, "allow_plugin_imports", False):
            from saropt.registry import allow_plugin_imports

            with allow_plugin_imports():
                code = int(args.func(args) or 0)
        else:
            code = int(args.func(args) or 0)
        sys.stdout.flush()
        return code
    except InputError as exc:
        _error(f"error: {exc}")
        return 2
    except BrokenPipeError:
        _silence_stdout()
        _error("error: stdout: broken pipe (the reading end was closed)")
        return 2
    except Terminated:
        _error("terminated")
        return 143
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except UnicodeEncodeError as exc:
        _silence_stdout()
        _error(f"error: the output's encoding ({exc.encoding}) cannot write a character of it "
               f"({exc.object[exc.start:exc.end]!a}); set PYTHONIOENCODING=utf-8")
        return 2
    except OSError as exc:
        if exc.errno in (errno.EBADF, errno.ENOSPC, errno.EIO) and exc.filename is None:
            _silence_stdout()
        _error(f"error: {_os_error_line(exc)}")
        return 2
    except MemoryError:
        _error("error: out of memory")
        return 2
    except RecursionError:
        _error("error: the input is nested too deeply")
        return 2
    except ValueError as exc:
        if "integer string conversion" not in str(exc):  # not a number too long to read: a bug
            return _internal_error(exc)
        _error(f"error: an input holds an integer of more than {sys.get_int_max_str_digits()} "
               "digits; no value saropt reads is that long")
        return 2
    except Exception as exc:
        return _internal_error(exc)
    finally:
        if old_term is not None:
            try:
                signal.signal(signal.SIGTERM, old_term)
            except ValueError:
                pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
