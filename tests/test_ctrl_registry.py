"""The controller registry: a scenario's [controller] table is validated once, at loading, and
the System is built from those typed parameters (issue 12: it used to be validated three times
per run)."""

from __future__ import annotations

import teleop_sim
from teleop_sim.controllers import registry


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
