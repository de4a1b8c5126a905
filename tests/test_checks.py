"""Design checks, ballast geometry: each against a hand calculation or a closed form derived here."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

import ttbi
from ttbi.ballast import ballast_from_geometry

# ----------------------------------------------------------------------------- ballast pyramid
GEOM = dict(density_kg_per_m3=1800.0, depth_m=0.45, half_sleeper_effective_length_m=0.95,
            sleeper_underside_width_m=0.273, stress_angle_deg=35.0, modulus_Pa=1.1e8)


def test_ballast_overlap_case_hand_calculation():
    """Seed eqs. 5-8 by hand (l_s = 0.6 m): tan 35° = 0.700208, z* = 0.327 / 1.400415 = 0.233502,
    h0 = 0.216498 > 0 (overlap). Mass: 0.155417 + 0.103525 + 0.052937 = 0.311879 m³ × 1800 =
    561.38 kg. k1 = 2(0.677)(0.700208)(1.1e8) / ln(0.57 / 0.347802) = 2.1212e8, k2 = 0.6 (2.5213)
    (0.700208)(1.1e8) / 0.303189 = 4.3551e8, k = 1.4264e8 N/m. Typed to 5 digits: rel. tol 1e-4.
    The source's own worked example (Zhai, Wang & Lin 2004) could not be checked here."""
    m, k = ballast_from_geometry(0.6, **GEOM)
    assert m == pytest.approx(561.38, rel=1e-4)
    assert k == pytest.approx(1.4264e8, rel=1e-4)


def test_ballast_no_overlap_against_integrated_frustum():
    """Widely spaced sleepers (no overlap): mass = ρ ∫ A(z) dz and k = E / ∫ dz / A(z) over the
    frustum A(z) = (l_e + 2z tanα)(l_b + 2z tanα), integrated numerically here (quad, rel 1e-10)."""
    t = math.tan(math.radians(35.0))
    A = lambda z: (0.95 + 2 * z * t) * (0.273 + 2 * z * t)
    m, k = ballast_from_geometry(1.5, **GEOM)
    assert m == pytest.approx(1800.0 * quad(A, 0, 0.45)[0], rel=1e-9)
    assert k == pytest.approx(1.1e8 / quad(lambda z: 1 / A(z), 0, 0.45)[0], rel=1e-9)


def test_ballast_overlap_mass_differs_from_exact_volume_by_the_documented_term():
    """The exact volume of the overlapping pyramid (longitudinal width capped at l_s below z*) is
    integrated here; the published eq. 5 is larger by ρ (l_s − l_b) h0² tanα (see ballast.py)."""
    t = math.tan(math.radians(35.0))
    ls, lb, le, hb = 0.6, 0.273, 0.95, 0.45
    A = lambda z: (le + 2 * z * t) * min(lb + 2 * z * t, ls)
    z_star = (ls - lb) / (2 * t)
    exact = 1800.0 * (quad(A, 0, z_star)[0] + quad(A, z_star, hb)[0])
    h0 = hb - z_star
    m, _ = ballast_from_geometry(ls, **GEOM)
    assert m - exact == pytest.approx(1800.0 * (ls - lb) * h0**2 * t, rel=1e-8)


def test_ballast_bad_input_names_the_field():
    with pytest.raises(ttbi.CaseError, match="track.ballast_from_geometry.depth_m"):
        ballast_from_geometry(0.6, **{**GEOM, "depth_m": -0.1})
    with pytest.raises(ttbi.CaseError, match="sleeper_underside_width_m"):
        ballast_from_geometry(0.2, **GEOM)
