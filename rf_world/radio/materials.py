"""Building materials after ITU-R P.2040-3 and the slab (wall) transmission/reflection model.

Electrical properties (P.2040-3 Table 3), with f in GHz:
    eps_r = a * f**b            sigma = c * f**d  (S/m)
The complex relative permittivity is eta = eps_r - j * sigma / (omega * eps0)
= eps_r - j * 17.98 * sigma / f_GHz.

A wall is a homogeneous slab of thickness d between two half-spaces of air (P.2040-3 section
2.2.3, multiple internal reflections summed in closed form). For each polarisation with the
single-interface Fresnel coefficient R' and the phase thickness q = (2 pi d / lambda) *
sqrt(eta - sin^2 theta):
    R = R' (1 - e^{-j2q}) / (1 - R'^2 e^{-j2q})
    T = (1 - R'^2) e^{-jq} / (1 - R'^2 e^{-j2q})
An unpolarised wave sees the mean of the TE and TM powers.

The scalar slab routine below is written with numpy functions only, so the same source serves
numpy arrays here and scalars inside the numba propagation kernel.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rf_world.geometry import MATERIALS

__all__ = [
    "P2040_TABLE",
    "SPEED_OF_LIGHT_MPS",
    "conductivity_s_per_m",
    "complex_permittivity",
    "relative_permittivity",
    "slab_coefficients",
    "slab_reflection_loss_db",
    "slab_table",
    "slab_transmission_loss_db",
]

SPEED_OF_LIGHT_MPS = 299_792_458.0

# (a, b, c, d) per material, ITU-R P.2040-3 Table 3 (frequency in GHz).
P2040_TABLE: dict[str, tuple[float, float, float, float]] = {
    "concrete": (5.24, 0.0, 0.0462, 0.7822),
    "brick": (3.91, 0.0, 0.0238, 0.16),
    "plasterboard": (2.73, 0.0, 0.0085, 0.9395),
    "wood": (1.99, 0.0, 0.0047, 1.0718),
    "glass": (6.31, 0.0, 0.0036, 1.3394),
}
if tuple(P2040_TABLE) != MATERIALS:  # the two tables must list the same materials in order
    raise RuntimeError("P2040_TABLE and rf_world.geometry.MATERIALS disagree")


def _material_name(material: str | int) -> str:
    return MATERIALS[material] if isinstance(material, int | np.integer) else str(material)


def relative_permittivity(material: str | int, frequency_hz: float) -> float:
    """Real relative permittivity eps_r of a P.2040 material at `frequency_hz`."""
    a, b, _c, _d = P2040_TABLE[_material_name(material)]
    return a * (frequency_hz / 1e9) ** b


def conductivity_s_per_m(material: str | int, frequency_hz: float) -> float:
    """Conductivity sigma (S/m) of a P.2040 material at `frequency_hz`."""
    _a, _b, c, d = P2040_TABLE[_material_name(material)]
    return c * (frequency_hz / 1e9) ** d


def complex_permittivity(material: str | int, frequency_hz: float) -> complex:
    """eta = eps_r - j sigma / (omega eps0) (dimensionless)."""
    f_ghz = frequency_hz / 1e9
    eps = relative_permittivity(material, frequency_hz)
    sigma = conductivity_s_per_m(material, frequency_hz)
    return complex(eps, -17.98 * sigma / f_ghz)


def _slab(eta: complex, thickness_m: float, k0: float, cos_theta: Any
          ) -> tuple[Any, Any, Any, Any]:
    """(R_te, R_tm, T_te, T_tm) of a slab; `cos_theta` of the incidence angle (scalar or array).

    Written with numpy functions only so that numba can compile it for scalars.
    """
    sin2 = 1.0 - cos_theta * cos_theta
    root = np.sqrt(eta - sin2 + 0j)
    q = k0 * thickness_m * root
    e1 = np.exp(-1j * q)
    e2 = e1 * e1
    r_te = (cos_theta - root) / (cos_theta + root)
    r_tm = (eta * cos_theta - root) / (eta * cos_theta + root)
    den_te = 1.0 - r_te * r_te * e2
    den_tm = 1.0 - r_tm * r_tm * e2
    return (r_te * (1.0 - e2) / den_te, r_tm * (1.0 - e2) / den_tm,
            (1.0 - r_te * r_te) * e1 / den_te, (1.0 - r_tm * r_tm) * e1 / den_tm)


def slab_coefficients(material: str | int, thickness_m: float, frequency_hz: float,
                      incidence_deg: ArrayLike = 0.0
                      ) -> tuple[NDArray[np.complex128], NDArray[np.complex128],
                                 NDArray[np.complex128], NDArray[np.complex128]]:
    """Complex field coefficients (R_te, R_tm, T_te, T_tm) of a wall at the incidence angle.

    `incidence_deg` is measured from the wall's normal (0 = normal incidence).
    """
    eta = complex_permittivity(material, frequency_hz)
    k0 = 2.0 * math.pi * frequency_hz / SPEED_OF_LIGHT_MPS
    ct = np.cos(np.radians(np.asarray(incidence_deg, dtype=float)))
    r_te, r_tm, t_te, t_tm = _slab(eta, float(thickness_m), k0, ct)
    return (np.asarray(r_te), np.asarray(r_tm), np.asarray(t_te), np.asarray(t_tm))


def slab_transmission_loss_db(material: str | int, thickness_m: float, frequency_hz: float,
                              incidence_deg: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Unpolarised power loss (dB, positive) of a wave crossing the wall."""
    _r_te, _r_tm, t_te, t_tm = slab_coefficients(material, thickness_m, frequency_hz,
                                                 incidence_deg)
    power = 0.5 * (np.abs(t_te) ** 2 + np.abs(t_tm) ** 2)
    return np.asarray(-10.0 * np.log10(power))


def slab_reflection_loss_db(material: str | int, thickness_m: float, frequency_hz: float,
                            incidence_deg: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Unpolarised power loss (dB, positive) of a wave reflected off the wall."""
    r_te, r_tm, _t_te, _t_tm = slab_coefficients(material, thickness_m, frequency_hz,
                                                 incidence_deg)
    power = 0.5 * (np.abs(r_te) ** 2 + np.abs(r_tm) ** 2)
    return np.asarray(-10.0 * np.log10(power))


def slab_table(eta: complex, thickness_m: float, k0: float, n: int = 4097
               ) -> NDArray[np.float64]:
    """The slab's coefficients on a uniform grid of incidence cosines 0..1, [n, 6]:
    unpolarised |R|^2 and |T|^2, then Re/Im of R_te and of T_te (for phases).

    The propagation kernel interpolates it linearly (`rf_world.radio.kernel._lut`).
    """
    ct = np.linspace(0.0, 1.0, n)
    r_te, r_tm, t_te, t_tm = _slab(eta, float(thickness_m), k0, ct)
    return np.ascontiguousarray(np.stack([
        0.5 * (np.abs(r_te) ** 2 + np.abs(r_tm) ** 2),
        0.5 * (np.abs(t_te) ** 2 + np.abs(t_tm) ** 2),
        r_te.real, r_te.imag, t_te.real, t_te.imag], axis=1))
