"""Tests of teleop_sim.core.operator: force profiles, hand impedance, task operator."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from teleop_sim.core.errors import ConfigError
from teleop_sim.core.operator import (
    ExternalForceConfig,
    ForceProfileConfig,
    Operator,
    OperatorConfig,
    Perception,
    TaskConfig,
    profile_values,
)

from .conftest import indented_block_after

DATA = Path(__file__).parent / "data"
DT = 0.001
PROFILES = TypeAdapter(list[ForceProfileConfig])


def values(specs: list[dict], t: np.ndarray, dim: int = 1) -> np.ndarray:
    return profile_values(PROFILES.validate_python(specs), t, dim, DATA)


# --- force profiles against closed forms ---------------------------------------------------


def test_step_window_switches_exactly_on_ticks() -> None:
    # Imaida & Senda Sec. 3.2: 1 N from t = 10 s to t = 20 s, at 1 ms ticks.
    t = np.arange(30000) * DT
    f = values([{"kind": "step", "value": 1.0, "start": 10.0, "stop": 20.0}], t)[:, 0]
    k = np.arange(30000)
    np.testing.assert_array_equal(f, np.where((k >= 10000) & (k < 20000), 1.0, 0.0))


def test_delgado_environment_force_step() -> None:
    # Delgado et al. Sec. 5: environment step force f_e from t = 10 s to t = 18 s.
    cfg = ExternalForceConfig.model_validate(
        {"force": [{"kind": "step", "value": 0.5, "start": 10.0, "stop": 18.0}]}
    )
    t = np.arange(0, 30.0, DT)
    fe = cfg.values(t, 1)[:, 0]
    k = np.arange(t.size)
    np.testing.assert_array_equal(fe, np.where((k >= 10000) & (k < 18000), 0.5, 0.0))


def test_yokokohji_raised_cosine() -> None:
    # Yokokohji & Yoshikawa Sec. VI-D: τ_op = 5 - 5 cos(4πt) N; frequency 2 Hz is ω = 4π.
    t = np.arange(3000) * DT
    f = values([{"kind": "raised_cosine", "amplitude": 5.0, "frequency": 2.0}], t)[:, 0]
    # Same closed form evaluated independently: equal to rounding (1e-12 N).
    np.testing.assert_allclose(f, 5.0 - 5.0 * np.cos(4.0 * np.pi * t), rtol=0, atol=1e-12)
    assert f.max() == pytest.approx(10.0, abs=1e-9) and f[0] == 0.0


def test_sine_ramp_and_constant_closed_forms() -> None:
    t = np.arange(6000) * DT
    sine = values(
        [
            {
                "kind": "sine",
                "amplitude": 2.0,
                "angular_frequency": 3.0,
                "phase": 0.4,
                "offset": 0.5,
                "start": 1.0,
                "stop": 4.0,
            }
        ],
        t,
    )[:, 0]
    on = (t >= 1.0 - 1e-9) & (t < 4.0 - 1e-9)
    ref = np.where(on, 0.5 + 2.0 * np.sin(3.0 * (t - 1.0) + 0.4), 0.0)
    np.testing.assert_allclose(sine, ref, rtol=0, atol=1e-12)  # rounding only
    ramp = values([{"kind": "ramp_step", "value": 3.0, "start": 2.0, "rise": 0.5}], t)[:, 0]
    np.testing.assert_allclose(ramp, 3.0 * np.clip((t - 2.0) / 0.5, 0.0, 1.0), rtol=0, atol=1e-12)
    assert ramp[2250] == pytest.approx(1.5, abs=1e-12)
    const = values([{"kind": "constant", "value": -0.7}], t)[:, 0]
    np.testing.assert_array_equal(const, np.full(t.size, -0.7))


def test_tables_csv_sums_axes_and_directions() -> None:
    t = np.arange(2000) * DT
    table = values(
        [{"kind": "table", "points": [[0.0, 0.0], [0.5, 2.0], [1.0, 2.0], [1.5, -1.0]]}], t
    )
    ref = np.interp(t, [0.0, 0.5, 1.0, 1.5], [0.0, 2.0, 2.0, -1.0])  # holds the end value
    np.testing.assert_allclose(table[:, 0], ref, rtol=0, atol=1e-12)
    # The CSV file holds the same four rows.
    csv = values([{"kind": "csv", "file": "force_profile.csv", "scale": 2.0}], t)
    np.testing.assert_allclose(csv[:, 0], 2.0 * ref, rtol=0, atol=1e-12)
    both = values(
        [
            {"kind": "constant", "value": 1.0, "axis": 1},
            {"kind": "step", "value": 5.0, "start": 0.5, "direction": [3.0, 4.0]},
            {"kind": "table", "points": [[0.0, 1.0, -1.0], [2.0, 3.0, 1.0]]},
        ],
        t,
        dim=2,
    )
    on = t >= 0.5 - 1e-9
    np.testing.assert_allclose(both[:, 0], np.where(on, 3.0, 0.0) + 1.0 + t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(both[:, 1], 1.0 + np.where(on, 4.0, 0.0) - 1.0 + t, atol=1e-12)


@pytest.mark.parametrize(
    ("spec", "dim", "match"),
    [
        ({"kind": "constant", "value": 1.0, "axis": 2}, 2, "axis = 2"),
        ({"kind": "constant", "value": 1.0, "direction": [1.0, 0.0, 0.0]}, 2, "3 components"),
        ({"kind": "table", "points": [[0.0, 1.0, 2.0, 3.0]]}, 2, "3 value columns"),
        (
            {"kind": "table", "points": [[0.0, 1.0, 2.0]], "axis": 1},
            2,
            "takes no axis or direction",
        ),
        ({"kind": "csv", "file": "nope.csv"}, 1, "not found"),
    ],
)
def test_profiles_that_do_not_fit_raise_config_error(spec: dict, dim: int, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        values([spec], np.arange(10) * DT, dim)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"kind": "step", "value": 1.0, "start": 5.0, "stop": 5.0}, "must be > start"),
        ({"kind": "step", "value": 1.0}, "start"),
        ({"kind": "sine", "amplitude": 1.0}, "exactly one"),
        ({"kind": "sine", "amplitude": 1.0, "frequency": 1.0, "angular_frequency": 1.0}, "one"),
        ({"kind": "ramp_step", "value": 1.0, "rise": 0.0}, "greater than 0"),
        ({"kind": "constant", "value": 1.0, "axis": 0, "direction": [1.0]}, "at most one"),
        ({"kind": "constant", "value": 1.0, "direction": [0.0, 0.0]}, "non-zero"),
        ({"kind": "constant", "value": float("nan")}, "finite"),
        ({"kind": "table", "points": [[0.0, 1.0], [0.0, 2.0]]}, "strictly increasing"),
        ({"kind": "table", "points": [[0.0, 1.0], [1.0]]}, "same length"),
        ({"kind": "constant", "value": 1.0, "gain": 2}, "Extra inputs"),
    ],
)
def test_invalid_profiles_are_rejected(spec: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        PROFILES.validate_python([spec])


# --- hand impedance ----------------------------------------------------------------------------


def test_force_is_muscle_minus_passive_impedance() -> None:
    # Imaida eq. (3): f_m = τ_op - m ẍ - b ẋ - c x; the mass is MuJoCo's, the rest is ours.
    cfg = OperatorConfig.model_validate(
        {
            "space": "task",
            "impedance": {"mass": 0.5, "damping": [2.0, 3.0], "stiffness": 40.0},
            "force": [{"kind": "constant", "value": 1.5, "axis": 1}],
        }
    )
    op = Operator(cfg, dim=2, dt=DT, n_ticks=100)
    op.reset(np.array([0.1, -0.2]))  # rest defaults to the initial hand position
    p = Perception.zeros(2)
    p.master_x[:] = [0.15, -0.1]
    p.master_xd[:] = [0.3, -0.4]
    f = op.force(7, p)
    expected = np.array([0.0 - 2.0 * 0.3 - 40.0 * 0.05, 1.5 + 3.0 * 0.4 - 40.0 * 0.1])
    np.testing.assert_allclose(f, expected, rtol=1e-14)
    assert op.phase == "" and not op.done and math.isnan(op.done_time)
    np.testing.assert_array_equal(op.hand_mass, [0.5, 0.5])
    # An explicit rest overrides the initial position.
    cfg2 = cfg.model_copy(update={"impedance": cfg.impedance.model_copy(update={"rest": [0, 0]})})
    op2 = Operator(cfg2, dim=2, dt=DT, n_ticks=100)
    op2.reset(np.array([0.1, -0.2]))
    assert op2.force(0, p)[0] == pytest.approx(-2.0 * 0.3 - 40.0 * 0.15, rel=1e-14)


@pytest.mark.parametrize(
    ("impedance", "match"),
    [
        ({"damping": -1.0}, "expected finite values >= 0"),
        ({"stiffness": [1.0, float("nan")]}, "expected finite values >= 0"),
        ({"rest": [float("inf")]}, "finite"),
    ],
)
def test_invalid_impedance_is_rejected(impedance: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        OperatorConfig.model_validate({"impedance": impedance})


def test_operator_dimension_mismatches_raise_config_error() -> None:
    cfg = OperatorConfig.model_validate({"impedance": {"damping": [1.0, 2.0, 3.0]}})
    with pytest.raises(ConfigError, match="3 components; expected 2"):
        Operator(cfg, dim=2, dt=DT, n_ticks=10)
    with pytest.raises(ConfigError, match="planar tip force"):
        Operator(OperatorConfig(space="task"), dim=3, dt=DT, n_ticks=10)
    op = Operator(OperatorConfig(), dim=1, dt=DT, n_ticks=10)
    with pytest.raises(ConfigError, match="shape"):
        op.reset(np.zeros(2))


# --- task operator: phases and guards ------------------------------------------------------------


def task_operator(task: dict, dim: int = 1, n: int = 5000, **extra) -> Operator:
    cfg = OperatorConfig.model_validate({"task": task, **extra})
    op = Operator(cfg, dim=dim, dt=DT, n_ticks=n)
    op.reset(np.zeros(dim))
    return op


def test_time_guards_fire_on_exact_ticks_and_record_events() -> None:
    op = task_operator(
        {
            "phases": [
                {"name": "a", "force": [1.0], "until": [{"signal": "t", "op": ">=", "value": 0.5}]},
                {
                    "name": "b",
                    "force": [2.0],
                    "until": [{"signal": "phase_t", "op": ">=", "value": 0.25}],
                },
                {"name": "end", "done": True},
            ]
        }
    )
    p = Perception.zeros(1)
    forces = np.array([op.force(k, p)[0] for k in range(1000)])
    k = np.arange(1000)
    np.testing.assert_array_equal(forces, np.select([k < 500, k < 750], [1.0, 2.0], 0.0))
    np.testing.assert_array_equal(op.phase_index[:1000], np.select([k < 500, k < 750], [0, 1], 2))
    assert op.events == [(0.0, "a"), (0.5, "b"), (0.75, "end")]
    assert op.done and op.done_time == 0.75 and op.phase == "end"
    np.testing.assert_array_equal(op.muscle[:1000, 0], forces)
    op.reset(np.zeros(1))  # reset starts over
    assert op.phase == "a" and not op.done and op.events == [(0.0, "a")]


def test_dwell_needs_an_unbroken_condition_and_norm_components() -> None:
    op = task_operator(
        {
            "phases": [
                {
                    "name": "wait",
                    "until": [
                        {
                            "signal": "master.f",
                            "component": "norm",
                            "op": ">",
                            "value": 1.0,
                            "dwell": 0.01,
                        }
                    ],
                },
                {"name": "felt", "done": True},
            ]
        },
        dim=2,
        space="task",
    )
    p = Perception.zeros(2)
    phases = []
    for k in range(200):
        # |f| = 1.25 > 1 on ticks 50-54 (shorter than the dwell), broken at 55, then from 56 on.
        p.master_f[:] = [0.75, 1.0] if (k >= 50 and k != 55) else [0.75, 0.5]
        op.force(k, p)
        phases.append(op.phase)
    # True on ticks 56..66: it has held for 10 ticks = 0.01 s at tick 66, which fires.
    assert phases.index("felt") == 66
    assert op.done_time == pytest.approx(0.066, abs=1e-15)


def test_one_transition_per_tick_and_cycles() -> None:
    op = task_operator(
        {
            "phases": [
                {"name": "a", "until": [{"signal": "t", "op": ">=", "value": 0.0}]},
                {"name": "b", "until": [{"signal": "t", "op": ">=", "value": 0.0}]},
                {
                    "name": "c",
                    "until": [{"signal": "master.x", "op": "<", "value": -1.0, "next": "a"}],
                },
            ]
        }
    )
    p = Perception.zeros(1)
    for k in range(3):
        op.force(k, p)
    assert [name for _, name in op.events] == ["a", "b", "c"]
    p.master_x[0] = -2.0
    op.force(3, p)
    op.force(4, p)
    assert [name for _, name in op.events] == ["a", "b", "c", "a", "b"]


def test_phase_law_spring_damper_saturation_and_relative_target() -> None:
    op = task_operator(
        {
            "phases": [
                {
                    "name": "move",
                    "force": [0.0, 3.0],
                    "target": [0.1, 0.0],
                    "relative": True,
                    "stiffness": [100.0, 0.0],
                    "velocity": [-0.05, 0.0],
                    "damping": [40.0, 0.0],
                    "max_force": 5.0,
                }
            ]
        },
        dim=2,
        space="task",
    )
    p = Perception.zeros(2)
    p.master_x[:] = [0.2, 0.3]  # anchor at phase entry: target is 0.3 in x
    p.master_xd[:] = [0.0, 1.0]
    f0 = op.force(0, p).copy()
    # K/B part: 100·0.1 + 40·(-0.05) = 8 N, saturated to 5 N; the constant 3 N adds unsaturated.
    np.testing.assert_allclose(f0, [5.0, 3.0], rtol=1e-14)
    p.master_x[:] = [0.29, 0.3]
    p.master_xd[:] = [0.02, 0.0]
    f1 = op.force(1, p)
    np.testing.assert_allclose(f1, [100.0 * 0.01 + 40.0 * (-0.07), 3.0], rtol=1e-12)


# --- vision guard --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("phase", "match"),
    [
        (
            {"name": "p", "until": [{"signal": "slave.x", "op": ">", "value": 0.0, "next": "p"}]},
            "needs vision = true",
        ),
        ({"name": "p", "track": "slave", "target": [0.0], "stiffness": 1.0}, "cannot see"),
    ],
)
def test_slave_perception_without_vision_is_a_config_error(phase: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        TaskConfig.model_validate({"vision": False, "phases": [phase]})
    TaskConfig.model_validate({"vision": True, "phases": [phase]})  # fine with vision


@pytest.mark.parametrize(
    ("phases", "match"),
    [
        ([{"name": "a"}, {"name": "a"}], "unique"),
        (
            [{"name": "a", "until": [{"signal": "t", "op": ">", "value": 1, "next": "z"}]}],
            "no phase",
        ),
        ([{"name": "a", "until": [{"signal": "t", "op": ">", "value": 1}]}], "need `next`"),
        ([{"name": "a"}, {"name": "b"}], "never be entered"),
        ([{"name": "a", "done": True, "until": [{"signal": "t", "op": ">", "value": 1}]}], "done"),
        ([{"name": "a", "stiffness": 5.0}], "needs a target"),
        ([{"name": "a", "damping": -1.0}], ">= 0"),
        ([{"name": "a", "until": [{"signal": "t", "op": "==", "value": 1}]}], "op"),
        ([{"name": "a", "until": [{"signal": "slave.f", "op": ">", "value": 1}]}], "signal"),
        ([], "at least 1"),
    ],
)
def test_invalid_task_scripts_are_rejected(phases: list, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        TaskConfig.model_validate({"phases": phases})


def test_task_vectors_must_fit_the_dimension() -> None:
    with pytest.raises(ConfigError, match="force has 2 components; expected 1"):
        task_operator({"phases": [{"name": "a", "force": [1.0, 2.0]}]})
    with pytest.raises(ConfigError, match="component 1; expected < 1"):
        task_operator(
            {
                "phases": [
                    {
                        "name": "a",
                        "until": [{"signal": "master.x", "component": 1, "op": ">", "value": 0.0}],
                    },
                    {"name": "b"},
                ]
            }
        )


# --- the papers' tasks as TOML, closed around a toy plant ----------------------------------------

PEG_IN_HOLE_NO_VISION = """
space = "task"
impedance = { damping = 2.0 }
[task]
vision = false
[[task.phases]]
name = "reach_wall"            # push toward the wall (+y) until it pushes back
force = [0.0, 3.0]
damping = 10.0
until = [{ signal = "master.f", component = 1, op = "<", value = -2.0, dwell = 0.05 }]
[[task.phases]]
name = "trace_wall"            # keep pressing +y, slide toward -x at 0.1 m/s
force = [0.0, 3.0]
velocity = [-0.1, 0.0]
damping = [40.0, 0.0]
max_force = 6.0
until = [{ signal = "master.f", component = 1, op = ">", value = -0.5, dwell = 0.02 }]
[[task.phases]]
name = "insert"                # the felt force dropped: stop sliding, push in
force = [0.0, 3.0]
damping = [60.0, 0.0]
until = [{ signal = "master.x", component = 1, op = ">", value = 0.045 }]
[[task.phases]]
name = "done"
done = true
damping = 20.0
"""


def wall_with_hole(x: np.ndarray, v: np.ndarray, k: float = 5000.0, b: float = 100.0) -> np.ndarray:
    """Force (N) on a point peg: a damped penalty wall with its face at y = 0 (wall at y > 0)
    and a 40 mm gap centred at x = -0.3 m (the hole of Imaida Fig. 13) with its bottom at
    y = 0.05 m. The wall only pushes (never pulls)."""
    in_gap = abs(x[0] + 0.3) < 0.02
    depth = x[1] - (0.05 if in_gap else 0.0)
    if depth <= 0.0:
        return np.zeros(2)
    return np.array([0.0, -max(k * depth + b * v[1], 0.0)])


def test_peg_in_hole_without_vision_is_completed_by_force_alone() -> None:
    # Imaida & Senda Sec. 5, cases 3-4: behind a screen the operator only feels the force. The
    # plant is a 1 kg point hand rigidly holding the peg (no teleoperator: this checks the
    # operator script, not a controller).
    cfg = OperatorConfig.model_validate(tomllib.loads(PEG_IN_HOLE_NO_VISION))
    n = 8000
    op = Operator(cfg, dim=2, dt=DT, n_ticks=n)
    x = np.array([0.0, -0.05])
    v = np.zeros(2)
    op.reset(x)
    p = Perception.zeros(2)
    for k in range(n):
        contact = wall_with_hole(x, v)
        p.t, p.master_x[:], p.master_xd[:], p.master_f[:] = k * DT, x, v, contact
        f = op.force(k, p)
        v += DT * (f + contact) / 1.0
        x += DT * v
        if op.done:
            break
    assert [name for _, name in op.events] == ["reach_wall", "trace_wall", "insert", "done"]
    assert op.done and 2.0 < op.done_time < 7.0  # ~0.5 s to the wall + ~3 s sliding 0.3 m
    assert abs(x[0] + 0.3) < 0.02 and x[1] > 0.045  # in the gap, at its bottom


LED_SLAVE_POSITIONS = [0.2, -0.1, 0.3]  # rad, where the three LEDs are at the slave side
LED_TASK = {
    "task": {
        "vision": True,
        # The slave moves mirror-symmetrically (x_s = -x_m): the operator maps what it sees back
        # into hand coordinates, so the targets are the LED positions seen that way.
        "slave_view": {"scale": [-1.0]},
        "phases": [
            {
                "name": f"led_{i}",
                "track": "slave",
                "target": [-led],
                "stiffness": 20.0,
                "damping": 4.0,
                "until": [
                    {"signal": "phase_t", "op": ">=", "value": 1.5, "next": f"led_{(i + 1) % 3}"}
                ],
            }
            for i, led in enumerate(LED_SLAVE_POSITIONS)
        ],
    }
}


def test_led_reaching_with_vision_cycles_and_reaches_each_led() -> None:
    # Yokokohji & Yoshikawa Sec. VII task 1: LEDs lit one by one periodically; the operator
    # brings the slave tip onto the lit one. Elbow-only arm (inertia 6.04 kg · 0.3² m², ibid.),
    # an ideal slave x_s = -x_m, LEDs lit 1.5 s each.
    cfg = OperatorConfig.model_validate(LED_TASK)
    n = 9000
    op = Operator(cfg, dim=1, dt=DT, n_ticks=n)
    inertia = 6.04 * 0.3**2
    q, qd = np.zeros(1), np.zeros(1)
    op.reset(q)
    p = Perception.zeros(1, vision=True)
    end_errors = []
    for k in range(n):
        p.master_x[:], p.master_xd[:] = q, qd
        p.slave_x[:] = -q
        f = op.force(k, p)
        if k % 1500 == 1499:
            end_errors.append(abs(-q[0] - LED_SLAVE_POSITIONS[(k // 1500) % 3]))
        qd += DT * f / inertia
        q += DT * qd
    k = np.arange(n)
    np.testing.assert_array_equal(op.phase_index, (k // 1500) % 3)  # exact 1.5 s periods
    # Spring 20 N·m/rad, damping 4 N·m·s/rad on 0.54 kg·m²: ζ ≈ 0.6, ω ≈ 6 rad/s, so after
    # 1.5 s the error is below 1 % of a 0.4 rad move: 0.01 rad is a loose, meaningful bound.
    assert max(end_errors) < 0.01


def test_docstring_examples_are_valid_operator_tables() -> None:
    import teleop_sim.core.operator as operator
    import teleop_sim.core.operator.task as task

    shape = tomllib.loads(indented_block_after(operator.__doc__, "TOML shape::"))
    Operator(OperatorConfig.model_validate(shape["operator"]), dim=1, dt=DT, n_ticks=10)
    example = tomllib.loads(indented_block_after(task.__doc__, "hole is at smaller x)::"))
    cfg = OperatorConfig.model_validate({"space": "task", **example["operator"]})
    op = Operator(cfg, dim=2, dt=DT, n_ticks=10)
    assert op.phase_names == ["reach_wall", "trace_wall", "insert", "done"]
