"""Errors saropt reports to the user as one line (exit code 2 on the command line)."""

from __future__ import annotations

__all__ = ["InputError", "format_validation_error"]


class InputError(ValueError):
    """Invalid user input: a scenario, a study file, a name or a path. The message is one line."""


def format_validation_error(exc, source: str = "") -> str:
    """One readable line for a pydantic ValidationError: the first offending key and the reason."""
    errors = exc.errors()
    first = errors[0]
    loc = ".".join(str(p) for p in first.get("loc", ()) if p != "__root__")
    msg = first.get("msg", "invalid value")
    msg = msg.removeprefix("Value error, ")
    prefix = f"{source}: " if source else ""
    where = f"{loc}: " if loc else ""
    more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
    return f"{prefix}{where}{msg}{more}"
