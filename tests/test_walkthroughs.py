"""The README's walk-throughs ("Adding a controller family", "Adding an environment") are true:
their files, copied as written into a scratch copy of the package, and nothing else, give a
family and a kind that ``teleop-sim list`` shows and whose own tests pass (issue 12 item 8: a new
family or environment is one small module plus its test)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

from .conftest import REPO

BLOCK = re.compile(r"```(python|xml)\n(.*?)```", re.S)
PATH = re.compile(r"`((?:teleop_sim|tests|models)/[\w/]+\.(?:py|xml))`")


def _files(section: str) -> dict[str, str]:
    """{repository path: text} of the code blocks of the README section, each named by the
    last path in backticks written before it."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    start = readme.index(section)
    end = readme.index("\n## ", start) if "\n## " in readme[start:] else len(readme)
    nxt = re.search(r"\n#{3,4} ", readme[start + len(section):end])
    text = readme[start:start + len(section) + nxt.start()] if nxt else readme[start:end]
    out, pos = {}, 0
    for m in BLOCK.finditer(text):
        paths = PATH.findall(text[pos:m.start()])
        assert paths, f"a code block of '{section}' names no file before it"
        out[paths[-1]] = m.group(2)
        pos = m.end()
    return out


def test_the_walkthroughs_are_enough_for_a_new_family_and_environment(tmp_path: Path) -> None:
    scratch = tmp_path / "repo"
    ignore = shutil.ignore_patterns("__pycache__", "_data")
    for name in ("teleop_sim", "models", "scenarios"):
        shutil.copytree(REPO / name, scratch / name, ignore=ignore)
    (scratch / "tests").mkdir()
    for name in ("__init__.py", "conftest.py"):
        shutil.copy(REPO / "tests" / name, scratch / "tests" / name)
    files = {**_files("### Adding a controller family"), **_files("#### Adding an environment")}
    assert set(files) == {
        "teleop_sim/core/controllers/force_feedback.py", "tests/test_ctrl_force_feedback.py",
        "models/environments/fixed_block.xml", "teleop_sim/core/environments/fixed_block.py",
        "tests/test_env_fixed_block.py"}
    for rel, text in files.items():
        (scratch / rel).write_text(text, encoding="utf-8")
    # the one line the controller walk-through adds to the kind → module table
    fam = scratch / "teleop_sim/core/controllers/families.py"
    src = fam.read_text(encoding="utf-8")
    table = "BUILTIN: dict[str, str] = {\n"
    assert table in src
    fam.write_text(src.replace(table, table + '    "force_feedback": "force_feedback",\n'),
                   encoding="utf-8")
    env = {"PYTHONPATH": str(scratch), "PATH": "/usr/bin:/bin"}
    listed = subprocess.run([sys.executable, "-m", "teleop_sim.apps.cli", "list"], cwd=scratch,
                            env=env, capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0, listed.stderr
    assert re.search(r"^  force_feedback\s", listed.stdout, re.M)
    assert re.search(r"^  fixed_block$", listed.stdout, re.M)
    tests = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         "tests/test_ctrl_force_feedback.py", "tests/test_env_fixed_block.py"],
        cwd=scratch, env=env, capture_output=True, text=True, timeout=300)
    assert tests.returncode == 0, tests.stdout[-3000:] + tests.stderr[-2000:]
    assert "2 passed" in tests.stdout
    # and the shipped package knows neither (the README's files are the whole change)
    assert not (REPO / "teleop_sim/core/controllers/force_feedback.py").exists()
    assert not (REPO / "models/environments/fixed_block.xml").exists()
