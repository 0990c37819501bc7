"""Cross-section and material of the belt (SI units).

For a rectangular section of width W and thickness H (paper section 2): A = W H, I = W H^3 / 12.
"""
from dataclasses import dataclass


@dataclass(frozen=True)
class Section:
    """Stiffness and inertia per unit reference length.

    EA [N], EI [N m^2], rhoA [kg/m]; width and thickness [m] locate the belt surface (contact
    points sit at thickness / 2 from the centreline) and give the contact area.  damping_EA
    [N s] and damping_EI [N m^2 s] multiply the strain rate and curvature rate (material
    damping, zero by default as in the paper).
    """

    EA: float
    EI: float
    rhoA: float
    width: float = 0.0
    thickness: float = 0.0
    damping_EA: float = 0.0
    damping_EI: float = 0.0

    def __post_init__(self):
        for name in ("EA", "EI", "rhoA"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"section {name} must be positive, got {getattr(self, name)!r}")
        for name in ("width", "thickness", "damping_EA", "damping_EI"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"section {name} must be >= 0, got {getattr(self, name)!r}")

    @classmethod
    def rectangle(cls, E, density, width, thickness, **overrides):
        """Section of a rectangular belt; ``overrides`` (EA, EI, rhoA, damping) win."""
        area = width * thickness
        values = dict(EA=E * area, EI=E * width * thickness**3 / 12.0, rhoA=density * area,
                      width=width, thickness=thickness)
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    @property
    def has_damping(self):
        return self.damping_EA > 0.0 or self.damping_EI > 0.0
