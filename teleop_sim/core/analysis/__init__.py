"""Frequency-domain analysis of linear 1-DOF teleoperators (pure numpy, exact delays e^{−sT}).

Build a model from a family's plain parameters, then test it::

    from teleop_sim.core.analysis import imaida_pd, analyze_linear, frequency_grid, llewellyn
    model = imaida_pd(m_m=1, m_s=1, K=10, D1=0.02, D2=1.0, T=0.05)
    H = model.hybrid(frequency_grid())            # (N, 2, 2), Imaida eqs. (27)-(30)
    analyze_linear(model)["h11_dc"]               # 1.04, Imaida Sec. 3.1

Modules: :mod:`.twoport` (matrices and conversions), :mod:`.stability` (Llewellyn, Cho & Park's
f*, passivity), :mod:`.imaida`, :mod:`.cho_park`, :mod:`.delgado`, :mod:`.yokokohji` (family
builders and each paper's own tests), :mod:`.maneuverability` (J_p, J_f), :mod:`.report`
(``analyze_linear``, ``format_report``). The scenario → model map is
:mod:`teleop_sim.engine.linear_model`; the figure writers are :mod:`teleop_sim.apps.figures`.
"""

from teleop_sim.core.analysis.cho_park import (
    TABLE2_COMMON,
    TABLE2_RTT,
    TABLE2_STABLE,
    TABLE2_UNSTABLE,
    cho_park,
    cho_park_condition_10,
    cho_park_hybrid,
)
from teleop_sim.core.analysis.delgado import (
    SCHEMES as DELGADO_SCHEMES,
)
from teleop_sim.core.analysis.delgado import (
    MuResult,
    closed_loop_spectral_radius,
    delgado_4c,
    delgado_characteristic_polynomial,
    delgado_G,
    delgado_gamma_min,
    delgado_gamma_min_map,
    delgado_mu_test,
    delgado_poles,
    delgado_scheme,
    delgado_scheme_gains,
    kao_rantzer_phi,
)
from teleop_sim.core.analysis.imaida import (
    imaida_condition_15,
    imaida_condition_16,
    imaida_condition_24,
    imaida_gains_symmetric,
    imaida_h11_dc,
    imaida_hybrid_limits,
    imaida_is_symmetric,
    imaida_min_D1,
    imaida_min_D1_model,
    imaida_pd,
    imaida_rhs_24,
    imaida_satisfies_24,
    imaida_sup_rhs_24,
)
from teleop_sim.core.analysis.maneuverability import (
    T_LAG_DEFAULT,
    W_MAX_DEFAULT,
    maneuverability_indices,
    terminated_responses,
    transparency_deviation,
)
from teleop_sim.core.analysis.model import FAMILIES, LinearTeleoperator
from teleop_sim.core.analysis.report import analyze_linear, format_report
from teleop_sim.core.analysis.stability import (
    FStarResult,
    LlewellynResult,
    bounded_hybrid,
    fstar,
    is_passive,
    llewellyn,
    llewellyn_model,
    scattering_singular_values,
)
from teleop_sim.core.analysis.twoport import (
    REPRESENTATIONS,
    Impedance,
    TwoPort,
    convert,
    frequency_grid,
)
from teleop_sim.core.analysis.yokokohji import (
    GAIN_NAMES as YOKOKOHJI_GAIN_NAMES,
)
from teleop_sim.core.analysis.yokokohji import (
    PRESETS as YOKOKOHJI_PRESETS,
)
from teleop_sim.core.analysis.yokokohji import (
    intervening_singular_values,
    yokokohji,
    yokokohji_characteristic_polynomial,
    yokokohji_network,
    yokokohji_preset,
    yokokohji_scattering,
    yokokohji_scheme,
)

__all__ = [
    "DELGADO_SCHEMES",
    "FAMILIES",
    "REPRESENTATIONS",
    "TABLE2_COMMON",
    "TABLE2_RTT",
    "TABLE2_STABLE",
    "TABLE2_UNSTABLE",
    "T_LAG_DEFAULT",
    "W_MAX_DEFAULT",
    "YOKOKOHJI_GAIN_NAMES",
    "YOKOKOHJI_PRESETS",
    "FStarResult",
    "Impedance",
    "LinearTeleoperator",
    "LlewellynResult",
    "MuResult",
    "TwoPort",
    "analyze_linear",
    "bounded_hybrid",
    "cho_park",
    "cho_park_condition_10",
    "cho_park_hybrid",
    "closed_loop_spectral_radius",
    "convert",
    "delgado_4c",
    "delgado_G",
    "delgado_characteristic_polynomial",
    "delgado_gamma_min",
    "delgado_gamma_min_map",
    "delgado_mu_test",
    "delgado_poles",
    "delgado_scheme",
    "delgado_scheme_gains",
    "format_report",
    "frequency_grid",
    "fstar",
    "imaida_condition_15",
    "imaida_condition_16",
    "imaida_condition_24",
    "imaida_gains_symmetric",
    "imaida_h11_dc",
    "imaida_hybrid_limits",
    "imaida_is_symmetric",
    "imaida_min_D1",
    "imaida_min_D1_model",
    "imaida_pd",
    "imaida_rhs_24",
    "imaida_satisfies_24",
    "imaida_sup_rhs_24",
    "intervening_singular_values",
    "is_passive",
    "kao_rantzer_phi",
    "llewellyn",
    "llewellyn_model",
    "maneuverability_indices",
    "scattering_singular_values",
    "terminated_responses",
    "transparency_deviation",
    "yokokohji",
    "yokokohji_characteristic_polynomial",
    "yokokohji_network",
    "yokokohji_preset",
    "yokokohji_scattering",
    "yokokohji_scheme",
]
