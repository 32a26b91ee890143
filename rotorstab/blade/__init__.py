"""Rotating-blade structural dynamics: properties, finite element, natural modes.

Beside ``model/`` and below ``sweep/``: it knows nothing of trim, aerodynamics or Floquet
analysis. ``Blade`` holds a blade's span-wise properties, ``build_model`` assembles its
finite element matrices (Magari, Shultz & Murthy 1988), ``natural_modes`` solves one
speed and ``fan`` tracks modes over a speed range.
"""

from rotorstab.blade.fe import DEFAULT_ELEMENTS, FIELDS, BladeModel, build_model, mesh
from rotorstab.blade.modes import MODE_TYPES, FanData, Modes, fan, natural_modes
from rotorstab.blade.properties import ROOT_CONDITIONS, STATION_KEYS, Blade

__all__ = [
    "DEFAULT_ELEMENTS",
    "FIELDS",
    "MODE_TYPES",
    "ROOT_CONDITIONS",
    "STATION_KEYS",
    "Blade",
    "BladeModel",
    "FanData",
    "Modes",
    "build_model",
    "fan",
    "mesh",
    "natural_modes",
]
