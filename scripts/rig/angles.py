"""Angles in degrees."""


def wrap_deg(angle_deg: float) -> float:
    """angle_deg wrapped into [-180, 180) degrees (the plant's theta2 is continuous)."""
    return (angle_deg + 180.0) % 360.0 - 180.0
