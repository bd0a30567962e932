"""Figure writers: each produces a non-empty PNG with the expected number of axes (no pixels)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from teleop_sim.apps.figures import (
    figure_bode_hg,
    figure_cho_fstar,
    figure_delgado_gamma_map,
    figure_delgado_mu,
    figure_imaida_condition,
    figure_maneuverability,
    plot_bode_hg,
    write_figures,
)
from teleop_sim.core.analysis import (
    TABLE2_COMMON,
    TABLE2_STABLE,
    TABLE2_UNSTABLE,
    Impedance,
    cho_park,
    delgado_scheme,
    imaida_pd,
    yokokohji_scheme,
)
from teleop_sim.core.errors import ConfigError

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
W = np.geomspace(1e-2, 1e2, 120)  # small grids keep these tests fast; content is not checked
TYPE_A = imaida_pd(m_m=1, m_s=1, K=10, D1=0.5, T=0.05, label="Type A")
TYPE_B = imaida_pd(m_m=1, m_s=1, K=10, D1=0.02, D2=1.0, T=0.05, label="Type B")


def _is_png(path: Path) -> bool:
    # a 100-dpi figure with axes, ticks and lines is tens of kB; 5 kB rules out a blank canvas
    return path.is_file() and path.read_bytes()[:8] == PNG_MAGIC and path.stat().st_size > 5000


def test_bode_hg_two_controllers(tmp_path):
    fig = figure_bode_hg([TYPE_A, TYPE_B], W)
    assert len(fig.axes) == 16  # |h|, ∠h, |g|, ∠g for 11, 12, 21, 22 (Imaida Fig. 6)
    assert len(fig.axes[0].lines) == 2  # one line per controller
    assert _is_png(plot_bode_hg([TYPE_A, TYPE_B], tmp_path / "bode.png", W))


def test_imaida_condition_figure():
    fig = figure_imaida_condition(10.0, 0.05, design=(0.02, 1.0), w=np.linspace(0.1, 200, 300))
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) >= 5  # Fig. 4: five D2 values
    assert len(figure_imaida_condition(10.0, 0.05).axes) == 1


def test_cho_fstar_figure():
    models = [cho_park(**TABLE2_COMMON, **st, T1=0.75, T2=0.75)
              for st in (TABLE2_UNSTABLE, TABLE2_STABLE)]
    zmax = Impedance(0, 6.75, 22.5)
    fig = figure_cho_fstar(models, zmax.scaled(0.1), zmax, Impedance(0, 0, 1e6), W)
    assert len(fig.axes) == 2
    assert len(fig.axes[0].get_legend().get_texts()) == 2  # two parameter sets (Fig. 5)


def test_maneuverability_figure():
    plant = dict(m_m=6.0, b_m=0.1, m_s=6.0, b_s=0.1)
    models = [yokokohji_scheme(n, **plant) for n in ("position_servo", "force_reflecting_servo")]
    loads = {"free": "free", "object 2": Impedance(3, 1, 50), "rigid": "rigid"}
    idx = {m.label: {n: (1.0, 2.0) for n in loads} for m in models}  # skip the integrals
    fig = figure_maneuverability(models, Impedance(2, 2, 10), loads, indices=idx)
    assert len(fig.axes) == 2
    assert len(fig.axes[0].patches) == len(models) * len(loads)


def test_delgado_figures():
    m = delgado_scheme("gamma-4C", K=0.1, M_m=0.001, B_m=0.02, gamma=12)
    assert len(figure_delgado_mu(m, [(0.5, 0.45), (0.05, 0.1)]).axes) == 1
    hs, ds = np.array([0.1, 0.5]), np.array([0.0, 0.45])
    fig = figure_delgado_gamma_map(hs, ds, np.array([[4.0, 4.0], [11.2, 11.2]]))
    assert len(fig.axes) == 2  # map + colour bar
    with pytest.raises(ConfigError, match="expected \\(2, 2\\)"):
        figure_delgado_gamma_map(hs, ds, np.ones((3, 2)))


def test_write_figures_pd(tmp_path):
    paths = write_figures(TYPE_B, tmp_path / "out", compare=[TYPE_A], w=W)
    assert [p.name for p in paths] == ["bode_hg.png", "imaida_condition.png"]
    assert all(_is_png(p) for p in paths)


def test_write_figures_delgado(tmp_path):
    m = delgado_scheme("gamma-4C", K=0.1, M_m=0.001, B_m=0.02, gamma=12)
    paths = write_figures(m, tmp_path, h_max=0.5, d=0.45, gamma_map_size=2, w=W)
    assert {p.name for p in paths} == {"bode_hg.png", "delgado_mu.png", "delgado_gamma_min.png"}
    assert all(_is_png(p) for p in paths)


def test_figures_reject_empty_input():
    with pytest.raises(ConfigError, match="at least one model"):
        figure_bode_hg([])
    with pytest.raises(ConfigError, match="at least one"):
        figure_delgado_mu(delgado_scheme("PE", K=0.1, M_m=0.001, B_m=0.02), [])
