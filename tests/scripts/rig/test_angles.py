import pytest

from rig.angles import wrap_deg


@pytest.mark.parametrize("angle, wrapped", [
    (0.0, 0.0), (179.5, 179.5), (180.0, -180.0), (-180.0, -180.0), (190.0, -170.0),
    (-190.0, 170.0), (540.0, -180.0), (-82.82 - 360.0, -82.82), (720.0 + 14.08, 14.08),
])
def test_wrap_deg_maps_into_half_open_range(angle, wrapped):
    assert wrap_deg(angle) == pytest.approx(wrapped, abs=1e-9)
    assert -180.0 <= wrap_deg(angle) < 180.0


def test_wrap_deg_of_a_difference_is_the_short_way_round():
    assert wrap_deg(-179.0 - 179.0) == pytest.approx(2.0)
