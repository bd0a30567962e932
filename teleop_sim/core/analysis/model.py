"""The frequency-domain model of one linear 1-DOF teleoperator (controller + plant + delays).

Each controller family has a builder (``imaida_pd``, ``cho_park``, ``delgado_4c``,
``yokokohji``, ``wave_teleoperator``) that takes the family's plain parameters, under the
papers' symbols, and returns a :class:`LinearTeleoperator`. Each controller family registers its
linear model beside its parameters (``register(kind, Params, linear=...)``), which calls these
builders with the gains the simulation's controllers run, so the analysis and the simulation
describe the same controller. This package imports nothing from the controllers, the scenario
or the engine.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.twoport import TwoPort

KernelFn = Callable[[np.ndarray], np.ndarray]

FAMILIES: tuple[str, ...] = ("imaida_pd", "cho_park", "delgado_4c", "yokokohji",
                             "wave_variables")


@dataclass(frozen=True, eq=False)
class LinearTeleoperator:
    """A linear 1-DOF master-slave system as a two-port with exact delays ``e^{−sT}``.

    Attributes:
        family: one of :data:`FAMILIES`; tells :func:`teleop_sim.core.analysis.analyze_linear` which
            paper-specific tests apply.
        params: the resolved parameters (floats, SI units, keys as in the builder's docstring),
            read-only.
        kernel_fn: ``s (N,) complex -> (N, 2, 4)`` kernel ``M`` with ``M @ [I1, I2, V1, V2] = 0``
            (port convention of :mod:`teleop_sim.core.analysis.twoport`).
        T1: delay master → slave [s]. T2: delay slave → master [s].
        hybrid_poles_ok: Llewellyn's conditions (a)-(b) for h11 and h22 (no right-half-plane
            poles; imaginary-axis poles simple with positive residues), decided analytically by
            the builder; ``None`` if the builder cannot decide (they are not visible on a grid).
        hybrid_poles_note: how that was decided.
        label: short human-readable name for legends and reports.
    """

    family: str
    params: Mapping[str, float]
    kernel_fn: KernelFn
    T1: float = 0.0
    T2: float = 0.0
    hybrid_poles_ok: bool | None = None
    hybrid_poles_note: str = ""
    label: str = ""
    extra: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        v.one_of("family", self.family, FAMILIES)
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))
        object.__setattr__(self, "extra", MappingProxyType(dict(self.extra)))
        object.__setattr__(self, "T1", v.nonneg("T1", self.T1, "s"))
        object.__setattr__(self, "T2", v.nonneg("T2", self.T2, "s"))
        if not self.label:
            object.__setattr__(self, "label", self.family)

    @property
    def round_trip(self) -> float:
        """T1 + T2 [s]."""
        return self.T1 + self.T2

    def two_port(self, w: np.ndarray) -> TwoPort:
        """The two-port sampled at ``w`` [rad/s] (1-D, every ω > 0)."""
        wg = v.grid(w)
        return TwoPort(wg, self.kernel_fn(1j * wg))

    def hybrid(self, w: np.ndarray) -> np.ndarray:
        """H(jω), ``(N, 2, 2)``: [f_m, −ẋ_s] = H [ẋ_m, f_s]."""
        return self.two_port(w).hybrid()

    def impedance(self, w: np.ndarray) -> np.ndarray:
        """Z(jω), ``(N, 2, 2)``: [f_m, f_s] = Z [ẋ_m, −ẋ_s]."""
        return self.two_port(w).impedance()

    def inverse_hybrid(self, w: np.ndarray) -> np.ndarray:
        """G(jω) = H⁻¹, ``(N, 2, 2)``."""
        return self.two_port(w).inverse_hybrid()

    def with_label(self, label: str) -> LinearTeleoperator:
        """Same model, another legend label."""
        return LinearTeleoperator(
            family=self.family,
            params=dict(self.params),
            kernel_fn=self.kernel_fn,
            T1=self.T1,
            T2=self.T2,
            hybrid_poles_ok=self.hybrid_poles_ok,
            hybrid_poles_note=self.hybrid_poles_note,
            label=label,
            extra=dict(self.extra),
        )


def impedance_kernel(Z: np.ndarray) -> np.ndarray:
    """Kernel ``[−Z | I]`` of a two-port given by its impedance matrix ``(N, 2, 2)``."""
    n = Z.shape[0]
    ker = np.zeros((n, 2, 4), dtype=complex)
    ker[:, :, 0:2] = -Z
    ker[:, 0, 2] = 1.0
    ker[:, 1, 3] = 1.0
    return ker


def hybrid_kernel(H: np.ndarray) -> np.ndarray:
    """Kernel of a two-port given by its hybrid matrix: rows ``V1 − h11 I1 − h12 V2 = 0``,
    ``I2 − h21 I1 − h22 V2 = 0``."""
    n = H.shape[0]
    ker = np.zeros((n, 2, 4), dtype=complex)
    ker[:, 0, 2] = 1.0
    ker[:, 0, 0] = -H[:, 0, 0]
    ker[:, 0, 3] = -H[:, 0, 1]
    ker[:, 1, 1] = 1.0
    ker[:, 1, 0] = -H[:, 1, 0]
    ker[:, 1, 3] = -H[:, 1, 1]
    return ker


def hurwitz(coeffs_ascending: np.ndarray, rtol: float = 1e-9) -> bool:
    """True if the polynomial ``Σ c_i s^i`` has all roots with Re < 0.

    Leading zero coefficients are dropped. A root counts as on the axis if its real part is
    within ``rtol`` of the largest root modulus (round-off of ``numpy.roots``, ~1e-12 here).
    """
    c = np.trim_zeros(np.asarray(coeffs_ascending, dtype=float), "b")
    if c.size <= 1:
        return c.size == 1 and c[0] != 0.0
    roots = np.roots(c[::-1])
    scale = max(1.0, float(np.max(np.abs(roots))))
    return bool(np.all(roots.real < -rtol * scale))
