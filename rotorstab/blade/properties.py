"""The blade: span-wise tables of mass and stiffness, root condition, speed.

A :class:`Blade` is what a blade file describes (``rotorstab.sweep.blade_file`` reads
it): stations ``r`` (m from the rotation axis, strictly increasing) and at each station
the mass per length, the bending stiffnesses about the section's two principal axes,
torsion and axial stiffness, the built-in twist and the optional section inertia; the
properties vary linearly between stations. Units are SI throughout (m, kg/m, N m², N,
rad); frequencies come out in rad/s and Hz.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rotorstab.errors import ConfigError

__all__ = ["ROOT_CONDITIONS", "STATION_KEYS", "Blade"]

#: Root conditions: which root displacements are held.
#: ``cantilever`` holds all six (u, v, v', w, w', φ); ``flap-hinge`` frees the flap slope
#: w'; ``hinged`` frees the flap slope and the lag slope v' (flap and lag hinges at the
#: root, pitch held by the control system in every case).
ROOT_CONDITIONS = ("cantilever", "flap-hinge", "hinged")

#: Span-wise tables: name -> (required, what it is).
STATION_KEYS = {
    "r": (True, "m from the rotation axis, strictly increasing"),
    "mass": (True, "kg/m, > 0"),
    "ei_flap": (True, "N m², bending about the chord (out of the section's plane), > 0"),
    "ei_lag": (True, "N m², bending in the chord's direction, > 0"),
    "gj": (False, "N m², > 0; omitted: torsionally rigid"),
    "ea": (False, "N, > 0; omitted: axially rigid"),
    "twist": (False, "rad, built-in twist (nose up > 0); default 0"),
    "mass_offset": (False, "m, mass centroid ahead of the elastic axis; default 0"),
    "inertia_radius": (False, "m, polar mass radius of gyration about the elastic axis"),
    "inertia_radius_flap": (False, "m, its part about the chord line; default 0"),
}


@dataclass(frozen=True)
class Blade:
    """A rotating blade's properties (validated on construction).

    Parameters
    ----------
    name : str
    radius : float
        Rotor radius R (m): the blade's tip.
    root : float
        Distance (m) from the rotation axis to the blade's root (cantilever or hinge).
    rpm : float
        Nominal rotor speed (rev/min), > 0.
    root_condition : str
        One of :data:`ROOT_CONDITIONS`.
    stations : dict of str -> ndarray, shape (n,)
        Span-wise tables (:data:`STATION_KEYS`); they must cover [root, radius].
    collective : float
        Pitch (rad) added to the twist everywhere.
    precone : float
        Precone angle (rad) of the blade axis above the plane of rotation, |β_p| < π/4;
        not combined with a mass offset.
    chord, air_density, lift_slope : float or None
        Aerodynamics for the Lock number (all three or none).
    """

    name: str
    radius: float
    root: float
    rpm: float
    root_condition: str
    stations: dict[str, np.ndarray]
    collective: float = 0.0
    precone: float = 0.0
    chord: float | None = None
    air_density: float | None = None
    lift_slope: float | None = None
    source: str = field(default="<blade>", compare=False)

    def __post_init__(self) -> None:
        def fail(key: str, problem: str) -> None:
            raise ConfigError(f"{self.source}: {key}: {problem}")

        if not (np.isfinite(self.radius) and self.radius > 0):
            fail("radius", f"{self.radius!r} must be a positive length (m)")
        if not (np.isfinite(self.root) and 0 <= self.root < self.radius):
            fail("root", f"{self.root!r} must lie in [0, radius)")
        if not (np.isfinite(self.rpm) and 0 < self.rpm <= 1e6):
            fail("rpm", f"{self.rpm!r} must be a speed in (0, 1e6] rev/min")
        if self.root_condition not in ROOT_CONDITIONS:
            fail(
                "root_condition", f"{self.root_condition!r}; allowed: {', '.join(ROOT_CONDITIONS)}"
            )
        if not np.isfinite(self.collective):
            fail("collective", "must be a finite angle (rad)")
        if not (np.isfinite(self.precone) and abs(self.precone) < np.pi / 4):
            fail("precone", f"{self.precone!r} must be an angle (rad) with |precone| < π/4")
        aero = (self.chord, self.air_density, self.lift_slope)
        if any(a is not None for a in aero):
            if any(a is None for a in aero):
                fail("chord", "chord, air_density and lift_slope go together (all or none)")
            for key, a in zip(("chord", "air_density", "lift_slope"), aero, strict=True):
                if not (np.isfinite(a) and a > 0):
                    fail(key, f"{a!r} must be positive")
        st = self.stations
        unknown = set(st) - set(STATION_KEYS)
        if unknown:
            fail(f"stations.{sorted(unknown)[0]}", "unknown table")
        for key, (required, _what) in STATION_KEYS.items():
            if required and key not in st:
                fail(f"stations.{key}", "missing")
        r = st["r"]
        n = len(r)
        if n < 2:
            fail("stations.r", "needs at least two stations")
        for key, values in st.items():
            if values.shape != (n,):
                fail(f"stations.{key}", f"has {values.size} values, stations.r has {n}")
            if not np.all(np.isfinite(values)):
                fail(f"stations.{key}", "values must be finite numbers")
        if np.any(np.diff(r) <= 0):
            fail("stations.r", "must be strictly increasing")
        if r[0] > self.root + 1e-12 * self.radius or r[-1] < self.radius * (1 - 1e-12):
            fail("stations.r", f"[{r[0]}, {r[-1]}] must cover [root, radius] = "
                 f"[{self.root}, {self.radius}]")  # fmt: skip
        for key in ("mass", "ei_flap", "ei_lag", "gj", "ea", "inertia_radius"):
            if key in st and np.any(st[key] <= 0):
                fail(f"stations.{key}", "must be > 0 at every station")
        if "inertia_radius_flap" in st:
            k1 = st["inertia_radius_flap"]
            if "inertia_radius" not in st:
                fail("stations.inertia_radius_flap", "needs stations.inertia_radius")
            if np.any(k1 < 0) or np.any(k1 > st["inertia_radius"]):
                fail("stations.inertia_radius_flap", "must lie in [0, inertia_radius]")
        if "mass_offset" in st and np.any(st["mass_offset"] != 0):
            if "inertia_radius" not in st:
                fail("stations.mass_offset", "needs stations.inertia_radius (≥ |mass_offset|)")
            if np.any(np.abs(st["mass_offset"]) >= st["inertia_radius"]):
                # The section's mass matrix [[m, m e], [m e, m k²]] must be positive.
                fail("stations.mass_offset", "|mass_offset| must be < inertia_radius")
            if "gj" not in st:
                fail("stations.mass_offset", "needs stations.gj (torsion)")
            if self.precone != 0:
                fail(
                    "stations.mass_offset",
                    "with a precone is not modelled (precone 0 or no offset)",
                )

    @property
    def omega(self) -> float:
        """Nominal rotor speed Ω (rad/s)."""
        return self.rpm * np.pi / 30.0

    @property
    def has_torsion(self) -> bool:
        """Torsion is a degree of freedom: GJ given and the section has polar inertia."""
        return "gj" in self.stations and "inertia_radius" in self.stations

    @property
    def has_axial(self) -> bool:
        """Axial stretching is a degree of freedom (EA given)."""
        return "ea" in self.stations

    def table(self, key: str, x: np.ndarray) -> np.ndarray:
        """A span-wise property at radii ``x`` (m), linear between stations.

        Parameters
        ----------
        key : str
            A key of :data:`STATION_KEYS`; an omitted optional table is 0.
        x : ndarray
            Radii in [root, radius].

        Returns
        -------
        ndarray, shape of ``x``
        """
        if key not in self.stations:
            return np.zeros_like(np.asarray(x, dtype=float))
        return np.interp(x, self.stations["r"], self.stations[key])

    def pitch(self, x: np.ndarray) -> np.ndarray:
        """Total section angle β = twist + collective (rad) at radii ``x``."""
        return self.table("twist", x) + self.collective

    def flap_inertia(self) -> float:
        """∫ m r² dr over the blade (kg m²), the rigid blade's flap inertia about the axis."""
        r = self.stations["r"]
        x = np.unique(
            np.concatenate([[self.root, self.radius], r[(r > self.root) & (r < self.radius)]])
        )
        nodes, weights = np.polynomial.legendre.leggauss(3)  # exact: m linear, m r² cubic
        a, b = x[:-1, None], x[1:, None]
        s = 0.5 * (a + b) + 0.5 * (b - a) * nodes
        return float(np.sum(0.5 * (b - a) * weights * self.table("mass", s) * s**2))

    def lock_number(self) -> float | None:
        """γ = ρ a c R⁴ / I, with I from :meth:`flap_inertia`; None without aerodynamics."""
        if self.chord is None:
            return None
        return (
            self.air_density * self.lift_slope * self.chord * self.radius**4 / self.flap_inertia()
        )
