"""The errors a caller of saropt can meet, and the one-line messages of invalid input.

- :class:`InputError` (a :class:`ValueError`): bad input, named by its key, flag or
  path; the command line prints it as one line and exits 2.
- :class:`SolverError` (a :class:`RuntimeError`): a failure a solver backend declares;
  the supervisor keeps the local paths and counts the call as failed.
- :class:`InternalError` (a :class:`RuntimeError`): saropt (or a plug-in) broke one of
  its own invariants, a bug; nothing catches it (exit 1 on the command line, with a
  log of the traceback).

Besides these, a wrong argument type is a :class:`TypeError` and a file-system
failure an :class:`OSError` naming the path, as Python's own functions do.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence

__all__ = ["InputError", "InternalError", "MissingPackage", "ParameterError", "Problem",
           "SolverError", "format_validation_error",
           "validation_problems"]

Problem = tuple[str, str]
"""One problem of an input: the dotted key (or flag, or path) and the reason."""


class InputError(ValueError):
    """Invalid user input: a scenario, a study file, a name, a path, an argument value or a call
    out of order (a step after the episode's end). The message is one line.

    ``problems`` holds every problem found, as ``(key, reason)`` pairs (``saropt
    validate`` prints them one per line); the message names the first one and how
    many more there are.
    """

    def __init__(self, message: str, problems: list[Problem] | None = None) -> None:
        super().__init__(message)
        self.problems: list[Problem] = list(problems or [])


class ParameterError(InputError):
    """A bad value of the library parameter ``parameter``: ``"<parameter> [<value>]: <reason>"``.

    A front end that calls the parameter something else (the command line: a flag) says
    so with :meth:`named`.
    """

    def __init__(self, parameter: str, reason: str, value: object = None) -> None:
        self.parameter, self.reason, self.value = parameter, reason, value
        super().__init__(self.named(parameter), [(parameter, reason)])

    def named(self, name: str) -> str:
        """The message with the parameter called ``name``."""
        value = "" if self.value is None else f" {self.value}"
        return f"{name}{value}: {self.reason}"


class MissingPackage(InputError):
    """An optional library that a feature needs is not installed; the message names the
    feature, the import names and the install line (:func:`saropt.extras.install_line`:
    ``pip install "saropt[scip]"`` for an extra's library)."""

    def __init__(self, feature: str, modules: str | Sequence[str]) -> None:
        from saropt.extras import install_line

        self.modules = (modules,) if isinstance(modules, str) else tuple(modules)
        self.package = ", ".join(self.modules)
        super().__init__(f"{feature} needs {self.package} (not installed): "
                         f"{install_line(self.modules)}")


class SolverError(RuntimeError):
    """A failure a backend declares: the local paths stay in force and the call counts as failed."""


class InternalError(RuntimeError):
    """A broken invariant of saropt or of a plug-in: a bug, which propagates."""


class CrossCheckError(ValueError):
    """Problems found by a check that needs the whole input (raised inside pydantic validators)."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__("; ".join(f"{k}: {m}" for k, m in problems))
        self.problems = list(problems)


def _loc_text(loc) -> str:
    return ".".join(str(p) for p in loc if p != "__root__")


def _union_member(part) -> bool:
    """pydantic appends the tried member type to the location of a union error (``float``, ``int``...)."""
    return isinstance(part, str) and (part in {"float", "int", "bool", "str", "none", "list", "dict"}
                                      or part.startswith(("function-", "tuple[", "list[", "dict[",
                                                          "constrained-", "lax-", "json-or-python")))


def _schema_node(schema: dict, node: dict) -> dict:
    """``node`` with ``$ref`` and single-member ``anyOf``/``allOf`` resolved against ``schema``."""
    seen = 0
    while seen < 20:
        seen += 1
        if "$ref" in node:
            node = schema.get("$defs", {}).get(node["$ref"].rsplit("/", 1)[-1], {})
            continue
        for key in ("anyOf", "allOf", "oneOf"):
            if key in node:
                members = [m for m in node[key] if m.get("type") != "null"]
                if members:
                    node = members[0]
                    break
        else:
            return node
    return node


def known_keys(schema: dict, loc) -> list[str]:
    """The keys the JSON ``schema`` allows in the mapping at ``loc`` (empty if it is not a mapping)."""
    node = _schema_node(schema, schema)
    for part in loc:
        if isinstance(part, int):
            node = _schema_node(schema, node.get("items", {}) if "items" in node else
                                (node.get("prefixItems") or [{}])[min(part, len(node.get("prefixItems") or [{}]) - 1)])
        else:
            props = node.get("properties", {})
            if part in props:
                node = _schema_node(schema, props[part])
            elif isinstance(node.get("additionalProperties"), dict):
                node = _schema_node(schema, node["additionalProperties"])
            else:
                return []
    return list(node.get("properties", {}))


def validation_problems(exc, schema: dict | None = None) -> list[Problem]:
    """Every problem of a pydantic ValidationError as ``(key, reason)``, in the order found.

    Errors of one union value are merged into one; cross-checks raised as
    :class:`CrossCheckError` are expanded to their own keys; an unknown key gets
    "did you mean ..." with the closest allowed key of its mapping (``schema`` is the
    model's JSON Schema, by alias).
    """
    problems: list[Problem] = []
    seen_union: set[tuple] = set()
    for err in exc.errors():
        loc = tuple(err.get("loc", ()))
        ctx_err = (err.get("ctx") or {}).get("error")
        if isinstance(ctx_err, CrossCheckError):
            prefix = _loc_text(loc)
            for k, m in ctx_err.problems:
                problems.append((f"{prefix}.{k}" if prefix else k, m))
            continue
        base = loc
        while base and _union_member(base[-1]):
            base = base[:-1]
        if base != loc:  # one member of a union failed: one line for the value
            if base in seen_union:
                continue
            seen_union.add(base)
            problems.append((_loc_text(base), f"invalid value {err.get('input')!r} "
                             "(give a finite number, a boolean or a text)"))
            continue
        msg = err.get("msg", "invalid value").removeprefix("Value error, ")
        given = err.get("input")
        if isinstance(given, bool) and err.get("type") in {"float_type", "int_type", "string_type"}:
            msg = f"{msg}, not the boolean {str(given).lower()}"
        elif err.get("type") in {"float_type", "int_type", "int_from_float", "string_type",
                                 "bool_type"} and isinstance(given, (str, int, float)):
            text = repr(given)
            msg = f"{msg}, not {text if len(text) <= 40 else text[:37] + '...'}"
        if err.get("type") == "extra_forbidden":
            msg = "unknown key"
            if schema is not None and loc:
                options = [k for k in known_keys(schema, loc[:-1]) if k != loc[-1]]
                close = difflib.get_close_matches(str(loc[-1]), options, n=1, cutoff=0.6)
                if close:
                    msg += f"; did you mean `{close[0]}`?"
                elif options:
                    msg += f"; allowed here: {', '.join(options)}"
        problems.append((_loc_text(loc), msg))
    return problems


def format_problems(problems: list[Problem], source: str = "") -> str:
    """One line: the first problem and how many more there are."""
    prefix = f"{source}: " if source else ""
    if not problems:
        return f"{prefix}invalid input"
    key, msg = problems[0]
    where = f"{key}: " if key else ""
    n = len(problems) - 1
    more = f" (and {n} more problem{'s' if n > 1 else ''})" if n else ""
    return f"{prefix}{where}{msg}{more}"


def format_validation_error(exc, source: str = "", schema: dict | None = None) -> str:
    """One readable line for a pydantic ValidationError: the first offending key and the reason."""
    return format_problems(validation_problems(exc, schema), source)
