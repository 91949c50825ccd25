"""Wave theories for wavecouple: Airy, Stokes 2/3/5, Fenton stream function, JONSWAP.

Use :func:`make_wave`; every returned object is a :class:`WaveTheory` with
``eta(x, t)``, ``phi_surface(x, t)``, ``potential(x, z, t)``, ``velocity(x, z, t)``
(numpy broadcasting over x, z, t), and attributes ``k``, ``omega``, ``wavelength``,
``period``, ``height``, ``depth``, ``celerity``, ``name`` (+ ``crest``/``trough``
for regular waves).  Conventions: see :mod:`wavecouple.services.waves.base`.
"""

from __future__ import annotations

from .base import FourierWave, WaveTheory
from .linear import Airy, Jonswap, jonswap_spectrum, solve_dispersion
from .stokes import (Stokes2, Stokes3, Stokes5, paper_eq7_eta, paper_eq8_amplitude,
                     paper_eq8_height, paper_eq11_eta)
from .stream import StreamFunction

THEORIES = ("airy", "stokes2", "stokes3", "stokes5", "stream", "jonswap")

__all__ = ["make_wave", "WaveTheory", "FourierWave", "Airy", "Stokes2", "Stokes3", "Stokes5",
           "StreamFunction", "Jonswap", "solve_dispersion", "jonswap_spectrum", "paper_eq7_eta",
           "paper_eq8_height", "paper_eq8_amplitude", "paper_eq11_eta", "THEORIES"]


def make_wave(*, theory: str, height: float, period: float, depth: float, g: float = 9.81,
              seed: int = 1, gamma: float = 3.3, n_components: int = 128, current: float = 0.0,
              direction: int = +1, n_fourier: int | None = None,
              f_range: tuple[float, float] = (0.5, 3.0), order: int = 1) -> WaveTheory:
    """Build a wave.

    Parameters (SI units)
    ---------------------
    theory : one of "airy", "stokes2", "stokes3", "stokes5", "stream", "jonswap"
    height : H, crest-to-trough (m); Hs = 4 sqrt(m0) for "jonswap"
    period : T (s); peak period Tp for "jonswap"
    depth : still-water depth d (m)
    g : gravity (m/s²)
    seed, gamma, n_components, f_range : JONSWAP random-phase seed, peak enhancement γ,
        number of components, frequency band in units of f_p
    current : mean Eulerian current U (m/s, along +x).  0 means Stokes' first
        definition of celerity (zero mean horizontal velocity below the trough).
    direction : +1 (waves towards +x) or -1 (towards −x)
    n_fourier : number of Fourier modes of the stream-function solution (default
        chosen from the steepness, see :class:`wavecouple.services.waves.stream.StreamFunction`)
    order : 1 (linear superposition) or 2 (with the bound second-order sub- and
        super-harmonics, :mod:`wavecouple.services.waves.second_order`); "jonswap" only — the
        regular theories have their own order (a ValueError otherwise)
    """
    theory = theory.lower()
    common = dict(height=height, period=period, depth=depth, g=g, current=current, direction=direction)
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order!r}")
    if order == 2 and theory != "jonswap" and theory in THEORIES:
        raise ValueError(f"order=2 applies to the irregular 'jonswap' sea only; the regular theory "
                         f"{theory!r} has its own order (use 'stokes2', 'stokes3', 'stokes5' or 'stream')")
    if theory == "airy":
        return Airy(**common)
    if theory == "stokes2":
        return Stokes2(**common)
    if theory == "stokes3":
        return Stokes3(**common)
    if theory == "stokes5":
        return Stokes5(**common)
    if theory == "stream":
        return StreamFunction(n_fourier=n_fourier, **common)
    if theory == "jonswap":
        return Jonswap(gamma=gamma, seed=seed, n_components=n_components, f_range=f_range, order=order,
                       **common)
    raise ValueError(f"unknown wave theory {theory!r}; expected one of {THEORIES}")
