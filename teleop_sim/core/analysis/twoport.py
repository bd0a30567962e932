"""Linear two-ports sampled on a frequency grid, and conversions between their matrices.

Convention (Imaida eq. 9, Yokokohji Fig. 3 and eq. 14, Cho & Park eq. 8), mechanical quantities
mapped to a circuit with force ↔ voltage and velocity ↔ current:

- port 1 (master): ``V1 = f_m`` the force the operator applies to the master [N],
  ``I1 = ẋ_m`` the master velocity [m/s];
- port 2 (slave): ``V2 = f_s`` the force the slave applies to the environment [N],
  ``I2 = −ẋ_s`` (current *into* port 2; the slave velocity flows out to the load).

Rotational rigs use N·m and rad/s in the same slots. Matrices (all ``(N, 2, 2)`` complex, one
per frequency):

=====  ===========================================  ==========================================
name   relation                                     where
=====  ===========================================  ==========================================
``z``  [V1, V2] = Z [I1, I2]                        Imaida (9), (12), (21); Yokokohji (15)-(18)
``y``  [I1, I2] = Y [V1, V2]                        Yokokohji (20)
``h``  [V1, I2] = H [I1, V2]                        Imaida (25), (27)-(30); Cho & Park (8)-(9)
``g``  [I1, V2] = G [V1, I2]  (G = H⁻¹)             Imaida (31), (33)
``k``  [V1, I1] = K [V2, −I2]  (chain)              Yokokohji (33)-(36)
``s``  b = S a,  a = (V + z0 I)/2, b = (V − z0 I)/2  Yokokohji (49)-(52), z0 = 1 there
=====  ===========================================  ==========================================

A two-port is stored in *kernel form*: a ``(N, 2, 4)`` matrix ``M`` with
``M @ [I1, I2, V1, V2] = 0``. Every matrix above is one way of solving that kernel; the kernel
also exists when some of them do not (Yokokohji's ideal coupling (65)-(66) has neither Z nor Y,
conditions (25) and (29)). Asking for a matrix that does not exist raises ConfigError naming the
first frequency where it fails (or gives NaN there with ``strict=False``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.errors import ConfigError

Representation = Literal["z", "y", "h", "g", "k", "s"]
REPRESENTATIONS: tuple[str, ...] = ("z", "y", "h", "g", "k", "s")

# Column indices into the kernel's variable vector [I1, I2, V1, V2]: which pair is solved for
# (unknowns) and which pair is the argument (knowns) of each matrix.
_SOLVE: dict[str, tuple[tuple[int, int], tuple[int, int]]] = {
    "z": ((2, 3), (0, 1)),
    "y": ((0, 1), (2, 3)),
    "h": ((2, 1), (0, 3)),
    "g": ((0, 3), (2, 1)),
    "k": ((2, 0), (3, 1)),
}
# Relative size of det(block) below which a block counts as singular. Chosen far above the
# ~1e-16 round-off of the 2×2 determinants and far below any physical near-singularity the
# papers discuss (Delgado's γ = 1.07 gives 1 − 1/γ ≈ 0.065).
_SINGULAR_RTOL = 1e-12


@dataclass(frozen=True)
class Impedance:
    """Mass-damper-spring impedance ``Z(s) = m s + b + k/s`` (force per velocity, N·s/m).

    The operator and object models of Imaida (7)-(8) and Yokokohji (21)-(22), and Cho & Park's
    bounds ``Z_h,max = 6.75 + 22.5/s``. ``m`` [kg], ``b`` [N·s/m], ``k`` [N/m] (or kg·m²,
    N·m·s/rad, N·m/rad for a rotational port). All three must be >= 0 (a passive element).
    """

    m: float = 0.0
    b: float = 0.0
    k: float = 0.0

    def __post_init__(self) -> None:
        for name in ("m", "b", "k"):
            object.__setattr__(self, name, v.nonneg(f"impedance {name}", getattr(self, name)))

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """Z evaluated at complex frequencies ``s`` (any shape, s ≠ 0)."""
        return self.m * s + self.b + self.k / s

    def scaled(self, factor: float) -> Impedance:
        """``factor · Z`` (Cho & Park: Z_h,min = 0.1 Z_h,max)."""
        f = v.nonneg("impedance scale factor", factor)
        return Impedance(self.m * f, self.b * f, self.k * f)

    def minus(self, other: Impedance) -> Impedance:
        """``self − other``, which must stay passive (Cho & Park's Z_h2 = Z_h,max − Z_h,min)."""
        try:
            return Impedance(self.m - other.m, self.b - other.b, self.k - other.k)
        except ConfigError as exc:
            raise ConfigError(
                f"{self} − {other} is not a passive impedance (each of m, b, k of the larger "
                "bound must be >= that of the smaller)"
            ) from exc

    @property
    def is_zero(self) -> bool:
        return self.m == 0.0 and self.b == 0.0 and self.k == 0.0


def frequency_grid(
    w_min: float = 1e-3, w_max: float = 1e3, n: int = 2000, delay: float = 0.0
) -> np.ndarray:
    """Sorted grid in rad/s: ``n`` log-spaced points, densified where a delay makes phase wrap.

    A round-trip delay ``delay`` [s] makes ``e^{−jω·delay}`` turn once every 2π/delay rad/s;
    a log grid gets too coarse for that at high ω, so linear points with at least 24 per turn are
    added above the frequency where the log spacing becomes coarser (capped at 200 000 points).
    """
    lo = v.positive("w_min", w_min, "rad/s")
    hi = v.positive("w_max", w_max, "rad/s")
    if hi <= lo:
        raise ConfigError(f"w_max = {hi:g} rad/s; expected w_max > w_min = {lo:g} rad/s")
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ConfigError(f"n = {n!r}; expected an integer >= 2 grid points")
    T = v.nonneg("delay", delay, "s")
    w = np.geomspace(lo, hi, n)
    if T > 0.0:
        step = 2.0 * np.pi / T / 24.0
        ratio = (hi / lo) ** (1.0 / (n - 1)) - 1.0
        start = max(lo, step / ratio)
        if start < hi:
            count = min(int((hi - start) / step) + 2, 200_000)
            w = np.union1d(w, np.linspace(start, hi, count))
    return w


class TwoPort:
    """A linear two-port on a frequency grid, stored as its kernel (see module docstring).

    ``w``: ``(N,)`` rad/s (> 0). ``kernel``: ``(N, 2, 4)`` complex, rows independent at every ω.
    Build one from any matrix with :meth:`from_matrix`, or from a model with
    :meth:`teleop_sim.core.analysis.LinearTeleoperator.two_port`.
    """

    def __init__(self, w: np.ndarray, kernel: np.ndarray) -> None:
        self.w = v.grid(w)
        ker = np.asarray(kernel, dtype=complex)
        if ker.shape != (self.w.size, 2, 4):
            raise ConfigError(
                f"two-port kernel has shape {ker.shape}; expected ({self.w.size}, 2, 4) for "
                f"{self.w.size} frequencies"
            )
        self.kernel = ker

    @property
    def s(self) -> np.ndarray:
        """``jω``, shape ``(N,)``."""
        return 1j * self.w

    @classmethod
    def from_matrix(
        cls, w: np.ndarray, matrix: np.ndarray, kind: Representation, z0: float = 1.0
    ) -> TwoPort:
        """Two-port whose ``kind`` matrix (``z``, ``y``, ``h``, ``g``, ``k`` or ``s``) is given.

        ``matrix``: ``(N, 2, 2)`` or ``(2, 2)`` (then the same at every ω).
        """
        kind = v.one_of("kind", kind, REPRESENTATIONS)  # type: ignore[assignment]
        wg = v.grid(w)
        mat = np.asarray(matrix, dtype=complex)
        if mat.shape == (2, 2):
            mat = np.broadcast_to(mat, (wg.size, 2, 2))
        if mat.shape != (wg.size, 2, 2):
            raise ConfigError(
                f"{kind} matrix has shape {mat.shape}; expected ({wg.size}, 2, 2) or (2, 2)"
            )
        ker = np.zeros((wg.size, 2, 4), dtype=complex)
        if kind == "s":
            zz = v.positive("z0", z0, "N·s/m")
            # b = S a with a = (V + z0 I)/2, b = (V − z0 I)/2:  (V − z0 I) − S (V + z0 I) = 0.
            eye = np.eye(2)
            ker[:, :, 0:2] = -zz * (eye + mat)
            ker[:, :, 2:4] = eye - mat
            return cls(wg, ker)
        unknown, known = _SOLVE[kind]
        # unknowns − matrix · knowns = 0; the chain matrix takes −I2 as its second argument.
        sign = np.array([1.0, -1.0]) if kind == "k" else np.ones(2)
        for r in range(2):
            ker[:, r, unknown[r]] = 1.0
            for c in range(2):
                ker[:, r, known[c]] -= mat[:, r, c] * sign[c]
        return cls(wg, ker)

    def matrix(self, kind: Representation, *, z0: float = 1.0, strict: bool = True) -> np.ndarray:
        """The ``kind`` matrix, ``(N, 2, 2)`` complex.

        Raises ConfigError if it does not exist at some frequency (``strict``), else puts NaN at
        those frequencies.
        """
        kind = v.one_of("kind", kind, REPRESENTATIONS)  # type: ignore[assignment]
        ker = self.kernel
        if kind == "s":
            zz = v.positive("z0", z0, "N·s/m")
            m_i, m_v = ker[:, :, 0:2] / zz, ker[:, :, 2:4]
            lhs, rhs = m_v - m_i, -(m_v + m_i)
        else:
            unknown, known = _SOLVE[kind]
            lhs = ker[:, :, list(unknown)]
            rhs = -ker[:, :, list(known)]
            if kind == "k":
                rhs = rhs * np.array([1.0, -1.0])
        bad = _singular(lhs)
        if np.any(bad):
            if strict:
                i = int(np.argmax(bad))
                raise ConfigError(
                    f"the {kind.upper()} matrix of this two-port does not exist at "
                    f"ω = {self.w[i]:g} rad/s (its defining 2×2 block is singular)"
                )
            lhs = lhs.copy()
            lhs[bad] = np.eye(2)
        out = np.linalg.solve(lhs, rhs)
        if np.any(bad):
            out[bad] = np.nan
        return out

    def exists(self, kind: Representation, z0: float = 1.0) -> np.ndarray:
        """Boolean ``(N,)``: where the ``kind`` matrix exists."""
        return ~np.any(np.isnan(self.matrix(kind, z0=z0, strict=False)), axis=(1, 2))

    # Short names used throughout the package and in the papers.
    def impedance(self, strict: bool = True) -> np.ndarray:
        return self.matrix("z", strict=strict)

    def admittance(self, strict: bool = True) -> np.ndarray:
        return self.matrix("y", strict=strict)

    def hybrid(self, strict: bool = True) -> np.ndarray:
        return self.matrix("h", strict=strict)

    def inverse_hybrid(self, strict: bool = True) -> np.ndarray:
        return self.matrix("g", strict=strict)

    def chain(self, strict: bool = True) -> np.ndarray:
        return self.matrix("k", strict=strict)

    def scattering(self, z0: float = 1.0, strict: bool = True) -> np.ndarray:
        return self.matrix("s", z0=z0, strict=strict)


def convert(
    matrix: np.ndarray, src: Representation, dst: Representation, z0: float = 1.0
) -> np.ndarray:
    """Convert a ``(..., 2, 2)`` two-port matrix from representation ``src`` to ``dst``.

    E.g. ``convert(Z, "z", "h")`` is Imaida's (27)-(30) from (21); ``convert(H, "h", "g")`` is
    (33). Raises ConfigError where ``dst`` does not exist.
    """
    mat = np.asarray(matrix, dtype=complex)
    if mat.shape[-2:] != (2, 2):
        raise ConfigError(f"matrix has shape {mat.shape}; expected (..., 2, 2)")
    lead = mat.shape[:-2]
    flat = mat.reshape(-1, 2, 2)
    # Any positive grid works: conversions are pointwise algebra, ω is only a label here.
    w = np.ones(flat.shape[0])
    out = TwoPort.from_matrix(w, flat, src, z0=z0).matrix(dst, z0=z0)
    return out.reshape(*lead, 2, 2)


def kernel_from_function(
    fn: Callable[[np.ndarray], np.ndarray], w: np.ndarray
) -> TwoPort:
    """Evaluate a kernel function ``s (N,) -> (N, 2, 4)`` on grid ``w`` into a :class:`TwoPort`."""
    wg = v.grid(w)
    return TwoPort(wg, fn(1j * wg))


def _singular(block: np.ndarray) -> np.ndarray:
    det = block[:, 0, 0] * block[:, 1, 1] - block[:, 0, 1] * block[:, 1, 0]
    scale = np.max(np.abs(block), axis=(1, 2)) ** 2
    return ~(np.abs(det) > _SINGULAR_RTOL * scale)
