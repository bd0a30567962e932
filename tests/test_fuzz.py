"""Property-based fuzzing of the scenario loader and the CLI (hypothesis).

Mutants of the shipped scenarios — wrong types, out-of-range and non-finite numbers, huge
integers, dates, empty and nested tables, deleted required keys, unknown keys, data-file paths
that do not exist or are not CSV, truncated files, invalid UTF-8 and random bytes, random
``--set`` overrides — go through the real CLI entry point (``teleop_sim.apps.cli.main``, in
process).
Properties:

- ``validate`` exits 0 or 2 and never raises (a traceback); on 2 the message names the file,
  and for a schema-level mutant a key;
- an accepted mutant runs for 0.05 s of simulated time and exits 0-3, within a wall-clock
  alarm (a real SIGALRM: a hang fails the example).

Profiles (README "Reliability"): ``ci`` (the default, ~40 s on 2 shared cores) and ``long``
(10,000 examples in all; ``TELEOP_FUZZ_PROFILE=long``, run once, figures in the README).
Every example is derived from hypothesis's database-free, derandomized search in ``ci`` so the
suite is deterministic; ``long`` explores randomly.
"""

from __future__ import annotations

import contextlib
import copy
import datetime
import io
import math
import os
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from teleop_sim.apps.cli import main
from teleop_sim.core.paths import shipped_scenarios
from teleop_sim.core.scenario import dump_toml, read_toml

settings.register_profile(
    "ci", max_examples=25, deadline=None, derandomize=True, database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile(
    "long", max_examples=10_000, deadline=None, database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
PROFILE = os.environ.get("TELEOP_FUZZ_PROFILE", "ci")
settings.load_profile(PROFILE)
# examples per property: ci ~75 in all; long 10,000 in all (half of them scenario mutants)
EXAMPLES = {"ci": (25, 25, 25), "long": (5000, 2500, 2500)}[PROFILE]

RUN_SECONDS = 0.05
RUN_ALARM_S = 120.0  # wall clock for one 0.05 s run (a few seconds normally, 2 shared cores)
SHIPPED = sorted(shipped_scenarios())  # the papers' cases and scenarios/examples/
RAW = {name: read_toml(shipped_scenarios()[name]) for name in SHIPPED}
WORK = Path(tempfile.mkdtemp(prefix="teleop-fuzz-"))
NOT_CSV = WORK / "not_a_table.bin"
NOT_CSV.write_bytes(bytes(range(256)) * 4)

# --------------------------------------------------------------------------------------------
# strategies

weird_numbers = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, -1, 1, 2**63, -(2**63) - 1, 10**400]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, -0.0, 1e-300, 1e300, 5e-324]),
)
dates = st.one_of(st.dates(), st.times(),
                  st.datetimes(timezones=st.just(datetime.UTC)), st.datetimes())
leaves = st.one_of(weird_numbers, st.booleans(), st.text(max_size=20), dates,
                   st.just(""), st.sampled_from(["linear_1dof", "scara", "pd", "csv",
                                                 "elastic_wall", "constant"]))
values = st.recursive(
    leaves,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=6,
)
bad_files = st.sampled_from(["does/not/exist.csv", str(NOT_CSV), "", ".", "../", "/",
                             str(shipped_scenarios()["default"])])


def _paths(node: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every (nested) key path of a raw TOML dict, lists indexed."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


def _parent(data: Any, path: tuple) -> Any:
    node = data
    for p in path[:-1]:
        node = node[p]
    return node


@st.composite
def mutants(draw: Any) -> tuple[str, dict]:
    """(shipped name, a raw dict with 1-3 mutations)."""
    name = draw(st.sampled_from(SHIPPED))
    data = copy.deepcopy(RAW[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _parent(data, path)
        last = path[-1]
        op = draw(st.sampled_from(["replace", "replace", "delete", "unknown_key", "empty",
                                   "nest", "file"]))
        if op == "replace":
            parent[last] = draw(values)
        elif op == "delete":
            del parent[last]
        elif op == "unknown_key" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=12))] = draw(leaves)
        elif op == "empty":
            parent[last] = draw(st.sampled_from([{}, [], ""]))
        elif op == "nest":
            parent[last] = {"a": {"b": parent[last]}}
        elif op == "file":
            target = parent if isinstance(parent, dict) else None
            if target is not None:
                target["file"] = draw(bad_files)
    return name, data


@st.composite
def byte_mutants(draw: Any) -> bytes:
    """A shipped scenario's bytes: truncated, with random bytes spliced in, or random."""
    name = draw(st.sampled_from(SHIPPED))
    text = shipped_scenarios()[name].read_bytes()
    op = draw(st.sampled_from(["truncate", "splice", "invalid_utf8", "random"]))
    if op == "truncate":
        return text[: draw(st.integers(0, len(text)))]
    if op == "random":
        return draw(st.binary(max_size=400))
    at = draw(st.integers(0, len(text)))
    junk = draw(st.binary(min_size=1, max_size=8)) if op == "splice" else draw(
        st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x80\x80", b"\xfe\xff\x00"]))
    return text[:at] + junk + text[at:]


# --------------------------------------------------------------------------------------------
# the CLI, in process


class Hang(BaseException):
    """Raised by the alarm: not an OSError or Exception, so no handler in the CLI eats it."""


@contextlib.contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    def hang(signum: int, frame: Any) -> None:
        raise Hang(f"no exit within {seconds} s: a hang")

    old = signal.signal(signal.SIGALRM, hang)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def cli(*argv: str, alarm: float = RUN_ALARM_S) -> tuple[int, str]:
    """(exit code, stderr) of ``teleop-sim argv`` in this process. Any exception escaping
    ``main`` is what a user would see as a traceback: the test fails with it."""
    err, out = io.StringIO(), io.StringIO()
    with _alarm(alarm), contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = main(list(argv))
        except SystemExit as exc:  # argparse usage errors
            code = exc.code if isinstance(exc.code, int) else 2
    return code, err.getvalue()


def _write(data: bytes | str) -> Path:
    fd, name = tempfile.mkstemp(suffix=".toml", dir=WORK)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data.encode() if isinstance(data, str) else data)
    return Path(name)


def _check_validate(path: Path, *, key_expected: bool) -> int:
    code, err = cli("validate", str(path))
    assert code in (0, 2), err
    if code == 2:
        assert "Traceback" not in err
        assert str(path) in err, err  # the file is named
        if key_expected:
            assert "key '" in err, err  # and the key
    return code


def _check_run(path: Path) -> None:
    with tempfile.TemporaryDirectory(dir=WORK) as out:
        code, err = cli("run", str(path), "--out", out, "--quiet", "--rerun", "off",
                        "--set", f"scenario.duration={RUN_SECONDS}")
    assert code in (0, 1, 2, 3), err
    assert "Traceback" not in err


# --------------------------------------------------------------------------------------------
# properties


@settings(max_examples=EXAMPLES[0])
@given(mutants())
def test_mutated_scenarios_validate_cleanly_and_run(mutant) -> None:
    _, data = mutant
    try:
        text = dump_toml(data)
    except TypeError:  # a value TOML cannot hold (never produced by the strategies)
        assume(False)
    path = _write(text)
    try:
        if _check_validate(path, key_expected=True) == 0:
            _check_run(path)
    finally:
        path.unlink(missing_ok=True)


@settings(max_examples=EXAMPLES[1])
@given(byte_mutants())
def test_damaged_files_are_a_clear_error(data: bytes) -> None:
    path = _write(data)
    try:
        if _check_validate(path, key_expected=False) == 0:
            _check_run(path)
    finally:
        path.unlink(missing_ok=True)


dotted_keys = st.sampled_from(sorted({".".join(str(p) for p in path)
                                      for raw in RAW.values() for path in _paths(raw)}))


@settings(max_examples=EXAMPLES[2])
@given(st.lists(st.one_of(
    st.builds(lambda k, v: f"{k}={v}", dotted_keys, st.text(max_size=16)),
    st.builds(lambda k, v: f"{k}={dump_toml({'v': v}).split('=', 1)[1].strip()}",
              dotted_keys, leaves),
    st.text(max_size=24)), min_size=1, max_size=3), st.sampled_from(SHIPPED))
def test_random_overrides_are_a_clear_error(overrides: list[str], name: str) -> None:
    argv = ["validate", name]
    for o in overrides:
        argv += ["--set", o]
    code, err = cli(*argv)
    assert code in (0, 2), err
    if code == 2:
        assert "Traceback" not in err and err.strip()


@pytest.mark.parametrize("name", ["default"])
def test_fuzz_harness_sees_a_real_failure(name: str) -> None:
    # the harness itself: a shipped scenario validates (0) and a deleted required key is a
    # clear error naming that key (2) — so the properties above are not vacuous
    data = copy.deepcopy(RAW[name])
    assert _check_validate(_write(dump_toml(data)), key_expected=True) == 0
    del data["scenario"]["duration"]
    path = _write(dump_toml(data))
    assert _check_validate(path, key_expected=True) == 2
    assert "scenario.duration" in cli("validate", str(path))[1]


# mutants the fuzzer found (each was a traceback before its fix), kept as plain regressions
FOUND = [
    ("controller.kind={ a = { b = \"four_channel\" } }", "controller.kind"),
    ("controller.kind=[\"pd\"]", "controller.kind"),
    ("controller.kind=1979-05-27", "controller.kind"),
    ("expect.diverged.equals=\"\"", "expect.diverged"),
    ("expect.diverged.equals={}", "expect.diverged"),
    ("expect.diverged.note=1979-05-27T07:32:00Z", "expect.diverged"),
    ("scenario.control_period=1e308", "scenario.control_period"),
    ("scenario.duration=1e300", "scenario.duration"),
    ("channel.forward.delay=9223372036854776.0", "channel.forward"),
    ("channel.forward.delay=108086391056892.0", "channel.forward"),
    ("expect.max_abs_tau_slave.lt=1" + "0" * 400, "expect.max_abs_tau_slave"),
    ("expect.max_abs_tau_slave={ approx = 1" + "0" * 400 + ", rel = 0.1 }",
     "expect.max_abs_tau_slave"),
]


@pytest.mark.parametrize(("override", "key"), FOUND)
def test_found_by_fuzzing(override: str, key: str) -> None:
    code, err = cli("validate", "default", "--set", override)
    assert code == 2, err
    assert f"key '{key}'" in err and "Traceback" not in err
