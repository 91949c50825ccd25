"""Near field: one 2D WCSPH zone (DualSPHysics v5 wave defaults) with moving
end layers, floating bodies and surface gauges.  See ``solver.NearField``."""
from .solver import NearField

__all__ = ["NearField"]
