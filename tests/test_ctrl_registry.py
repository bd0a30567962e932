"""The controller registry: a scenario's [controller] table is validated once, at loading, and
the System is built from those typed parameters (issue 12: it used to be validated three times
per run)."""

from __future__ import annotations

import teleop_sim
from teleop_sim.core.controllers import registry


def test_controller_table_is_validated_once_per_load(monkeypatch) -> None:
    calls = []
    real = registry.validate

    def counting(controller, *, file):
        calls.append(controller["kind"])
        return real(controller, file=file)

    monkeypatch.setattr(registry, "validate", counting)
    sc = teleop_sim.load_scenario("imaida_sim_case2", overrides=["scenario.duration=0.05"])
    assert calls == ["pd"]
    params = sc.controller_params()
    system = teleop_sim.System.build(sc)
    system.run()
    assert calls == ["pd"]  # building and running read the typed parameters
    assert sc.controller_params() is params
    # equality of scenarios does not depend on whether the table was read yet
    assert sc == teleop_sim.load_scenario("imaida_sim_case2",
                                          overrides=["scenario.duration=0.05"])


def test_per_joint_gains_are_named_with_their_index(tmp_path) -> None:
    """A bad entry of a per-joint gain names its own key (controller.K_m[1]), at loading; a
    gain whose length does not fit the arm names the gain, at build (validate and run alike)."""
    import pytest

    from teleop_sim.core.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"key 'controller\.K_m\[1\]': found -2\.0; "
                                            r"expected: K_m\[1\] must be >= 0"):
        teleop_sim.load_scenario("imaida_peg_case2", overrides=["controller.K_m=[1.0, -2.0]"])
    with pytest.raises(ScenarioError, match=r"key 'controller\.D2_s\[0\]'.*finite"):
        teleop_sim.load_scenario("imaida_peg_case2", overrides=["controller.D2_s=[nan, 1.0]"])
    sc = teleop_sim.load_scenario("imaida_peg_case2", overrides=["controller.K_s=[1.0, 2.0, 3.0]"])
    with pytest.raises(ScenarioError, match=r"key 'controller\.K_s': K_s = \[1\.0, 2\.0, 3\.0\] "
                                            r"has 3 values; there are 2 joints"):
        teleop_sim.System.build(sc)


def test_task_space_diagonal_gains_are_named_with_their_axis() -> None:
    """fr4c_impedance's [x, y] gains go through the same per-entry check."""
    import pytest

    from teleop_sim.core.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"key 'controller\.Kp_m\[1\]': found -2\.0"):
        teleop_sim.load_scenario("do_namerikawa_free", overrides=["controller.Kp_m=[1.0, -2.0]"])
    with pytest.raises(ScenarioError, match=r"key 'controller\.Kd_s'.*there are 2 task axes"):
        teleop_sim.load_scenario("do_namerikawa_free",
                                 overrides=["controller.Kd_s=[1.0, 2.0, 3.0]"])
