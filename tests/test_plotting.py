"""Paper-style figures: files, pixel sizes, axes and plotted data (no pixel comparison)."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

import teleop_sim
from teleop_sim.apps.cli import main
from teleop_sim.apps.plotting import (
    DPI,
    SIZES,
    PlotError,
    is_task_run,
    load_run,
    make_figures,
    marker_indices,
    marker_step,
    plot_run,
)
from teleop_sim.core.scenario import dump_toml
from teleop_sim.engine.store import H5Sink

from .conftest import scenario_dict

DT = 1e-3


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the PNG IHDR chunk."""
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def _write_run(folder: Path, arrays: dict[str, np.ndarray], scenario: dict | None,
               name: str) -> Path:
    folder.mkdir(parents=True)
    sink = H5Sink(folder / "record.h5", chunk_ticks=len(arrays["t"]), attrs={})
    sink.append(arrays, {})
    sink.close(geometry_rows=0, attrs={"ticks": len(arrays["t"])})
    (folder / "metrics.json").write_text(json.dumps({"scenario": name, "completed": True,
                                                     "diverged": False}))
    if scenario is not None:
        (folder / "scenario.toml").write_text(dump_toml(scenario))
    return folder


def _common(n: int, dof: int) -> dict[str, np.ndarray]:
    t = np.arange(n) * DT
    delay = np.full(n, 0.05)
    lost = np.zeros(n)
    lost[100:110] = 1.0  # ten lost packets: NaN delay, marked at 0 ms
    delay[lost > 0] = np.nan
    return {
        "t": t,
        "master.tau": np.column_stack([np.sin((j + 1) * t) for j in range(dof)]),
        "slave.tau": np.column_stack([np.cos((j + 1) * t) for j in range(dof)]),
        "channel.fwd_delay": delay, "channel.bwd_delay": np.full(n, 0.07),
        "channel.fwd_lost": lost, "channel.bwd_lost": np.zeros(n),
        "channel.fwd_age": np.full(n, 0.05), "channel.bwd_age": np.full(n, 0.07),
    }


@pytest.fixture
def run_1dof(tmp_path) -> Path:
    n = 3000
    a = _common(n, 1)
    t = a["t"]
    a.update({
        "master.q": np.sin(t)[:, None], "slave.q": np.sin(t - 0.1)[:, None],
        "master.x": np.column_stack([np.sin(t) + 0.03, np.zeros(n)]),
        "slave.x": np.column_stack([np.sin(t - 0.1) + 0.03, np.zeros(n)]),
        "master.f_joint": (1.0 * (t > 0.5))[:, None], "slave.f_joint": (0.5 * (t > 1))[:, None],
    })
    return _write_run(tmp_path / "one", a, scenario_dict(), "one")


@pytest.fixture
def run_task(tmp_path) -> Path:
    n = 12001  # 0 .. 12 s
    a = _common(n, 2)
    t = a["t"]
    xm = np.column_stack([0.5 - 0.03 * t, 0.1 + 0.3 * (1 - np.exp(-t))])
    a.update({
        "master.q": np.column_stack([t, -t]), "slave.q": np.column_stack([t, -t]) * 0.9,
        "master.x": xm, "slave.x": xm + 0.01,
        "master.f": np.column_stack([np.sin(t), np.cos(t)]),
        "slave.f": np.column_stack([np.cos(t), np.sin(t)]),
    })
    data = scenario_dict(master={"arm": "planar_kyoto", "params": {}, "lock": ["wrist"]},
                         slave={"arm": "planar_kyoto", "params": {}, "lock": ["wrist"]})
    return _write_run(tmp_path / "task", a, data, "task")


def _lines(ax) -> list[np.ndarray]:
    return [np.asarray(line.get_ydata(), dtype=float) for line in ax.lines]


def test_one_dof_figures(run_1dof, tmp_path) -> None:
    run = load_run(run_1dof)
    assert run.joint_units == ["m"]  # linear_1dof's slide joint, from scenario.toml
    assert not is_task_run(run)
    figs = make_figures(run)
    assert set(figs) == {"time_response", "motor_command", "channel"}
    pos, force = figs["time_response"].axes
    assert pos.get_ylabel() == "position (m)" and force.get_ylabel() == "force (N)"
    assert force.get_xlabel() == "time (s)"
    npz = teleop_sim.load_run(run_1dof).arrays
    ys = _lines(pos)
    np.testing.assert_array_equal(ys[0], npz["master.q"][:, 0])
    np.testing.assert_array_equal(ys[1], npz["slave.q"][:, 0])
    np.testing.assert_array_equal(_lines(force)[1], npz["slave.f_joint"][:, 0])
    np.testing.assert_array_equal(pos.lines[0].get_xdata(), npz["t"])
    (tau,) = figs["motor_command"].axes
    assert tau.get_ylabel() == "τ1 (N)"
    delay_ax, _age_ax = figs["channel"].axes
    lost = [ln for ln in delay_ax.lines if ln.get_label().startswith("lost")]
    assert len(lost) == 1 and len(lost[0].get_xdata()) == 10  # the ten lost packets
    np.testing.assert_array_equal(_lines(delay_ax)[0][:100], np.full(100, 50.0))  # ms


def test_plot_command_writes_pngs_of_the_declared_size(run_1dof, tmp_path, capsys) -> None:
    out = tmp_path / "figs"
    assert main(["plot", str(run_1dof), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    files = sorted(out.glob("*.png"))
    assert sorted(map(str, files)) == sorted(printed)
    assert {f.stem for f in files} == {"time_response", "motor_command", "channel"}
    for f in files:
        w, h = SIZES[f.stem]
        assert _png_size(f) == (round(w * DPI), round(h * DPI))
        assert f.stat().st_size > 10_000  # a drawn figure, not an empty canvas (~3 kB)


def test_task_run_has_tip_trajectory_with_time_circles(run_task, tmp_path) -> None:
    run = load_run(run_task)
    assert run.joint_units == ["rad", "rad"]
    assert is_task_run(run)
    figs = make_figures(run)
    assert "tip_trajectory" in figs
    (ax,) = figs["tip_trajectory"].axes
    assert ax.get_xlabel().startswith("x (m)") and ax.get_ylabel().startswith("y (m)")
    npz = teleop_sim.load_run(run_task).arrays
    # 12 s with ≤ 12 circles: a 2 s step → circles at 0, 2, ..., 12 s
    idx = np.arange(0, 12001, 2000)
    circles = [ln for ln in ax.lines if ln.get_marker() == "o"]
    assert len(circles) == 2
    np.testing.assert_array_equal(circles[0].get_xdata(), npz["master.x"][idx, 0])
    np.testing.assert_array_equal(circles[1].get_ydata(), npz["slave.x"][idx, 1])
    labels = [a.get_text() for a in ax.texts]
    assert labels == ["0", "2", "4", "6", "8", "10", "12"] * 2
    grid = figs["time_response"].axes
    assert [a.get_ylabel() for a in grid] == ["tip x (m)", "tip y (m)", "force x (N)",
                                              "force y (N)"]
    np.testing.assert_array_equal(_lines(grid[1])[0], npz["master.x"][:, 1])
    taus = figs["motor_command"].axes
    assert [a.get_ylabel() for a in taus] == ["τ1 (N·m)", "τ2 (N·m)"]
    written = plot_run(run_task, tmp_path / "f")
    path = next(p for p in written if p.stem == "tip_trajectory")
    assert _png_size(path) == (700, 700)


def test_marker_step_and_indices() -> None:
    assert marker_step(12.0) == 2.0  # 12/11 s → next 1-2-5 value
    assert marker_step(40.0) == 5.0
    assert marker_step(1.0) == pytest.approx(0.1)
    assert marker_step(11.0) == 1.0  # exactly 12 circles: 0..11 s
    t = np.arange(5001) * DT
    np.testing.assert_array_equal(marker_indices(t, 1.0), [0, 1000, 2000, 3000, 4000, 5000])


def test_plot_of_a_real_run(tmp_path) -> None:
    scenario = tmp_path / "plot_real.toml"
    scenario.write_text(dump_toml(scenario_dict(scenario={"name": "plot_real",
                                                          "duration": 0.5})))
    assert main(["run", str(scenario), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    run_dir = tmp_path / "o" / "plot_real"
    assert main(["plot", str(run_dir)]) == 0
    assert {p.name for p in run_dir.glob("*.png")} == {"time_response.png",
                                                       "motor_command.png", "channel.png",
                                                       "energy.png"}


def test_missing_or_bad_run_folder(tmp_path, capsys) -> None:
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    assert "no record.h5" in capsys.readouterr().err
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "record.h5").write_bytes(b"not an HDF5 file")
    with pytest.raises(PlotError, match="cannot be read"):
        load_run(bad)


def _energy_run(tmp_path: Path, controller: dict, name: str) -> Path:
    """A 1.5 s 1-DOF run pushing a held spring through T1 = 0.05 s, T2 = 0.1 s."""
    data = scenario_dict(scenario={"name": name, "duration": 1.5},
                         channel={"forward": {"kind": "constant", "delay": 0.05},
                                  "backward": {"kind": "constant", "delay": 0.1}},
                         slave={"environment": {"kind": "grasped_object", "mass": 0.5,
                                                "damping": 0.5, "stiffness": 20.0}})
    data["controller"] = controller
    path = tmp_path / f"{name}.toml"
    path.write_text(dump_toml(data))
    main(["run", str(path), "--out", str(tmp_path), "--quiet"])
    return tmp_path / name


def test_energy_figure_of_a_wave_run(tmp_path) -> None:
    """Panel (a): E_op, E_env, E = E_op − E_env; panel (b): the wave channel's stored energy,
    which equals the energy of the waves in flight, Σ (u_m² over the last T1 + v_s² over the
    last T2)/2 Δt (exact algebra of the transform; 1e-12 J: rounding of ~1500 products)."""
    run = load_run(_energy_run(tmp_path, {"kind": "wave_variables", "b": 5.0, "K_s": 100.0,
                                          "B_s": 20.0, "B_m": 1.0}, "wave"))
    fig = make_figures(run)["energy"]
    ax_a, ax_b = fig.axes
    e_op, e_env, e_two = (np.asarray(ln.get_ydata()) for ln in ax_a.lines[:3])
    np.testing.assert_allclose(e_two, e_op - e_env, rtol=0, atol=1e-15)
    assert e_two[-1] == pytest.approx(run.metrics["two_port_energy"], rel=1e-12)
    assert e_op[-1] == pytest.approx(run.metrics["operator_energy"], rel=1e-12)
    stored = np.asarray(ax_b.lines[0].get_ydata())
    um, vs = run.col("master.ctrl.u")[:, 0], run.col("slave.ctrl.v")[:, 0]
    c_u = np.concatenate([[0.0], np.cumsum(um**2)])
    c_v = np.concatenate([[0.0], np.cumsum(vs**2)])
    k = np.arange(stored.size)
    flight = 0.5 * DT * ((c_u[k + 1] - c_u[np.maximum(k + 1 - 50, 0)])
                         + (c_v[k + 1] - c_v[np.maximum(k + 1 - 100, 0)]))
    np.testing.assert_allclose(stored, flight, rtol=0, atol=1e-12)
    assert stored.max() > 1e-3  # energy really went through the channel


def test_energy_figure_of_a_tdpa_run(tmp_path) -> None:
    run = load_run(_energy_run(tmp_path, {"kind": "tdpa", "inner": {"kind": "pd", "K": 10.0,
                                                                    "D1": 0.0, "D2": 0.0}},
                               "tdpa"))
    fig = make_figures(run)["energy"]
    _, ax_w, ax_beta = fig.axes
    assert ax_beta.get_ylabel().startswith("β")
    for i, side in enumerate(("master", "slave")):
        np.testing.assert_array_equal(ax_w.lines[i].get_ydata(),
                                      run.col(f"{side}.ctrl.tdpa_W")[:, 0])
        np.testing.assert_array_equal(ax_beta.lines[i].get_ydata(),
                                      run.col(f"{side}.ctrl.tdpa_beta")[:, 0])
    path = plot_run(run.folder, tmp_path / "figs")
    energy = next(p for p in path if p.stem == "energy")
    assert _png_size(energy) == (round(SIZES["energy"][0] * DPI), round(SIZES["energy"][1] * DPI))
