"""ITU-R P.2040 materials and the slab model against docs/DESIGN.md section 4.2 and physical
limits."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rf_world.radio import (
    conductivity_s_per_m,
    relative_permittivity,
    slab_coefficients,
    slab_reflection_loss_db,
    slab_transmission_loss_db,
)
from rf_world.radio.materials import _slab

# docs/DESIGN.md section 4.2: eps_r, sigma at 2.4 / 5 GHz.
TABLE = {
    "concrete": (5.24, 0.092, 0.163),
    "brick": (3.91, 0.027, 0.031),
    "plasterboard": (2.73, 0.019, 0.039),
    "wood": (1.99, 0.012, 0.026),
    "glass": (6.31, 0.012, 0.031),
}
# docs/DESIGN.md section 4.2: slab loss at normal incidence (material, thickness m, dB at 2.4,
# dB at 5).
LOSSES = [
    ("concrete", 0.10, 8.1, 13.1),
    ("concrete", 0.20, 14.6, 24.7),
    ("brick", 0.10, 3.0, 4.0),
    ("brick", 0.20, 5.7, 6.0),
    ("plasterboard", 0.10, 2.6, 4.6),
    ("wood", 0.04, 0.6, 1.3),
    ("glass", 0.006, 1.9, 3.3),
]


@pytest.mark.parametrize("material", sorted(TABLE))
def test_p2040_properties_reproduce_the_design_table(material: str) -> None:
    eps, s24, s5 = TABLE[material]
    for f in (2.4e9, 5e9):
        assert relative_permittivity(material, f) == pytest.approx(eps, abs=0.005)
    assert conductivity_s_per_m(material, 2.4e9) == pytest.approx(s24, abs=0.0006)
    assert conductivity_s_per_m(material, 5e9) == pytest.approx(s5, abs=0.0006)


@pytest.mark.parametrize(("material", "thickness", "loss24", "loss5"), LOSSES)
def test_normal_incidence_slab_losses_match_the_design_table(
        material: str, thickness: float, loss24: float, loss5: float) -> None:
    assert float(slab_transmission_loss_db(material, thickness, 2.4e9)) == pytest.approx(
        loss24, abs=0.5)
    assert float(slab_transmission_loss_db(material, thickness, 5e9)) == pytest.approx(
        loss5, abs=0.5)


@pytest.mark.parametrize(("material", "thickness", "_a", "_b"), LOSSES)
def test_higher_frequency_loses_more_through_every_wall(
        material: str, thickness: float, _a: float, _b: float) -> None:
    angles = np.linspace(0, 70, 8)
    lo = slab_transmission_loss_db(material, thickness, 2.4e9, angles)
    hi = slab_transmission_loss_db(material, thickness, 5e9, angles)
    assert np.all(hi > lo)


def test_oblique_incidence_through_concrete_loses_more_than_normal() -> None:
    loss = slab_transmission_loss_db("concrete", 0.2, 2.4e9, [0, 30, 60, 80])
    assert np.all(np.diff(loss) > 0)
    # Refraction keeps the path inside the slab short (sin t = sin i / 2.3), so the growth is
    # mostly the stronger reflection at the faces: about 1.2 dB at 60 deg, 3.9 dB at 80 deg.
    assert loss[2] - loss[0] == pytest.approx(1.2, abs=0.3)
    assert loss[3] - loss[0] > 3.0


def test_zero_thickness_slab_is_transparent() -> None:
    r_te, r_tm, t_te, t_tm = slab_coefficients("concrete", 0.0, 2.4e9, [0, 45, 80])
    np.testing.assert_allclose(np.abs(t_te), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(t_tm), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(r_te), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(r_tm), 0.0, atol=1e-12)


def test_thick_lossy_slab_reflects_like_a_half_space() -> None:
    """Through 3 m of concrete nothing comes back from the far face: R -> Fresnel R'."""
    eta = complex(5.24, -17.98 * conductivity_s_per_m("concrete", 2.4e9) / 2.4)
    for theta in (0.0, 40.0, 75.0):
        c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
        root = cmath.sqrt(eta - s * s)
        fresnel_te = (c - root) / (c + root)
        fresnel_tm = (eta * c - root) / (eta * c + root)
        r_te, r_tm, _t1, _t2 = slab_coefficients("concrete", 3.0, 2.4e9, theta)
        assert complex(r_te) == pytest.approx(fresnel_te, abs=1e-6)
        assert complex(r_tm) == pytest.approx(fresnel_tm, abs=1e-6)
    # Grazing incidence reflects almost everything.
    assert float(slab_reflection_loss_db("concrete", 0.2, 2.4e9, 89.5)) < 0.3


@settings(max_examples=200, deadline=None)
@given(eps=st.floats(1.0, 12.0), sigma=st.floats(0.0, 0.5), thickness=st.floats(0.0, 0.5),
       theta=st.floats(0.0, 89.0), f_ghz=st.floats(0.5, 10.0))
def test_a_passive_slab_conserves_or_absorbs_energy(eps: float, sigma: float, thickness: float,
                                                    theta: float, f_ghz: float) -> None:
    eta = complex(eps, -17.98 * sigma / f_ghz)
    k0 = 2 * math.pi * f_ghz * 1e9 / 299_792_458.0
    ct = math.cos(math.radians(theta))
    r_te, r_tm, t_te, t_tm = (complex(x) for x in _slab(eta, thickness, k0, ct))
    for r, t in ((r_te, t_te), (r_tm, t_tm)):
        total = abs(r) ** 2 + abs(t) ** 2
        assert total <= 1.0 + 1e-9
        if sigma == 0.0:
            assert total == pytest.approx(1.0, abs=1e-9)
