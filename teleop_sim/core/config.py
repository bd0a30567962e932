"""Base class of every configuration schema (pydantic v2).

Each module owns the schema of its own block (channel profiles in ``channel.py``, operator in
``operator.py``, each controller family its params) and ``scenario.py`` composes them. All
schemas are strict about unknown keys and frozen, so a loaded scenario is an immutable value.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class ConfigModel(BaseModel):
    """Frozen, extra-forbidding pydantic model; field docs (``description``) give SI units."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)
