"""Imports every controller family module in this package so that each registers itself.

Discovery (rather than a list) lets a new family be one new module and nothing else: every
module of :mod:`teleop_sim.controllers` except the infrastructure ones is imported.
"""

from __future__ import annotations

import importlib
import pkgutil

from . import __name__ as _package
from . import __path__ as _path

_INFRASTRUCTURE = {"base", "registry", "families"}

for _info in sorted(pkgutil.iter_modules(_path), key=lambda i: i.name):
    if _info.name not in _INFRASTRUCTURE and not _info.name.startswith("_"):
        importlib.import_module(f"{_package}.{_info.name}")
