"""Configurable sweep verdicts: a release at 8 s of 12 s that the fixed quarters misjudge, bounds,
the [sweep.verdict] table, --verdict parsing and errors, heatmap colour scales and markers."""

from __future__ import annotations

import cmath
import json
import math
from pathlib import Path

import numpy as np
import pytest

from teleop_sim.apps.cli import main
from teleop_sim.apps.sweep import run_sweep
from teleop_sim.apps.sweep_plot import color_norm, imaida_boundary, plot_heatmap
from teleop_sim.core.errors import ConfigError
from teleop_sim.core.scenario import dump_toml, load_scenario
from teleop_sim.core.sweep_verdict import VerdictConfig, make_verdict, parse_verdict_items

from .conftest import scenario_dict

K, T = 10.0, 0.05


@pytest.fixture
def release_file(tmp_path: Path) -> Path:
    """1-DOF Type A PD (K = 10 N/m, T = 0.05 s, 1 kg, b = 0), a 1 N push from 0.1 s until the
    release at 8 s of a 12 s run: the default quarters (3-6 s vs 9-12 s) compare the pushed
    motion with the coasting after the release."""
    data = scenario_dict(scenario={"name": "release", "duration": 12.0},
                         operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                                   "force": [{"kind": "step", "value": 1.0, "start": 0.1,
                                              "stop": 8.0}]})
    data["controller"].update(D2=0.0)
    path = tmp_path / "release.toml"
    path.write_text(dump_toml(data))
    return path


def _difference_root(D1: float, s: complex = complex(0.0, 4.4)) -> complex:
    """Root of s² + D1 s + K + K e^{−sT} (the x_m − x_s mode of the symmetric Type A PD) by
    Newton (as in test_sweep)."""
    for _ in range(100):
        f = s * s + D1 * s + K + K * cmath.exp(-s * T)
        s -= f / (2 * s + D1 - K * T * cmath.exp(-s * T))
    return s


def test_configured_windows_fix_a_verdict_the_quarters_misjudge(release_file: Path) -> None:
    """D1 = 0.2 < K·T = 0.5 with D2 = 0 violates (18): the difference mode grows (σ = 0.146 /s,
    independent Newton solve); D1 = 0.55 satisfies (24) (D1_min(0) = K T), stable for any passive
    termination. The quarters call both stable (the pushed motion of 3-6 s is larger than the
    coasting of 9-12 s); windows after the release, 8.5-9.5 s vs 11-12 s, call them right."""
    assert _difference_root(0.2).real > 0.1 and _difference_root(0.55).real < 0.0
    assert imaida_boundary({"K": K, "T": T, "b": 0.0}, [0.0])[0] == pytest.approx(0.5, abs=1e-9)
    grid = {"controller.D1": [0.2, 0.55]}
    fixed = run_sweep(release_file, grid, jobs=1)
    assert [r["stable"] for r in fixed.rows] == [True, True]  # the misjudged 0.2 point
    configured = run_sweep(release_file, grid, jobs=1,
                           verdict={"early": [8.5, 9.5], "late": [11.0, 12.0]})
    by = {r["controller.D1"]: r for r in configured.rows}
    assert by[0.2]["stable"] is False and by[0.55]["stable"] is True
    # growth between window centres 2.5 s apart: at most e^{2.5 σ} (the decaying common mode of
    # the coasting arms dilutes it; measured 1.19 against e^{2.5σ} = 1.44)
    g = by[0.2]["growth_ratio"]
    assert 1.0 < g < math.exp(2.5 * _difference_root(0.2).real)
    assert by[0.2]["verdict_note"] == f"G = {g:.4g} >= 1"
    assert configured.verdict.describe() == ("G = RMS ‖(q̇_m, q̇_s)‖ 11-12 s / 8.5-9.5 s, "
                                             "stable iff G < 1")
    # same rows otherwise: the verdict does not change the runs
    for a, b in zip(fixed.rows, configured.rows, strict=True):
        assert a["metrics.rms_position_error"] == b["metrics.rms_position_error"]


def test_scenario_table_and_cli_verdict(release_file: Path, tmp_path: Path, capsys) -> None:
    text = release_file.read_text() + ('\n[sweep.verdict]\nearly = [8.5, 9.5]\n'
                                       'late = [11.0, 12.0]\n')
    table_file = tmp_path / "with_table.toml"
    table_file.write_text(text)
    assert load_scenario(table_file).sweep.verdict.late == (11.0, 12.0)
    out = tmp_path / "out"
    # the table's windows, and --verdict changing only the signal to the slave's speed
    code = main(["sweep", str(table_file), "--grid", "controller.D1=0.2,0.55", "--verdict",
                 "signal=slave.qd", "--out", str(out), "--jobs", "1"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "verdict: G = RMS ‖slave.qd‖ 11-12 s / 8.5-9.5 s, stable iff G < 1" in printed
    doc = json.loads((out / "release_sweep" / "results.json").read_text())
    assert doc["verdict"]["signal"] == "slave.qd" and doc["verdict"]["early"] == [8.5, 9.5]
    assert [r["stable"] for r in doc["rows"]] == [False, True]
    # a window after the end of the run is refused before anything runs
    code = main(["sweep", str(release_file), "--grid", "controller.D1=0.2", "--verdict",
                 "early=8:9", "--verdict", "late=11:13", "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "late = [11, 13] s ends after the run's duration 12 s" in err


def test_max_bound_marks_a_point_not_stable(tmp_path: Path) -> None:
    """A held spring (30 N/m) pushed with 1 N: max ‖slave.f‖ is about 1 N; a bound below it
    makes the point not stable whatever G is, one above leaves the G verdict."""
    data = scenario_dict(slave={"environment": {"kind": "grasped_object", "mass": 0.0,
                                                "damping": 0.0, "stiffness": 30.0}})
    path = tmp_path / "spring.toml"
    path.write_text(dump_toml(data))
    loose = run_sweep(path, {"controller.K": [10.0]}, jobs=1, verdict={"max": {"slave.f": 1e3}},
                      growth_threshold=100.0)
    peak = loose.rows[0]["metrics.max_contact_force"]
    assert 0.3 < peak < 3.0 and loose.rows[0]["stable"] is True
    tight = run_sweep(path, {"controller.K": [10.0]}, jobs=1,
                      verdict={"max": {"slave.f": peak / 2}}, growth_threshold=100.0)
    row = tight.rows[0]
    assert row["stable"] is False
    assert row["verdict_note"] == f"max ‖slave.f‖ = {peak:.4g} >= {peak / 2:g}"
    # an unrecorded signal is an error row naming it, not a crash
    bad = run_sweep(path, {"controller.K": [10.0]}, jobs=1, verdict={"signal": "slave.nope"})
    assert bad.rows[0]["status"] == "error" and "'slave.nope' was not recorded" in \
        bad.rows[0]["message"]


def test_verdict_parsing_and_errors() -> None:
    items = parse_verdict_items(["early=1:2", "late=[3.0, 4.0]", "threshold=1.5",
                                 "max.slave.f=1e4", "signal=slave.qd[0]"])
    assert items == {"early": [1.0, 2.0], "late": [3.0, 4.0], "threshold": 1.5,
                     "max": {"slave.f": 1e4}, "signal": "slave.qd[0]"}
    v = make_verdict(VerdictConfig(max={"env.q": 1.0}), items, threshold=2.0)
    assert v.threshold == 2.0 and v.max == {"env.q": 1.0, "slave.f": 1e4}
    with pytest.raises(ConfigError, match="unknown key 'windows'"):
        parse_verdict_items(["windows=1:2"])
    with pytest.raises(ConfigError, match="expected early=T0:T1"):
        parse_verdict_items(["early=a:b"])
    with pytest.raises(ConfigError, match="give both windows"):
        make_verdict(None, {"early": [1.0, 2.0]})
    with pytest.raises(ConfigError, match="threshold"):
        make_verdict(None, {"threshold": -1.0})
    with pytest.raises(ConfigError, match="0 <= t0 < t1"):
        make_verdict(None, {"early": [2.0, 1.0], "late": [3.0, 4.0]})


def test_color_scale_and_diverged_markers(tmp_path: Path) -> None:
    assert color_norm(np.array([[1.0, 2.0], [5.0, np.nan]])) is None  # within a decade: linear
    log = color_norm(np.array([[1e-3, 1.0], [10.0, np.inf]]))
    assert type(log).__name__ == "LogNorm" and (log.vmin, log.vmax) == (1e-3, 10.0)
    sym = color_norm(np.array([[-1e-3, 0.0], [50.0, 2.0]]))
    assert type(sym).__name__ == "SymLogNorm" and sym.linthresh == 1e-3
    # a real 2-D sweep with one diverging point (|q| bound 1e-6 m) and a growing metric
    base = tmp_path / "base.toml"
    base.write_text(dump_toml(scenario_dict(scenario={"duration": 0.3})))
    res = run_sweep(base, {"limits.max_abs_q": [1000.0, 1e-6], "controller.K": [1.0, 1000.0]},
                    jobs=1)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    before = set(plt.get_fignums())
    path = plot_heatmap(res, tmp_path / "map.png", metric="max_abs_tau_slave")
    assert path.stat().st_size > 10_000 and set(plt.get_fignums()) == before  # closed
    diverged = [r for r in res.rows if r["status"] == "diverged"]
    assert len(diverged) == 2
    from teleop_sim.apps.sweep_plot import _mark_points

    fig, ax = plt.subplots()
    (h,) = _mark_points(ax, res, np.array([1000.0, 1e-6]), np.array([1.0, 1000.0]))
    assert h.get_label() == "diverged" and list(h.get_xdata()) == [1e-6, 1e-6]
    plt.close(fig)
