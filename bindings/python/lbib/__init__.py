"""lbib — lattice Boltzmann + immersed boundary simulations from Python.

A pure-ctypes binding of liblbib's C ABI (include/lbib/lbib.h):

    import numpy as np, lbib
    with lbib.Sim((32, 32, 32), tau=0.8) as sim:
        ring = sim.add_mesh(np.array([[16.0, 16.0, 16.0], [17.0, 16.0, 16.0]]))
        ring.set_forces(np.full((2, 3), 1e-4))
        sim.step(100)
        u = sim.copy("velocity")            # (nz, ny, nx, 3), a copy
        v = sim.view("density")             # zero-copy; v.array raises after the next step

Fields are NumPy arrays in the library's layout: (nz, ny, nx, 3) for vectors and
(nz, ny, nx) for scalars, so u[z, y, x] is the velocity of node (x, y, z).
Failed calls raise a subclass of LbibError (`.status`, message of lbib_last_error()).
The library is found through LBIB_LIBRARY, next to the package, on the system path,
or in the source checkout's build tree (see lbib._capi). `lbib.capi` is the low
layer: every C function with its argtypes declared. `lbib.Units(dx, dt, rho)`
converts between the ABI's lattice units and SI.
"""
from ._capi import *  # noqa: F401,F403  (the LBIB_* constants)
from ._capi import (ERRORS, FileFormatError, FileIOError, InternalError, InvalidArgumentError, LbibError,
                    NotSupportedError, OutOfMemoryError, StaleViewError, StateError, UnstableError, capi,
                    find_library, last_error, status_string)
from ._sim import FIELDS, MESH_KEYS, MODELS, OPTIONS, REPORTS, Mesh, Sim, View
from ._units import Units

__version__ = capi.lbib_version_string().decode()


def version():
    """The loaded library's version string."""
    return capi.lbib_version_string().decode()


def abi_version():
    return capi.lbib_abi_version()


__all__ = ["Sim", "Mesh", "View", "LbibError", "InvalidArgumentError", "OutOfMemoryError", "StateError",
           "FileIOError", "UnstableError", "NotSupportedError", "FileFormatError", "InternalError",
           "StaleViewError", "ERRORS", "capi", "find_library", "last_error", "status_string", "version",
           "abi_version", "FIELDS", "MESH_KEYS", "MODELS", "OPTIONS", "REPORTS", "Units"]
