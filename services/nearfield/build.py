"""Build a NearField from a zone of a scene (attributes mirror the scene TOML)."""
from __future__ import annotations

from .solver import NearField

__all__ = ["nearfield_from_zone", "nearfield_kwargs_from_zone"]


def nearfield_kwargs_from_zone(scene, zone_name):
    """The NearField keyword arguments for ``scene.zones[name == zone_name]``:
    x0, x1 = zone.x; dp = zone.dp; depth/bathymetry from scene.flume;
    wave_height = scene.wave.height (sets z_top = 2 H + 4 dp); bodies from
    zone.bodies (shape, size, dof, mass, bilge_radius, kg, radius_of_gyration, linear_damping); then everything in ``zone.sph`` (NearField kwargs) on top; in coupled
    modes relax_length/relax_rate from zone.velocity_relaxation(_rate)."""
    zones = list(getattr(scene, "zones", None) or [])
    zone = next((z for z in zones if z.name == zone_name), None)
    if zone is None:
        raise KeyError(f"no zone named {zone_name!r}; zones: {[z.name for z in zones]}")
    flume = scene.flume
    wave = getattr(scene, "wave", None)
    height = getattr(wave, "height", None) if wave is not None else None
    kw = dict(x0=float(zone.x[0]), x1=float(zone.x[1]), dp=float(zone.dp),
              depth=getattr(flume, "depth", None), bathymetry=getattr(flume, "bathymetry", None),
              wave_height=float(height or 0.0),
              bodies=[dict(shape=b.shape, x=b.x, width=b.width, draft=b.draft,
                           dof=list(b.dof), mass=getattr(b, "mass", None),
                           height=getattr(b, "height", None),
                           bilge_radius=getattr(b, "bilge_radius", 0.0) or 0.0,
                           kg=getattr(b, "kg", None),
                           radius_of_gyration=getattr(b, "radius_of_gyration", None),
                           linear_damping=dict(getattr(b, "linear_damping", None) or {}))
                      for b in (getattr(zone, "bodies", None) or [])])
    if kw["bathymetry"] is not None:
        kw["depth"] = None
    kw.update(dict(getattr(zone, "sph", None) or {}))
    coupling = getattr(scene, "coupling", None)
    if hasattr(zone, "sph_relaxation_length") and getattr(coupling, "mode", "none") != "none":
        kw["relax_length"] = zone.sph_relaxation_length()
        kw["relax_rate"] = float(zone.velocity_relaxation_rate)
    return kw


def nearfield_from_zone(scene, zone_name):
    """NearField for one zone of the scene (see nearfield_kwargs_from_zone)."""
    return NearField(**nearfield_kwargs_from_zone(scene, zone_name))
