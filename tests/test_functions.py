"""Prescribed functions of time (functions.py): values, rates and integrals of a piecewise
linear function against numpy's interpolation and closed forms."""
import numpy as np

import skfem_belt as sb

F = sb.PiecewiseLinear((0.05, 0.3, 0.6, 1.0), (1.0, 4.0, 4.0, -2.0))


def test_value_is_numpys_interpolation_to_the_last_bit():
    times = np.concatenate([np.linspace(-1.0, 2.0, 20001), F.times,
                            np.nextafter(F.times, np.inf), np.nextafter(F.times, -np.inf)])
    values = np.array([F.value(t) for t in times])
    assert np.array_equal(values, np.interp(times, F.times, F.values))
    assert type(F.value(0.4)) is float and type(F.value(-1.0)) is float


def test_rate_is_the_slope_of_the_piece_that_ends_at_a_break():
    slopes = np.diff(F.values) / np.diff(F.times)
    assert F.rate(0.0) == 0.0 and F.rate(0.05) == 0.0 and F.rate(1.5) == 0.0
    for k, slope in enumerate(slopes):
        a, b = F.times[k], F.times[k + 1]
        assert F.rate(0.5 * (a + b)) == slope
        assert F.rate(b) == slope                       # the piece that ends there
    assert F.rate(np.nextafter(0.3, 1.0)) == slopes[1]  # just after: the next piece's


def test_integral_is_the_area_under_the_pieces():
    # constant 1 before 0.05, trapezoids, then constant -2
    area = {0.05: 0.05, 0.3: 0.05 + 0.25 * 2.5, 0.6: 0.05 + 0.625 + 1.2,
            1.0: 0.05 + 0.625 + 1.2 + 0.4 * 1.0, 1.5: 0.05 + 0.625 + 1.2 + 0.4 - 1.0}
    for t, expected in area.items():
        assert abs(F.integral(t) - expected) < 1e-14
    t = 0.45                                            # inside a piece
    assert abs(F.integral(t) - (area[0.3] + 0.15 * 4.0)) < 1e-14
    assert F.integral(0.0) == 0.0 and abs(F.integral(-0.5) + 0.5) < 1e-15
