"""Every shipped scenario meets its own ``[expect]`` claims (the scenario harness).

The issue: each paper case is a scenario file in ``scenarios/`` whose ``[expect]`` table holds the
paper's claim; pytest collects **every** ``scenarios/*.toml`` (other papers' files included, as
they are added), runs it and asserts its expectations. Each expectation must pass or be marked
``known_deviation`` (then it is still evaluated and must at least be measurable); a scenario
with no ``[expect]`` entries at all fails, because a run that claims nothing proves nothing.
Claims that compare two scenarios (Type A vs Type B ...) live in ``tests/test_papers.py``.

Scenarios of 20 000 control ticks or more (20 s at 1 kHz) are marked ``slow`` (still run by
default; ``-m "not slow"`` skips them for a quick loop).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import pytest

from teleop_sim.core.scenario import load_scenario, scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import REPO, scenario_dict

SCENARIOS = REPO / "scenarios"
# every shipped file: the papers' cases and scenarios/examples/
SHIPPED = sorted([*SCENARIOS.glob("*.toml"), *(SCENARIOS / "examples").glob("*.toml")])
SLOW_TICKS = 20_000

# File names the issues fix as part of the interface (teleop-sim run <name> resolves them).
REQUIRED = [
    "default",
    *(f"imaida_sim_case{i}" for i in range(1, 5)),
    "imaida_appb_rigid_wall_a", "imaida_appb_rigid_wall_b",
    "imaida_appb_damped_a", "imaida_appb_damped_b",
    *(f"imaida_exp1dof_case{i}" for i in range(1, 5)),
    *(f"imaida_peg_case{i}" for i in range(1, 5)),
    "cho_park_unstable", "cho_park_stable",
    "do_namerikawa_free", "do_namerikawa_contact",
    *(f"delgado_{c}" for c in ("sine_pe", "sine_3ci", "sine_3cii", "sine_g4c", "zero_pe",
                               "zero_g4c", "ramp_pe", "ramp_g4c", "mismatch_g4c", "local_delay",
                               "internet")),
    *(f"yokokohji_fig8_case{i}" for i in range(1, 4)),
    "yokokohji_task1_free_conventional", "yokokohji_task1_free_kappa0",
    "yokokohji_task1_free_kappa08", "yokokohji_task2_plate_conventional",
    "yokokohji_task2_plate_kappa08", "yokokohji_task3_sponge_conventional",
    "yokokohji_task3_sponge_kappa08",
]


def _ticks(path: Path) -> int:
    """Control ticks of a scenario file, read without validation (0 if unreadable)."""
    try:
        meta = tomllib.loads(path.read_text(encoding="utf-8")).get("scenario", {})
        return math.ceil(float(meta["duration"]) / float(meta.get("control_period", 0.001)))
    except (OSError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError, ZeroDivisionError):
        return 0  # the run itself then reports what is wrong with the file


def _params() -> list[Any]:
    return [
        pytest.param(p, id=p.stem, marks=[pytest.mark.slow] if _ticks(p) >= SLOW_TICKS else [])
        for p in SHIPPED
    ]


def expectation_problems(result: Any) -> list[str]:
    """Why a run does not meet its ``[expect]`` table; empty when it does."""
    if not result.scenario.expect:
        return ["no [expect] entries: every scenario must state what it shows"]
    problems = []
    for e in result.expectations:
        checks = {k: v for k, v in e.items()
                  if k not in ("quantity", "value", "passed", "error", "note", "known_deviation")}
        if "error" in e:
            # a known deviation must still be measured, or it documents nothing
            problems.append(f"'{e['quantity']}' could not be evaluated: {e['error']}")
        elif not e["passed"] and not e.get("known_deviation"):
            problems.append(f"'{e['quantity']}' = {e['value']!r} fails {checks}")
    return problems


def test_the_interface_scenarios_are_shipped() -> None:
    shipped = {p.stem for p in SHIPPED}
    assert not set(REQUIRED) - shipped, f"missing: {sorted(set(REQUIRED) - shipped)}"


def test_the_folder_holds_paper_cases_only() -> None:
    # scenarios/README.md: the top folder is the five papers' cases; anything else is an example
    papers = ("imaida_", "cho_park_", "do_namerikawa_", "delgado_", "yokokohji_")
    others = [p.name for p in SCENARIOS.glob("*.toml") if not p.stem.startswith(papers)]
    assert not others, f"not a paper case (move it to scenarios/examples/): {others}"
    examples = (SCENARIOS / "examples" / "README.md").read_text(encoding="utf-8")
    for p in (SCENARIOS / "examples").glob("*.toml"):
        assert f"`{p.name}`" in examples, f"{p.name} is not in scenarios/examples/README.md"


def test_scenario_names_are_unique() -> None:
    # each run writes OUT/<name>/: two files with one name would overwrite each other's output
    names: dict[str, str] = {}
    for path in SHIPPED:
        name = tomllib.loads(path.read_text(encoding="utf-8"))["scenario"]["name"]
        assert name not in names, f"{path.name} and {names[name]} are both named '{name}'"
        names[name] = path.name


@pytest.mark.parametrize("path", _params())
def test_scenario_meets_its_expectations(path: Path) -> None:
    scenario = load_scenario(path)
    result = run(scenario)
    problems = expectation_problems(result)
    assert not problems, f"{path.name}:\n  " + "\n  ".join(problems)


# --- the harness itself ---------------------------------------------------------------------


def _tiny(expect: dict[str, Any]) -> Any:
    """A 50 ms run of the 1-DOF base rig (the operator pushes from 0.1 s: nothing moves)."""
    data = scenario_dict(scenario={"duration": 0.05}, expect=expect)
    return run(scenario_from_dict(data))


def test_harness_fails_a_scenario_without_expectations() -> None:
    assert expectation_problems(_tiny({})) == [
        "no [expect] entries: every scenario must state what it shows"
    ]


def test_harness_reports_a_failed_claim_and_accepts_a_known_deviation() -> None:
    # nothing moves before the push at 0.1 s: master.q stays exactly 0
    claim = {"approx": 1.0, "abs": 1e-3}
    failing = _tiny({"master.q[0] @ 0.04": claim, "diverged": {"equals": False}})
    assert len(expectation_problems(failing)) == 1
    assert "master.q[0] @ 0.04" in expectation_problems(failing)[0]
    known = _tiny({"master.q[0] @ 0.04": {**claim, "known_deviation": "measured 0; because"}})
    assert expectation_problems(known) == []


def test_harness_rejects_a_known_deviation_that_cannot_be_measured() -> None:
    result = _tiny({"no_such_metric": {"lt": 1.0, "known_deviation": "measured ...; because"}})
    problems = expectation_problems(result)
    assert len(problems) == 1 and "could not be evaluated" in problems[0]
