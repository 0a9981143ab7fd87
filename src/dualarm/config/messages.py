"""Validation errors as one readable message: the file, the dotted field, the valid values."""

from __future__ import annotations

from collections.abc import Mapping

from pydantic import ValidationError
from pydantic_core import ErrorDetails

from dualarm._schema import format_value
from dualarm.config.paths import ConfigRoot, dotted, section_at, without_task_tag

__all__ = ["format_errors"]


def _related(key: str, where: str) -> bool:
    """Whether the dotted override ``key`` set the location ``where`` or a part of it."""
    if not where:
        return False
    return any(
        a == b or a.startswith(b + ".") or a.startswith(b + "[")
        for a, b in ((key, where), (where, key))
    )


def _message(err: ErrorDetails, root: type[ConfigRoot]) -> tuple[str, str]:
    """The dotted location of one pydantic error and its message."""
    loc, kind = without_task_tag(root, tuple(err["loc"]))
    where = dotted(loc)
    err_type = err["type"]
    if err_type == "extra_forbidden":
        section = section_at(root, loc[:-1], kind)
        valid = ", ".join(section.model_fields) if section is not None else "?"
        table = f"[{dotted(loc[:-1])}]" if loc[:-1] else "the top level"
        return where, f"unknown field; valid fields of {table}: {valid}"
    if err_type in ("union_tag_invalid", "union_tag_not_found"):  # the task's kind
        ctx = err.get("ctx", {})
        field = str(ctx.get("discriminator", "kind")).strip("'")
        valid = str(ctx.get("expected_tags", "")).replace("'", "")
        got = f"unknown {field} {format_value(ctx['tag'])}" if "tag" in ctx else f"no {field}"
        return dotted((*loc, field)), f"{got}; valid: {valid}"
    if err_type == "missing" and loc and isinstance(loc[-1], int):
        return where, f"missing entry: {dotted(loc[:-1])} needs more than {loc[-1]} values"
    if err_type == "value_error":
        return where, str(err.get("ctx", {}).get("error", err["msg"]))
    msg = str(err["msg"])
    if err_type != "missing" and not isinstance(err.get("input"), Mapping):
        msg += f" (got {format_value(err.get('input'))})"
    return where, msg


def format_errors(
    exc: ValidationError,
    label: str,
    root: type[ConfigRoot],
    applied: tuple[str, ...] = (),
    what: str = "scenario",
) -> str:
    """Every error of ``exc``, one line each, as ``<label>: <dotted.field>: <message>``.

    Args:
        exc: the validation error of ``root``.
        label: the file name to show.
        root: the validated model (it gives the valid fields of a table).
        applied: the override keys that were applied; a line they touch says so.
        what: the kind of file, for the heading ("scenario", "gains file").
    """
    lines = []
    for err in exc.errors():
        where, msg = _message(err, root)
        qualified = not where or msg.startswith(where)
        line = f"{label}: {msg}" if qualified else f"{label}: {where}: {msg}"
        hits = [k for k in applied if _related(k, where)]
        if hits:
            line += f" [set by override {', '.join(hits)}]"
        lines.append(line)
    head = f"invalid {what} {label} ({len(lines)} error{'s' if len(lines) != 1 else ''}):"
    return "\n  ".join([head, *lines])
