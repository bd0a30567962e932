"""Packaging: models/ and scenarios/ are found through one path helper, editable or installed.

The installed case builds the wheel with pip (no dependencies fetched: the venv already has
them) into a temporary target folder and imports ``teleop_sim`` from there with the checkout
off ``sys.path``, so only the wheel's ``teleop_sim/_data`` can satisfy the lookup.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import teleop_sim
from teleop_sim.core import paths

from .conftest import REPO


def test_source_checkout_finds_the_repository_folders() -> None:
    assert Path(teleop_sim.__file__).resolve().parent.parent == REPO
    assert paths.models_dir() == REPO / "models"
    assert paths.scenarios_dir() == REPO / "scenarios"
    assert paths.arm_file("linear_1dof").is_file()


def test_non_editable_install_ships_models_and_scenarios(tmp_path: Path) -> None:
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(REPO),
        ],
        check=True,
        cwd=tmp_path,
    )
    probe = textwrap.dedent(
        f"""
        import sys
        sys.path = [p for p in sys.path if p not in ('', {str(REPO)!r})]
        sys.path.insert(0, {str(target)!r})
        import teleop_sim
        from teleop_sim.core import paths
        assert teleop_sim.__file__.startswith({str(target)!r}), teleop_sim.__file__
        m = paths.models_dir()
        assert str(m).startswith({str(target)!r}), m
        assert paths.arm_file('linear_1dof').is_file()
        assert (paths.scenarios_dir() / 'imaida_sim_case2.toml').is_file()
        from teleop_sim.core.arms import load_arm_spec
        spec, info = load_arm_spec('linear_1dof')
        spec.compile()
        print('ok', m)
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], check=True, cwd=tmp_path, capture_output=True, text=True
    )
    assert out.stdout.startswith("ok")
