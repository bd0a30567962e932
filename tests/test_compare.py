"""``teleop-sim compare``: figures and table of three shipped runs, the plotted errors and energy
against the runs' own metrics, labels, bad input."""

from __future__ import annotations

import csv
import io
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest

import teleop_sim
from teleop_sim.apps.cli import main
from teleop_sim.apps.compare import SIZES, compare_runs, make_figures, read_runs
from teleop_sim.apps.plotting import DPI
from teleop_sim.core.scenario import dump_toml
from teleop_sim.engine.store import H5Sink

from .conftest import scenario_dict

SHIPPED = ("yokokohji_fig8_case1", "yokokohji_fig8_case2", "yokokohji_fig8_case3")


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def shipped_runs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Yokokohji Fig. 8's three schemes (3 s each, ~2 s for all three)."""
    out = tmp_path_factory.mktemp("runs")
    for name in SHIPPED:
        assert main(["run", name, "--out", str(out), "--quiet", "--rerun", "off"]) == 0
    return [out / name for name in SHIPPED]


@pytest.fixture(scope="module")
def delayed_runs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Two 1 s runs of the 1-DOF base with T1 = 0.05 s, T2 = 0.08 s and different gains."""
    out = tmp_path_factory.mktemp("delayed")
    folders = []
    for k in (10.0, 40.0):
        data = scenario_dict(scenario={"name": f"pd_K{k:g}"},
                             channel={"forward": {"kind": "constant", "delay": 0.05},
                                      "backward": {"kind": "constant", "delay": 0.08}},
                             slave={"environment": {"kind": "grasped_object", "mass": 0.0,
                                                    "damping": 0.0, "stiffness": 30.0}})
        data["controller"]["K"] = k
        path = out / f"pd_K{k:g}.toml"
        path.write_text(dump_toml(data))
        assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
        folders.append(out / f"pd_K{k:g}")
    return folders


def test_compare_writes_figures_and_table_of_three_shipped_runs(shipped_runs, tmp_path,
                                                                capsys) -> None:
    out = tmp_path / "cmp"
    assert main(["compare", *map(str, shipped_runs), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for stem, (w, h) in SIZES.items():
        png = out / f"{stem}.png"
        assert _png_size(png) == (round(w * DPI), round(h * DPI))
        assert png.stat().st_size > 20_000  # drawn, not an empty canvas
        assert str(png) in printed
    rows = list(csv.DictReader(io.StringIO((out / "metrics.csv").read_text())))
    assert [r["run"] for r in rows] == list(SHIPPED)
    for row, folder in zip(rows, shipped_runs, strict=True):
        metrics = json.loads((folder / "metrics.json").read_text())["metrics"]
        assert row["controller"] == "yokokohji" and row["diverged"] == "false"
        for name, value in metrics.items():
            if name == "diverged":  # the run-info column carries it
                continue
            # repr in the CSV: the exact metric bits; null (NaN) as an empty cell
            assert (row[name] == "") if value is None else float(row[name]) == value, name
    md = (out / "metrics.md").read_text().splitlines()
    assert md[0] == "| | " + " | ".join(SHIPPED) + " |"
    assert any(line.startswith("| `max_abs_tau_master` |") for line in md)
    assert len(md) == 2 + len(rows[0]) - 2  # header, rule, one line per column but run/folder
    # the Python API returns the same table
    api = compare_runs(shipped_runs)
    assert [r["run"] for r in api] == list(SHIPPED)
    assert api[1]["max_abs_tau_slave"] == float(rows[1]["max_abs_tau_slave"])


def test_overlay_lines_are_the_runs_signals(shipped_runs) -> None:
    runs = read_runs(shipped_runs)
    figs = make_figures(runs)
    (ax,) = figs["compare_positions"].axes
    lines = {ln.get_label(): ln for ln in ax.lines}
    for folder, name in zip(shipped_runs, SHIPPED, strict=True):
        npz = teleop_sim.load_run(folder).arrays
        np.testing.assert_array_equal(lines[f"{name} [yokokohji] master"].get_ydata(),
                                      npz["master.q"][:, 0])
        np.testing.assert_array_equal(lines[f"{name} [yokokohji] slave"].get_ydata(),
                                      npz["slave.q"][:, 0])
    (ax_f,) = figs["compare_forces"].axes
    first = teleop_sim.load_run(shipped_runs[0]).arrays
    np.testing.assert_array_equal(ax_f.lines[1].get_ydata(), first["slave.f_joint"][:, 0])
    # legend entries: one per run and side, from the scenario names
    texts = [t.get_text() for t in figs["compare_positions"].legends[0].get_texts()]
    assert texts == [f"{n} [yokokohji] {s}" for n in SHIPPED for s in ("master", "slave")]


def test_plotted_errors_and_energy_are_the_metrics(delayed_runs) -> None:
    """The error and energy curves are the signals behind the metrics: their RMS / final values
    reproduce rms_position_error, force_tracking_rms and two_port_energy (tolerance 1e-12
    relative: the same sums, accumulated in a different order)."""
    runs = read_runs(delayed_runs)
    figs = make_figures(runs)
    ax_p, ax_f = figs["compare_errors"].axes
    ax_e = figs["compare_energy"].axes[0]
    for i, r in enumerate(runs):
        m = r.metrics
        assert m["T1_nominal"] == 0.05 and m["T2_nominal"] == 0.08
        e = np.asarray(ax_p.lines[i].get_ydata())
        # independent: the master position 50 ticks earlier (q_m(0) before) minus q_s
        qm, qs = r.arrays["master.q"][:, 0], r.arrays["slave.q"][:, 0]
        np.testing.assert_array_equal(e[50:], qm[:-50] - qs[50:])
        np.testing.assert_array_equal(e[:50], qm[0] - qs[:50])
        assert math.sqrt(np.mean(e**2)) == pytest.approx(m["rms_position_error"], rel=1e-12)
        ef = np.asarray(ax_f.lines[i].get_ydata())
        assert math.sqrt(np.mean(ef**2)) == pytest.approx(m["force_tracking_rms"], rel=1e-12)
        energy = np.asarray(ax_e.lines[i].get_ydata())
        assert energy[-1] == pytest.approx(m["two_port_energy"], rel=1e-12)
        assert energy.min() == pytest.approx(m["two_port_energy_min"], rel=1e-12, abs=1e-15)
    assert ax_p.lines[0].get_ydata()[-1] != ax_p.lines[1].get_ydata()[-1]  # runs differ


def test_duplicate_scenario_names_get_distinct_labels(delayed_runs, tmp_path) -> None:
    copy = tmp_path / "again"
    copy.mkdir()
    for f in delayed_runs[0].iterdir():
        (copy / f.name).write_bytes(f.read_bytes())
    rows = compare_runs([delayed_runs[0], copy])
    assert [r["run"] for r in rows] == ["pd_K10 (pd_K10)", "pd_K10 (again)"]
    assert rows[0]["scenario"] == rows[1]["scenario"] == "pd_K10"


def test_compare_bad_input(tmp_path, capsys) -> None:
    assert main(["compare", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "missing: no record.h5 found" in err and "Traceback" not in err
    bad = tmp_path / "bad"
    bad.mkdir()
    sink = H5Sink(bad / "record.h5", chunk_ticks=3, attrs={})
    sink.append({"t": np.arange(3) * 1e-3}, {})
    sink.close(geometry_rows=0, attrs={"ticks": 3})
    (bad / "metrics.json").write_text("[1, 2]")
    assert main(["compare", str(bad)]) == 2
    assert "metrics.json: expected a JSON object, found list" in capsys.readouterr().err
