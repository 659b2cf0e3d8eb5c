"""Kinematics: section speed, advance angle for both handednesses, J <-> beta, quadrants, pitch angle."""

import jax
import numpy as np
import pytest

import jaxprop as jp
from jaxprop import propeller as kin


def test_section_speed_and_omega():
    # v_p = 0.7 pi n D, omega = 2 pi n (docs/conventions.md, "Right-handed propeller"); exact up to rounding.
    assert float(kin.section_speed(20.0, 0.1)) == pytest.approx(0.7 * np.pi * 2.0, rel=1e-15)
    assert float(kin.angular_velocity(-3.0)) == pytest.approx(-6.0 * np.pi, rel=1e-15)
    assert float(kin.flow_speed_squared(20.0, 1.0, 0.1)) == pytest.approx(1.0 + (1.4 * np.pi) ** 2, rel=1e-15)


@pytest.mark.parametrize(
    ("n", "v_a", "quadrant"),
    [(10.0, 1.0, 1), (-10.0, 1.0, 2), (-10.0, -1.0, 3), (10.0, -1.0, 4)],
)
def test_advance_angle_quadrants_right_handed(n, v_a, quadrant):
    # Right-handed: beta = atan2(v_a, 0.7 pi n D); quadrants per docs/conventions.md.
    beta = jp.advance_angle(n, v_a, 0.2)
    assert float(beta) == pytest.approx(np.arctan2(v_a, 0.7 * np.pi * n * 0.2), abs=1e-15)
    assert int(jp.quadrant(beta)) == quadrant
    assert jp.quadrant_name(float(beta)) == jp.QUADRANT_NAMES[quadrant]


def test_advance_angle_left_handed_is_paper_definition():
    # Left-handed: beta = atan2(v_a, -v_p), equal mod 2 pi to the paper's pi - atan2(v_a, v_p).
    rng = np.random.default_rng(0)
    n, v_a = rng.normal(size=(2, 50)) * 5
    v_p = 0.7 * np.pi * n * 0.3
    beta = np.asarray(jp.advance_angle(n, v_a, 0.3, handedness="left"))
    paper = np.pi - np.arctan2(v_a, v_p)
    assert np.allclose(np.mod(beta - paper + np.pi, 2 * np.pi) - np.pi, 0.0, atol=1e-12)
    # The left-handed propeller at n sees what the right-handed one sees at -n.
    assert np.allclose(beta, np.asarray(jp.advance_angle(-n, v_a, 0.3)), atol=0)


def test_advance_angle_origin_has_zero_gradient():
    # atan2(0, 0) has no derivative; the library returns 0 with a zero gradient instead of NaN (docs/derivations.md,
    # "Homogeneity and the origin").
    grad = jax.grad(lambda nv: kin.advance_angle(nv[0], nv[1], 0.1), argnums=0)(np.zeros(2))
    assert np.array_equal(np.asarray(grad), np.zeros(2))
    assert float(kin.advance_angle(0.0, 0.0, 0.1)) == 0.0


def test_advance_ratio_round_trip():
    # J = 0.7 pi tan(beta) (docs/derivations.md, errata item 1) and back, on the n > 0 branch.
    J = np.linspace(-3, 3, 61)
    beta = jp.angle_from_advance_ratio(J)
    assert np.allclose(np.asarray(jp.advance_ratio_from_angle(beta)), J, atol=1e-13)
    # J from (n, v_a, D) equals J from the advance angle of the same point.
    n, v_a, d = 12.0, 1.5, 0.25
    assert float(kin.advance_ratio(n, v_a, d)) == pytest.approx(
        float(jp.advance_ratio_from_angle(jp.advance_angle(n, v_a, d))), rel=1e-14
    )


def test_quadrant_edges():
    # Quadrant boundaries are closed below: 0 deg is ahead, 90 deg crash back, 180 back, 270 crash ahead;
    # negative angles wrap (-10 deg is crash ahead), and 360 deg - 1 ulp stays in quadrant 4.
    deg = np.array([0, 45, 90, 135, 180, 225, 270, 315, -10, 360 - 1e-12])
    assert list(np.asarray(jp.quadrant(np.deg2rad(deg)))) == [1, 1, 2, 2, 3, 3, 4, 4, 4, 4]


def test_pitch_angle_eq6():
    # p/d = pi tan(phi): P/D 1.4 gives 24.02 deg (docs/derivations.md, errata item 3); 23.2 deg gives the paper's
    # 1.3465.
    assert np.rad2deg(float(jp.pitch_angle_from_ratio(1.4))) == pytest.approx(24.02, abs=0.005)
    assert float(jp.pitch_ratio_from_angle(np.deg2rad(23.2))) == pytest.approx(1.3465, abs=5e-5)
    pd = np.linspace(0.3, 2.0, 18)
    assert np.allclose(np.asarray(jp.pitch_ratio_from_angle(jp.pitch_angle_from_ratio(pd))), pd, rtol=1e-14)


def test_bad_handedness_is_named():
    with pytest.raises(ValueError, match="handedness"):
        kin.section_components(1.0, 1.0, 0.1, handedness="clockwise")  # pyright: ignore[reportArgumentType]
