"""The one place that knows where the shipped data folders are.

In a wheel, ``models/`` and ``scenarios/`` are installed inside the package as
``teleop_sim/_data/models`` and ``teleop_sim/_data/scenarios`` (hatch ``force-include``). In a
source checkout or an editable install they are the repository's top-level folders. Both layouts
are tried in that order.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # teleop_sim/


def _data_dir(name: str) -> Path:
    installed = _PACKAGE_DIR / "_data" / name
    if installed.is_dir():
        return installed
    checkout = _PACKAGE_DIR.parent / name
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(
        f"teleop-sim data folder '{name}' not found (looked in {installed} and {checkout}); "
        "the installation is incomplete"
    )


def models_dir() -> Path:
    """Folder holding ``arms/<name>/<name>.xml`` and ``environments/<name>.xml``."""
    return _data_dir("models")


def scenarios_dir() -> Path:
    """Folder holding the shipped scenario TOML files: the papers' cases, and ``examples/``."""
    return _data_dir("scenarios")


#: sub-folder of :func:`scenarios_dir` holding the shipped scenarios that are not paper cases
EXAMPLES = "examples"


def shipped_scenarios() -> dict[str, Path]:
    """Every shipped scenario by bare name: the papers' cases (``scenarios/*.toml``) and the
    examples (``scenarios/examples/*.toml``), sorted by name."""
    root = scenarios_dir()
    files = [*root.glob("*.toml"), *(root / EXAMPLES).glob("*.toml")]
    return {p.stem: p for p in sorted(files, key=lambda p: p.stem)}


def arm_file(name: str) -> Path:
    """MJCF file of arm ``name``: ``models/arms/<name>/<name>.xml``."""
    return models_dir() / "arms" / name / f"{name}.xml"


def environment_file(name: str) -> Path:
    """MJCF file of environment ``name``: ``models/environments/<name>.xml``."""
    return models_dir() / "environments" / f"{name}.xml"
