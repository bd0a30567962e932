"""The README's channel tables name every parameter of every delay line and loss model, so the
manual cannot drift from the schemas (issue: parameter meanings documented where users look)."""

from __future__ import annotations

import re
import typing

from teleop_sim.core.channel.loss import LossConfig
from teleop_sim.core.channel.profiles import LineConfig

from .conftest import REPO


def _rows(readme: str, first: str) -> dict[str, set[str]]:
    """{kind: parameter names} of the README table whose first kind row starts with ``first``."""
    start = readme.index(f"| `{first}` |")
    table = readme[start:readme.index("\n\n", start)]
    out: dict[str, set[str]] = {}
    kind = ""
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0]:
            kind = cells[0].strip("`")
        out.setdefault(kind, set()).update(re.findall(r"`(\w+)`", cells[1]))
    return out


def _classes(annotated: object) -> list[type]:
    union = typing.get_args(annotated)[0]
    return list(typing.get_args(union))


def test_every_channel_parameter_is_in_the_readme() -> None:
    readme = (REPO / "README.md").read_text()
    lines = _rows(readme, "constant")
    for cls in _classes(LineConfig):
        kind = cls.model_fields["kind"].default
        params = set(cls.model_fields) - {"kind", "loss"}
        assert kind in lines, kind
        assert params <= lines[kind], (kind, params - lines[kind])
        assert "loss" in lines["every kind"]
    losses = _rows(readme, "bernoulli")
    for cls in _classes(LossConfig):
        kind = cls.model_fields["kind"].default
        params = set(cls.model_fields) - {"kind"}
        assert params <= losses[kind], (kind, params - losses[kind])
