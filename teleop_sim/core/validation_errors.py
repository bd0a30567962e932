"""A pydantic ``ValidationError`` as the user reads it: one line per problem, naming the file,
the dotted key, what was found and what was expected.

Shared by the scenario loader (:mod:`teleop_sim.core.scenario`) and the controller registry,
which validates a family's own table (:mod:`teleop_sim.core.controllers.registry`).
"""

from __future__ import annotations

import difflib
import re
import types
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel, ValidationError


def _unwrap(annotation: Any) -> list[Any]:
    """Flatten Optional/Union/Annotated into candidate types."""
    origin = get_origin(annotation)
    if origin is Annotated:
        return _unwrap(get_args(annotation)[0])
    if origin in (Union, types.UnionType):
        out: list[Any] = []
        for arg in get_args(annotation):
            out.extend(_unwrap(arg))
        return out
    return [annotation]


def _model_at(model: Any, loc: Sequence[Any]) -> type[BaseModel] | None:
    """The pydantic model class reached by following ``loc`` from ``model`` (for did-you-mean)."""
    current: list[Any] = [model]
    for part in loc:
        nxt: list[Any] = []
        for cand in current:
            if isinstance(cand, type) and issubclass(cand, BaseModel):
                if isinstance(part, str) and part in cand.model_fields:
                    nxt.extend(_unwrap(cand.model_fields[part].annotation))
                elif isinstance(part, str):
                    # discriminated-union tag in the loc: keep the member whose kind matches
                    kind = cand.model_fields.get("kind")
                    if kind is not None and part in get_args(kind.annotation):
                        nxt.append(cand)
            else:
                origin = get_origin(cand)
                if origin in (list, tuple, Sequence) and isinstance(part, int):
                    nxt.extend(_unwrap(get_args(cand)[0]))
                elif origin in (dict, Mapping) and isinstance(part, str):
                    nxt.extend(_unwrap(get_args(cand)[1]))
        # a union tag also appears as its own loc entry for members: keep matching members
        current = [c for c in nxt if c is not type(None)] or current
        if not nxt:
            return None
    for cand in current:
        if isinstance(cand, type) and issubclass(cand, BaseModel):
            return cand
    return None


def _clean_loc(loc: Sequence[Any], data: Any) -> list[str]:
    """Drop union-tag entries pydantic inserts into ``loc``, following the raw data."""
    out: list[str] = []
    node = data
    for i, part in enumerate(loc):
        if i == len(loc) - 1 and isinstance(node, dict) and part not in node:
            out.append(str(part))  # a missing or unknown key is the last entry
        elif isinstance(node, dict):
            if part in node:
                out.append(str(part))
                node = node[part]
            # else: a tag such as 'constant' or 'function-after' -- skip it
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            out.append(str(part))
            node = node[part]
        elif isinstance(part, (str, int)) and not isinstance(node, (dict, list)):
            continue
        else:
            out.append(str(part))
    return out


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) < 80 else text[:77] + "..."


def _key_in_message(msg: str, model: type[BaseModel], loc: Sequence[Any],
                    table_input: dict[str, Any]) -> str:
    """The field a table-level check is about: the first of the table's field names (or, for
    a free-form table such as ``[controller]``, of its keys) that the message names (a model
    validator raises for the whole table), or ''."""
    table = _model_at(model, loc) if loc else model
    names = set(table.model_fields) if table is not None else {
        k for k in table_input if isinstance(k, str)}
    for word, index in re.findall(r"([A-Za-z_][A-Za-z0-9_]*)(\[\d+\])?", msg):
        if word in names and word not in ("path", "raw"):
            return word + index  # a per-joint entry is named with its index: K_m[1]
    return ""


def format_validation_error(exc: ValidationError, data: dict[str, Any], file: str,
                            model: type[BaseModel]) -> str:
    """One line per problem of ``data`` checked against ``model``:
    ``file: key 'a.b': found X; expected Y`` (unknown keys get a did-you-mean)."""
    lines = []
    for err in exc.errors():
        loc = err.get("loc", ())
        key = ".".join(_clean_loc(loc, data))
        etype = err.get("type", "")
        msg = err.get("msg", "")
        if etype == "value_error" and isinstance(err.get("input"), dict):
            # a table-level check (model validator): name the field its message is about
            field = _key_in_message(msg, model, loc, err["input"])
            if field:
                key = ".".join(p for p in (key, field) if p)
                name, _, index = field.partition("[")
                found = err["input"].get(name)
                if index and isinstance(found, list) and int(index[:-1]) < len(found):
                    found = found[int(index[:-1])]
                err = {**err, "input": found}
        key = key or "<table>"
        if etype == "extra_forbidden":
            parent = _model_at(model, loc[:-1])
            allowed = sorted(parent.model_fields) if parent else []
            allowed = [a for a in allowed if a not in ("path", "raw")]
            bad = str(loc[-1])
            close = difflib.get_close_matches(bad, allowed, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            expected = (f"expected one of: {', '.join(allowed)}" if allowed
                        else "this table takes no keys")
            lines.append(f"{file}: unknown key '{key}'{hint} ({expected})")
        elif etype == "missing":
            lines.append(f"{file}: key '{key}' is missing (required)")
        elif etype == "union_tag_invalid":
            ctx = err.get("ctx", {})
            lines.append(f"{file}: key '{key}.kind': found {ctx.get('tag')!r}; expected one of "
                         f"{ctx.get('expected_tags')}")
        elif etype == "union_tag_not_found":
            lines.append(f"{file}: key '{key}' needs a 'kind' "
                         f"({err.get('ctx', {}).get('discriminator', 'kind')})")
        else:
            msg = msg.removeprefix("Value error, ")
            found = "" if etype == "missing" else f"found {_describe(err.get('input'))}; "
            lines.append(f"{file}: key '{key}': {found}expected: {msg}")
    return "\n".join(lines)
