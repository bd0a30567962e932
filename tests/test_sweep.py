"""Parameter sweeps: grid parsing, rows, equality with single runs, failures, Dask, Ctrl-C, the
stability map against Imaida & Senda's (24) and the characteristic roots of the delayed PD."""

from __future__ import annotations

import cmath
import csv
import io
import json
import math
import multiprocessing
from pathlib import Path

import pytest

from teleop_sim.apps.cli import main
from teleop_sim.apps.sweep import GridAxis, parse_grid, run_sweep, toml_value
from teleop_sim.apps.sweep_plot import imaida_boundary, imaida_boundary_params, plot_heatmap
from teleop_sim.core.errors import ConfigError
from teleop_sim.core.scenario import dump_toml, load_scenario
from teleop_sim.engine.system import run

from .conftest import scenario_dict

TIMING_COLUMNS = {"wall_time_s", "loop_time_s"}


@pytest.fixture
def base_file(tmp_path: Path) -> Path:
    """The 1-DOF base scenario (1 s simulated) as a TOML file."""
    path = tmp_path / "base.toml"
    path.write_text(dump_toml(scenario_dict()))
    return path


def same(a: object, b: object) -> bool:
    """Exact equality, NaN equal to NaN (bit-identical metrics)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def without_timing(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in TIMING_COLUMNS}


def rows_equal(r1: list[dict], r2: list[dict]) -> bool:
    if len(r1) != len(r2):
        return False
    for a, b in zip(r1, r2, strict=True):
        a, b = without_timing(a), without_timing(b)
        if a.keys() != b.keys() or not all(same(a[k], b[k]) for k in a):
            return False
    return True


# --------------------------------------------------------------------------------------------
# grid parsing


def test_parse_grid_lists_and_ranges() -> None:
    assert parse_grid("controller.K=5,10,20.5") == GridAxis("controller.K", (5, 10, 20.5))
    # floats are rounded to 12 significant digits: 0.05 exactly, not 0.05000000000000001
    assert parse_grid("controller.D1=0:0.6:13").values[1] == 0.05
    assert parse_grid("controller.D1=0:0.6:13").values[-1] == 0.6
    assert parse_grid("scenario.seed=0:8:5").values == (0, 2, 4, 6, 8)  # integer steps stay int
    assert parse_grid("a.b=1:2:1").values == (1,)
    axis = parse_grid('master.q0=[0.0, 1.0],[2.0, 3.0]')  # commas inside arrays do not split
    assert axis.values == ([0.0, 1.0], [2.0, 3.0])
    assert parse_grid('channel.timing="packet","theory"').values == ("packet", "theory")


@pytest.mark.parametrize("text", ["controller.K", "=1,2", "controller.K=", "a..b=1",
                                  "controller.K=0:1:0", "controller.K=0:1:2.5", "a.b=1,,2"])
def test_parse_grid_rejects(text: str) -> None:
    with pytest.raises(ConfigError):
        parse_grid(text)


@pytest.mark.parametrize("value", [0.1, 1e-05, 3, True, "packet", [1.0, 2], {"kind": "x"},
                                   math.inf])
def test_toml_value_round_trips(value: object) -> None:
    axis = parse_grid(f"a.b={toml_value(value)}")
    assert axis.values == (value,)


# --------------------------------------------------------------------------------------------
# running


@pytest.mark.parametrize("jobs", [1, 2])
def test_3x3_grid_equals_single_runs(base_file: Path, jobs: int) -> None:
    grid = ["controller.K=5,10,20", "controller.D1=0.5:1.5:3"]
    res = run_sweep(base_file, grid, fixed=["controller.D2=0.25"], jobs=jobs)
    assert len(res.rows) == 9 and res.n_points == 9 and not res.interrupted
    expected = [(k, d1) for k in (5, 10, 20) for d1 in (0.5, 1.0, 1.5)]
    assert [(r["controller.K"], r["controller.D1"]) for r in res.rows] == expected
    assert [r["index"] for r in res.rows] == list(range(9))
    for row, (k, d1) in zip(res.rows, expected, strict=True):
        single = run(load_scenario(base_file, ["controller.D2=0.25", f"controller.K={k}",
                                               f"controller.D1={d1}"]))
        assert row["status"] == "ok" and row["diverged"] is False
        metrics = {name[len("metrics."):]: v for name, v in row.items()
                   if name.startswith("metrics.")}
        assert metrics.keys() == single.metrics.keys()
        # same process or a forked worker: the same bits
        assert all(same(metrics[n], float(single.metrics[n])) for n in metrics), (k, d1)


def test_diverging_and_failing_points_are_recorded(base_file: Path) -> None:
    # |q| > 1e-6 m is reached as soon as the push starts (t = 0.1 s): a divergence by the
    # [limits] rule; K = -1 is rejected by the PD schema: an error row. Neither stops the sweep.
    res = run_sweep(base_file, {"limits.max_abs_q": [1000.0, 1e-6], "controller.K": [10.0, -1.0]},
                    jobs=2)
    by = {(r["limits.max_abs_q"], r["controller.K"]): r for r in res.rows}
    assert len(res.rows) == 4
    assert by[(1000.0, 10.0)]["status"] == "ok" and by[(1000.0, 10.0)]["completed"] is True
    div = by[(1e-6, 10.0)]
    assert div["status"] == "diverged" and div["diverged"] is True and div["stable"] is False
    assert "exceeded" in div["message"] and div["sim_time_s"] < 1.0
    assert div["growth_ratio"] == math.inf
    for key in ((1000.0, -1.0), (1e-6, -1.0)):
        err = by[key]
        assert err["status"] == "error" and "controller.K': found -1.0" in err["message"]
        assert err["stable"] is None and err["diverged"] is None
    counts = res.counts()
    assert {k: counts[k] for k in ("points", "done", "ok", "diverged", "error")} == {
        "points": 4, "done": 4, "ok": 1, "diverged": 1, "error": 2}
    # the push of this base scenario lasts into the second quarter, so its verdict is not
    # a free-response one; only that every run point got a verdict is asserted
    assert counts["stable"] + counts["unstable"] == 2


def test_dask_local_cluster_gives_the_pool_table(base_file: Path) -> None:
    distributed = pytest.importorskip("distributed")
    grid = {"controller.K": [5.0, 20.0], "controller.D2": [0.0, 0.5]}
    pool = run_sweep(base_file, grid, jobs=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = run_sweep(base_file, grid, dask=client)
    assert res.backend.startswith("dask(")
    assert rows_equal(res.rows, pool.rows)


@pytest.mark.parametrize("jobs", [1, 2])
def test_ctrl_c_keeps_finished_points(base_file: Path, jobs: int) -> None:
    seen = []

    def stop_after_two(row: dict, done: int, total: int) -> None:
        seen.append(row["index"])
        if done == 2:
            raise KeyboardInterrupt

    res = run_sweep(base_file, ["controller.K=1:6:6"], jobs=jobs, on_row=stop_after_two)
    assert res.interrupted and res.n_points == 6
    assert sorted(r["index"] for r in res.rows) == sorted(seen) and len(res.rows) == 2
    assert all(r["status"] == "ok" for r in res.rows)
    for proc in multiprocessing.active_children():  # the pool's workers were stopped
        proc.join(timeout=5)
    assert not multiprocessing.active_children()
    summary = json.loads(res.to_json())
    assert summary["interrupted"] is True and summary["counts"]["done"] == 2


def test_csv_and_json_carry_every_value(base_file: Path) -> None:
    res = run_sweep(base_file, ["controller.K=5,10", "controller.D2=0,0.5"], jobs=1)
    table = list(csv.DictReader(io.StringIO(res.to_csv())))
    assert len(table) == 4
    cols = res.columns()
    assert cols[:3] == ["index", "controller.K", "controller.D2"]
    assert "metrics.rms_position_error" in cols and "wall_time_s" in cols
    for row, line in zip(res.rows, table, strict=True):
        assert int(line["index"]) == row["index"]
        assert float(line["controller.K"]) == row["controller.K"]
        assert line["diverged"] == "false" and line["status"] == "ok"
        # repr round-trips: the CSV holds the exact metric bits
        assert float(line["metrics.max_abs_tau_slave"]) == row["metrics.max_abs_tau_slave"]
    doc = json.loads(res.to_json())
    assert doc["grid"] == {"controller.K": [5, 10], "controller.D2": [0, 0.5]}
    assert len(doc["rows"]) == 4 and doc["counts"]["ok"] == 4
    # contact_overshoot is NaN without contact: JSON has no NaN, it is written as null
    assert doc["rows"][0]["metrics.contact_overshoot"] is None
    assert math.isnan(res.rows[0]["metrics.contact_overshoot"])


def test_grid_key_also_fixed_is_rejected(base_file: Path) -> None:
    with pytest.raises(ConfigError, match="both a grid axis and a fixed"):
        run_sweep(base_file, ["controller.K=1,2"], fixed=["controller.K=3"], jobs=1)


def test_cli_sweep_writes_results_and_heatmap(base_file: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code = main(["sweep", str(base_file), "--grid", "controller.D1=0.5,1.0",
                 "--grid", "controller.D2=0,0.5", "--out", str(out), "--jobs", "2"])
    assert code == 0
    folder = out / "test_1dof_sweep"
    for name in ("results.csv", "results.json", "heatmap.png"):
        assert (folder / name).stat().st_size > 0
    assert "4/4 points" in capsys.readouterr().out
    # a bad point value is recorded and gives exit 2; a metric heatmap is drawn too
    code = main(["sweep", str(base_file), "--grid", "controller.K=10,-1", "--grid",
                 "controller.D2=0,0.5", "--metric", "rms_position_error", "--out", str(out),
                 "--quiet", "--jobs", "1"])
    assert code == 2
    doc = json.loads((folder / "results.json").read_text())
    assert doc["counts"]["error"] == 2 and doc["counts"]["ok"] == 2
    # usage errors are exit 2 before anything runs
    assert main(["sweep", str(base_file), "--grid", "controller.K", "--quiet"]) == 2
    assert main(["sweep", str(base_file), "--grid", "controller.K=1", "--set", "nope.x=1",
                 "--quiet"]) == 2


# --------------------------------------------------------------------------------------------
# stability map (Imaida & Senda (24))


def _difference_mode_root(D1: float, K: float, T: float, s0: complex) -> complex:
    """Root of s² + D1 s + K + K e^{−sT} = 0 (m = 1, b = D2 = 0) by Newton from s0.

    The symmetric Type A system splits into x_m ± x_s; the difference mode x_m = −x_s obeys
    m s² + (b + D1) s + K + K e^{−sT} = 0 (Imaida's (12) with z11 = z22 and the loop closed
    through both delays).
    """
    s = s0
    for _ in range(100):
        f = s * s + D1 * s + K + K * cmath.exp(-s * T)
        df = 2 * s + D1 - K * T * cmath.exp(-s * T)
        step = f / df
        s -= step
        if abs(step) < 1e-14:
            break
    return s


def test_stability_map_scenario_has_the_paper_boundary() -> None:
    sc = load_scenario("imaida_stability_map")
    assert imaida_boundary_params(sc) == {"K": 10.0, "T": 0.05, "b": 0.0}
    # Imaida Fig. 4 / (18): D1 + b >= K T = 0.5 at D2 = 0; ≈ 0.0141 at D2 = 1 (their D1 = 0.02)
    d1 = imaida_boundary({"K": 10.0, "T": 0.05, "b": 0.0}, [0.0, 1.0])
    assert d1[0] == pytest.approx(0.5, abs=1e-9)  # the ω → 0 limit is exactly K T
    assert 0.0135 < d1[1] < 0.02
    # an asymmetric controller has no (24) boundary
    assert imaida_boundary_params(load_scenario("imaida_stability_map",
                                                ["controller.K_s=5.0"])) is None


def test_stability_verdicts_against_24_and_the_characteristic_root() -> None:
    points = {"controller.D1": [0.3, 0.55], "controller.D2": [0.0, 1.0]}
    res = run_sweep("imaida_stability_map", points, jobs=2)
    by = {(r["controller.D1"], r["controller.D2"]): r for r in res.rows}
    # (24) holds with margin at three points: sufficient for passive terminations → stable
    for key in ((0.55, 0.0), (0.3, 1.0), (0.55, 1.0)):
        assert by[key]["stable"] is True, (key, by[key]["growth_ratio"])
    # Type A below K T: the difference mode has a root σ + jω with σ > 0, so the free response
    # grows; with equal 4 s windows centred 8 s apart, G = e^{8σ} for one growing sinusoid
    root = _difference_mode_root(0.3, 10.0, 0.05, complex(0.0, 4.4))
    assert root.real > 0
    g = by[(0.3, 0.0)]["growth_ratio"]
    assert by[(0.3, 0.0)]["stable"] is False
    # tolerance 0.1 in ln G (σ within 0.0125 /s, 13 %): the sin² ripple of a 4 s window of a
    # 0.7 s-period oscillation and the decaying common mode (measured: ln G = 0.73, 8σ = 0.77)
    assert math.log(g) == pytest.approx(8.0 * root.real, abs=0.1)


def test_verdict_heatmap_draws_the_boundary(tmp_path: Path) -> None:
    res = run_sweep("imaida_stability_map", {"controller.D2": [0.0, 1.0],
                                             "controller.D1": [0.1, 0.6]},
                    fixed=["scenario.duration=0.2"], jobs=1)
    path = plot_heatmap(res, tmp_path / "map.png", scenario=load_scenario("imaida_stability_map"))
    assert path.stat().st_size > 10_000
    with pytest.raises(ConfigError, match="no such column"):
        plot_heatmap(res, tmp_path / "bad.png", metric="not_a_metric")
