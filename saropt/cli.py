"""The ``saropt`` command line: solve, validate, schema, solvers, compare, study, report.

Exit codes: 0 success; 2 invalid input (one line naming the field and the reason);
1 an internal error.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from saropt.errors import InputError
from saropt.studies.cli import register_report, register_study

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2)."""

    def error(self, message: str):
        raise InputError(f"{self.prog}: {message}")


def _progress(total: int, quiet: bool, desc: str):
    if quiet or not sys.stderr.isatty():
        return None, (lambda: None)
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit="step", leave=False)
    return (lambda k: bar.update(1)), bar.close


def _load(path: str | None):
    from saropt.world.scenario import default_scenario, load_scenario

    return default_scenario() if path is None else load_scenario(path)


def cmd_solve(args) -> int:
    from saropt.api import run_scenario, with_overrides

    scn = _load(args.scenario)
    scn = with_overrides(scn, args.scenario or "default scenario", controller=args.controller,
                         solver=args.solver, steps=args.steps, seed=args.seed)
    out = Path(args.out) if args.out else Path("saropt-out") / scn.name
    tick, close = _progress(scn.steps, args.quiet, f"{scn.controller}")
    try:
        _, m = run_scenario(scn, out, progress=tick, dump_problems=args.dump_problems,
                            plots=not args.no_plots)
    finally:
        close()
    if not args.quiet:
        rt = ", ".join(f"{k}%: {v if v is not None else '-'}" for k, v in m["rise_times"].items())
        print(f"{scn.name}: {scn.controller} ({scn.solver}), seed {scn.seed}, {scn.steps} steps")
        print(f"  final certainty {m['final_certainty_percent']:.1f} %   rise times {rt}")
        print(f"  victims found {m['victims_found']}/{m['victims_total']}, deceased "
              f"{m['victims_deceased']}; conflict steps {m['conflict_steps']}; supervisor calls "
              f"{m['supervisor_calls']} (failures {m['supervisor_failures']})")
        print(f"  mean decision time {1000 * m['mean_decision_time_s']:.1f} ms/step")
        print(f"  wrote {out}/")
    return 0


def cmd_validate(args) -> int:
    from saropt.world.layout import build_layout
    from saropt.world.scenario import load_scenario
    from saropt.simulation import seed_streams

    from saropt.registry import check_names

    scn = load_scenario(args.scenario)
    check_names(scn)
    build_layout(scn, seed_streams(scn.seed)["layout"])  # random placement can fail too
    print(f"{args.scenario}: valid ({scn.grid.width} x {scn.grid.height} grid, "
          f"{len(scn.robots)} robots, controller {scn.controller}, solver {scn.solver})")
    return 0


def cmd_schema(args) -> int:
    from saropt.world.scenario import Scenario

    print(json.dumps(Scenario.model_json_schema(by_alias=True), indent=2))
    return 0


def cmd_solvers(args) -> int:
    from saropt.registry import SOLVERS, RegistryError

    for name in SOLVERS.names():
        try:
            cls = SOLVERS.get_class(name)
        except RegistryError as exc:
            print(f"{name:8s} missing    (cannot import: {exc})")
            continue
        ok = cls.is_available()
        flags = [f for f, on in (("bound", cls.gives_bound), ("exact", cls.exact),
                                 ("anytime", cls.anytime), ("chance", cls.supports_chance)) if on]
        print(f"{name:8s} {'available' if ok else 'missing  '}  {', '.join(flags):28s} {cls.description}")
    return 0


def _csv_list(text: str, flag: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise InputError(f"{flag}: give at least one value")
    return items


def cmd_compare(args) -> int:
    from saropt.compare import (
        COMPARE_COLUMNS,
        SUMMARY_COLUMNS,
        compare_problems,
        problem_files,
        summarise,
        write_csv,
    )
    from saropt.solvers.base import BUDGETS

    files = problem_files(*args.directory)
    solvers = _csv_list(args.solvers, "--solvers")
    budgets = _csv_list(args.budgets, "--budgets")
    bad = [b for b in budgets if b not in BUDGETS]
    if bad:
        raise InputError(f"--budgets: {bad[0]!r} is not one of {', '.join(BUDGETS)}")
    limits: list[float | None] = [None]
    if args.time_limit is not None:
        try:
            limits = [float(t) for t in _csv_list(args.time_limit, "--time-limit")]
        except ValueError:
            raise InputError(f"--time-limit: {args.time_limit!r} is not a list of seconds") from None
        if any(not t > 0 for t in limits):
            raise InputError("--time-limit: every limit must be positive")
    out = Path(args.out) if args.out else Path(args.directory[0]) / "compare.csv"
    tick, close = _progress(len(files) * len(solvers) * len(budgets) * len(limits), args.quiet,
                            "compare")
    try:
        rows = compare_problems(files, solvers, budgets, limits,
                                progress=(lambda: tick(1)) if tick else None)
    finally:
        close()
    write_csv(out, rows, COMPARE_COLUMNS)
    summary = summarise(rows)
    write_csv(out.with_name(out.stem + "_summary.csv"), summary, SUMMARY_COLUMNS)
    print(f"{len(files)} problems; table: {out}")
    print(f"{'solver':8s} {'budget':8s} {'limit':>6s} {'solved':>7s} {'median t':>9s} "
          f"{'work':>9s} {'mean gap':>9s} {'max gap':>8s} {'J/best J':>9s}  statuses")
    for s in summary:
        f = lambda v, fmt: "-" if v is None else format(v, fmt)
        print(f"{s['solver']:8s} {s['budget']:8s} {f(s['time_limit_s'], '6.2f'):>6s} "
              f"{s['solved']:3d}/{s['problems']:<3d} {f(s['median_time_s'], '9.3f')} "
              f"{f(s['median_work'], '9.0f')} {f(s['mean_gap_to_best_bound'], '9.2%')} "
              f"{f(s['max_gap_to_best_bound'], '8.2%')} {f(s['mean_fraction_of_best_J'], '9.4f')}"
              f"  {s['statuses']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="saropt", description="Mission planning for search-and-rescue robots "
                "with imperfect sensors (de Koning & Jamshidnejad).")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    s = sub.add_parser("solve", help="simulate a scenario and write its outputs")
    s.add_argument("scenario", nargs="?", help="scenario YAML (default: the built-in general case)")
    s.add_argument("--controller", help="cooperative | selfish | pure_mpc | acs | exhaustive")
    s.add_argument("--solver", help="supervisor backend (see `saropt solvers`)")
    s.add_argument("--steps", type=int, help="number of simulation steps")
    s.add_argument("--seed", type=int, help="seed of every random draw")
    s.add_argument("--out", help="output directory (default: saropt-out/<scenario name>)")
    s.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    s.add_argument("--dump-problems", metavar="DIR", help="write every supervisor problem to DIR")
    s.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    s.set_defaults(func=cmd_solve)

    v = sub.add_parser("validate", help="check a scenario file")
    v.add_argument("scenario")
    v.set_defaults(func=cmd_validate)

    sc = sub.add_parser("schema", help="print the scenario JSON Schema")
    sc.set_defaults(func=cmd_schema)

    sv = sub.add_parser("solvers", help="list the supervisor backends and their availability")
    sv.set_defaults(func=cmd_solvers)

    cp = sub.add_parser("compare", help="solve dumped supervisor problems with several backends")
    cp.add_argument("directory", nargs="+",
                    help="--dump-problems directories or study folders (searched recursively)")
    cp.add_argument("--solvers", default="hybrid,milp,scip,relax,nlp,pattern,search",
                    help="comma-separated backends")
    cp.add_argument("--budgets", default="default",
                    help="work-budget presets, comma-separated: small,default,large")
    cp.add_argument("--time-limit", default=None,
                    help="opt-in wall-clock limits in seconds per solve, comma-separated "
                         "(default: none, so results repeat exactly)")
    cp.add_argument("--out", help="CSV table (default: compare.csv in the first DIRECTORY)")
    cp.add_argument("--quiet", action="store_true")
    cp.set_defaults(func=cmd_compare)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return p


_EXTRA_COMMANDS: list = [register_study, register_report]


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "command", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"saropt: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("saropt: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if os.environ.get("SAROPT_DEBUG"):
            raise
        print(f"saropt: internal error: {exc.__class__.__name__}: {exc} "
              "(set SAROPT_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
