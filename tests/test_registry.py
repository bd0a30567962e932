"""The kind → module table of the built-in controller families matches what the modules register,
and a scenario loads only the family it uses."""

from __future__ import annotations

import ast
import importlib
import pkgutil
import subprocess
import sys

from teleop_sim.core import controllers
from teleop_sim.core.controllers import families, registry

INFRASTRUCTURE = {"base", "registry", "families", "task_space"}  # modules that register no kind


def test_every_registering_module_is_listed_under_its_kind() -> None:
    for info in pkgutil.iter_modules(controllers.__path__):
        importlib.import_module(f"{controllers.__name__}.{info.name}")
    registered = {fam.kind: fam.factory.__module__.rsplit(".", 1)[1]
                  for fam in registry.list_controllers()}
    assert registered == families.BUILTIN
    modules = {info.name for info in pkgutil.iter_modules(controllers.__path__)}
    assert modules - INFRASTRUCTURE == set(families.BUILTIN.values())


def test_a_scenario_imports_only_its_own_family() -> None:
    # a fresh interpreter: which controller modules does loading a PD scenario import?
    code = ("import sys; from teleop_sim.core.scenario import load_scenario; "
            "load_scenario('imaida_sim_case2'); "
            "print(sorted(m.rsplit('.', 1)[1] for m in sys.modules "
            "if m.startswith('teleop_sim.core.controllers.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(ast.literal_eval(out.stdout))  # a printed list of module names
    assert "pd" in loaded
    assert loaded.isdisjoint({"yokokohji", "do_namerikawa", "four_channel", "wave", "tdpa"})


def test_unknown_kind_lists_every_builtin_kind() -> None:
    try:
        registry.family("pdd")
    except ValueError as exc:
        text = str(exc)
    assert "did you mean 'pd'" in text
    assert all(kind in text for kind in families.BUILTIN)
