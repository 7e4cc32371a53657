"""Contact geometries: energy landscapes U(a, P), pure and vectorised.

A new geometry is a new module here with a frozen dataclass subclassing `Landscape`,
registered in `GEOMETRIES` below with the config keys it takes.
"""
from .base import Equilibria, Landscape
from .power_sum import POWERS, reduced_curvature, reduced_energy, reduced_force
from .cone import Cone
from .flat import FlatPunch
from .sphere import Sphere

#: geometry name -> (class, {config key: (constructor argument, unit, description)})
GEOMETRIES = {
    "sphere": (Sphere, {"R": ("R", "m", "sphere radius")}),
    "flat": (FlatPunch, {"punch_radius": ("punch_radius", "m", "punch radius a_p")}),
    "cone": (Cone, {"beta_deg": ("beta_deg", "deg", "cone angle beta of eq. 11, in (0, 90)")}),
}

__all__ = ["POWERS", "Equilibria", "Landscape", "Sphere", "FlatPunch", "Cone", "GEOMETRIES",
           "reduced_energy", "reduced_force", "reduced_curvature"]
