"""Evaluation of a finished run: its metrics and its ``[expect]`` table.

:func:`evaluate` reads a :class:`~teleop_sim.engine.result.Result` (pure data) and returns an
:class:`Evaluation`; :func:`evaluated` returns the Result with both attached, which is what
``system.run()``, ``teleop_sim.run`` and the CLI hand out.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from teleop_sim.core.expect import evaluate_expectations
from teleop_sim.engine.metrics import compute_metrics


@dataclass(frozen=True)
class Evaluation:
    """Named metrics (:mod:`teleop_sim.engine.metrics`) and the ``[expect]`` records
    (:mod:`teleop_sim.core.expect`) of one run."""

    metrics: dict[str, float] = field(default_factory=dict)
    expectations: list[dict] = field(default_factory=list)


def evaluate(result: Any) -> Evaluation:
    """Metrics first (expectations may name them), then the scenario's ``[expect]`` table."""
    metrics = compute_metrics(result)
    with_metrics = dataclasses.replace(result, metrics=metrics)
    return Evaluation(metrics, evaluate_expectations(result.scenario.expect, with_metrics))


def evaluated(result: Any) -> Any:
    """``result`` with its :class:`Evaluation` attached (``metrics``, ``expectations``)."""
    ev = evaluate(result)
    return dataclasses.replace(result, metrics=ev.metrics, expectations=ev.expectations)
