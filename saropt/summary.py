"""The text summary of one run that ``saropt solve`` prints (from its metrics.json content)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["run_summary_lines", "supervisor_lines"]


def _ms(seconds: float | None) -> str:
    return "-" if seconds is None else f"{1000.0 * seconds:.1f} ms"


def supervisor_lines(m: Mapping[str, Any]) -> list[str]:
    """The supervisor's calls, and what they proved and bought (``m``: a run's metrics)."""
    calls = m["supervisor_calls"]
    head = f"conflict steps {m['conflict_steps']}; supervisor calls {calls} " \
           f"(failures {m['supervisor_failures']})"
    if not calls:
        return [head + (": no search conflict, the local paths ran unchanged"
                        if not m["conflict_steps"] else "")]
    opt = m.get("supervisor_optimal")
    share = m.get("supervisor_share_optimal")
    gain = m.get("supervisor_mean_gain")
    rel = m.get("supervisor_mean_relative_gain")
    parts = []
    if opt is not None and share is not None:
        parts.append(f"proven optimal {opt}/{calls} ({100.0 * share:.0f} %)")
    if gain is not None:
        warm = "the local paths" if m.get("controller") == "cooperative" else "the warm start"
        pct = "" if rel is None else f" ({100.0 * rel:+.1f} %)"
        parts.append(f"mean gain in J over {warm} {gain:+.3f}{pct}")
    return [head] + (["supervisor: " + ", ".join(parts)] if parts else [])


def run_summary_lines(m: Mapping[str, Any], uses_solver: bool = True) -> list[str]:
    """The summary of a run, line by line: certainty, victims, supervisor, decision time.

    ``m`` is the content of metrics.json; ``uses_solver`` says whether the run's
    controller calls a supervisor (then its backend is named and its calls summarised).
    """
    rt = ", ".join(f"{k}%: {v if v is not None else '-'}" for k, v in m["rise_times"].items())
    ctrl = f"{m['controller']} ({m['solver']})" if uses_solver else m["controller"]
    lines = [
        f"{m['scenario']}: {ctrl}, seed {m['seed']}, {m['steps']} steps",
        f"  final certainty {m['final_certainty_percent']:.1f} %   rise times {rt}",
        f"  victims found {m['victims_found']}/{m['victims_total']} (alive "
        f"{m['victims_found_alive']}, dead {m['victims_found_dead']}), deceased before found "
        f"{m['victims_deceased_before_found']}, deceased at the end {m['victims_deceased']}",
    ]
    if uses_solver:
        lines += ["  " + line for line in supervisor_lines(m)]
    else:
        lines.append(f"  conflict steps {m['conflict_steps']} (this controller has no supervisor)")
    lines.append(f"  mean decision time {_ms(m['mean_decision_time_s'])}/step wall clock, "
                 f"{_ms(m.get('mean_decision_cpu_s'))}/step CPU")
    return lines
