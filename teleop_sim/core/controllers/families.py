"""Where each built-in controller kind lives: ``[controller] kind`` → its module.

A family's module registers its kind when imported (:func:`teleop_sim.core.controllers.registry.
register`). Only the module of the kind a scenario uses is imported, so start-up does not pay for
every family's schemas; ``teleop-sim list`` imports them all. A new family is its module plus
its line here (``tests/test_registry.py`` checks that every module of the package that registers
a kind is listed, under the kind it registers).
"""

from __future__ import annotations

import importlib

BUILTIN: dict[str, str] = {
    "fr4c_impedance": "do_namerikawa",  # Do & Namerikawa: FR-4C impedance control
    "four_channel": "four_channel",  # Lawrence 4C, Delgado et al.'s γ-4C and presets
    "impedance_loopback": "cho_park",  # Cho & Park: impedance control with force loop-back
    "none": "none",  # no control (passive arms)
    "pd": "pd",  # position-position PD (Imaida & Senda's Type A / Type B)
    "tdpa": "tdpa",  # time-domain passivity wrapped around another family
    "wave_variables": "wave",  # Niemeyer & Slotine wave variables
    "yokokohji": "yokokohji",  # Yokokohji & Yoshikawa's schemes (Table/Fig. 8)
}


def load(kind: str) -> bool:
    """Import the module that registers ``kind``; False when ``kind`` is not built in."""
    module = BUILTIN.get(kind)
    if module is None:
        return False
    importlib.import_module(f"{__package__}.{module}")
    return True


def load_all() -> None:
    """Import every built-in family (for listings)."""
    for kind in BUILTIN:
        load(kind)
