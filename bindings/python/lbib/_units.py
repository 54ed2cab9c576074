"""Conversion between lattice units (the ABI's: dx = dt = 1, density 1) and SI.

DESIGN.md: "Lattice units in the ABI; unit conversion lives in helpers." This is
the helper for Python hosts; `lbib run` applies the same factors to a scene's
`[units]` (docs/scenes.md). A quantity of dimension L^a T^b M^c converts with
dx^a dt^b (rho dx^3)^c, so every kind below is one triple (a, b, c):

    u = lbib.Units(dx=1e-6, dt=1e-7, rho=1000.0)     # 1 um, 0.1 us, water
    u.tau(1e-6)                  # kinematic viscosity 1e-6 m^2/s -> tau = 0.8
    u.to_lattice("velocity", 1e-3)   # 1 mm/s -> 1e-4 lattice units
    u.to_si("bending", 1e-3)     # kappa_B of 1e-3 lattice units -> J

Kinds: length, time, velocity, acceleration, viscosity (kinematic), density,
mass, force, force_density, pressure (also the volume modulus kv), energy (also
kT and the bending modulus kb), surface_modulus (ks, kalpha, ka, k_tether: N/m),
friction (LBIB_MESH_FRICTION: kg/s), shear_rate.
"""
from __future__ import annotations

import math

# (length, time, mass) exponents of each kind
DIMENSIONS = {
    "length": (1, 0, 0),
    "time": (0, 1, 0),
    "velocity": (1, -1, 0),
    "acceleration": (1, -2, 0),
    "viscosity": (2, -1, 0),
    "density": (-3, 0, 1),
    "mass": (0, 0, 1),
    "force": (1, -2, 1),
    "force_density": (-2, -2, 1),
    "pressure": (-1, -2, 1),
    "energy": (2, -2, 1),
    "surface_modulus": (0, -2, 1),
    "friction": (0, -1, 1),
    "shear_rate": (0, -1, 0),
}
ALIASES = {"kv": "pressure", "kb": "energy", "kT": "energy", "ks": "surface_modulus",
           "kalpha": "surface_modulus", "ka": "surface_modulus", "k_tether": "surface_modulus",
           "bending": "energy", "temperature": "energy", "node_mass": "mass"}


class Units:
    """Lattice spacing dx (m), time step dt (s) and the density rho (kg/m^3) of
    lattice density 1. Each must be finite and > 0."""

    def __init__(self, dx, dt, rho=1000.0):
        for name, v in (("dx", dx), ("dt", dt), ("rho", rho)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"Units: {name} must be a finite number > 0, got {v!r}")
        self.dx, self.dt, self.rho = float(dx), float(dt), float(rho)

    def __repr__(self):
        return f"Units(dx={self.dx!r}, dt={self.dt!r}, rho={self.rho!r})"

    def factor(self, kind):
        """SI value of one lattice unit of `kind` (see the module's list)."""
        k = ALIASES.get(kind, kind)
        if k not in DIMENSIONS:
            raise ValueError(f"Units: unknown kind {kind!r}; known: {', '.join(sorted(DIMENSIONS))}")
        a, b, c = DIMENSIONS[k]
        return self.dx ** a * self.dt ** b * (self.rho * self.dx ** 3) ** c

    def to_si(self, kind, value):
        return value * self.factor(kind)

    def to_lattice(self, kind, value):
        return value / self.factor(kind)

    def tau(self, nu):
        """Relaxation time for a kinematic viscosity nu in m^2/s: 3 nu dt/dx^2 + 1/2."""
        return 3.0 * self.to_lattice("viscosity", nu) + 0.5

    def viscosity(self, tau):
        """Kinematic viscosity in m^2/s of a relaxation time tau (> 1/2)."""
        if not tau > 0.5:
            raise ValueError(f"Units: tau must be > 1/2, got {tau!r}")
        return self.to_si("viscosity", (tau - 0.5) / 3.0)
