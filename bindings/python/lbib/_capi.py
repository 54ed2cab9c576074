"""The low layer: liblbib loaded with ctypes, every symbol declared at load time.

`SIGNATURES` is the one table of restype/argtypes; tests/bindings/test_python.py
compares it (and the loaded function objects) with include/lbib/lbib.h, so a function
added to the header without an entry here fails the tests.

The library is found, in this order, at
  1. the full path in the environment variable LBIB_LIBRARY;
  2. a liblbib.so* next to this package (a bundled copy);
  3. the system's search path (ctypes.util.find_library("lbib"), i.e. an installed
     liblbib.so.1 known to ldconfig);
  4. the newest build tree of the source checkout this package sits in
     (<repo>/build*/lib/liblbib.so*).
"""
from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os
from ctypes import POINTER, c_char_p, c_double, c_int32, c_int64, c_uint8, c_uint64

# ---- the header's enums, version and option kinds (test_python.py compares them) --
# BEGIN GENERATED CONSTANTS (tools/bindings/sync_constants.py)
# enum lbib_status
LBIB_OK = 0
LBIB_EINVAL = -1
LBIB_ENOMEM = -2
LBIB_ESTATE = -3
LBIB_EIO = -4
LBIB_EUNSTABLE = -5
LBIB_ENOTSUP = -6
LBIB_EFORMAT = -7
LBIB_EINTERNAL = -8
# enum lbib_option
LBIB_OPT_TAU = 1
LBIB_OPT_COLLISION = 2
LBIB_OPT_TRT_MAGIC = 3
LBIB_OPT_STENCIL = 4
LBIB_OPT_BODY_FORCE = 5
LBIB_OPT_NUM_THREADS = 6
LBIB_OPT_PRECISION = 7
LBIB_OPT_VTK_FLOAT64 = 8
LBIB_OPT_VTK_COMPRESS = 9
LBIB_OPT_GUARD_INTERVAL = 10
LBIB_OPT_GUARD_ROLLBACK = 11
LBIB_OPT_GUARD_MAX_MACH = 12
LBIB_OPT_GUARD_DENSITY_MIN = 13
LBIB_OPT_GUARD_DENSITY_MAX = 14
LBIB_OPT_GUARD_MAX_NODE_SPEED = 15
LBIB_OPT_GUARD_MAX_STRETCH = 16
LBIB_OPT_MEMBRANE_INTERVAL = 17
LBIB_OPT_SLAB_BALANCE = 18
LBIB_OPT_TEMPERATURE = 19
LBIB_OPT_SEED = 20
# enum lbib_report
LBIB_REPORT_MAX_MACH = 100
LBIB_REPORT_TAU_MARGIN = 101
LBIB_REPORT_MASS = 102
LBIB_REPORT_MASS_DRIFT = 103
LBIB_REPORT_FORCE_BALANCE = 104
LBIB_REPORT_MAX_NODE_SPEED = 105
LBIB_REPORT_LAST_GOOD_STEP = 106
LBIB_REPORT_TIME_STEP = 107
LBIB_REPORT_TIME_FORCES = 108
LBIB_REPORT_TIME_SPREAD = 109
LBIB_REPORT_TIME_FLUID = 110
LBIB_REPORT_TIME_INTERP = 111
LBIB_REPORT_TIME_GUARDS = 112
LBIB_REPORT_TIME_WAIT = 113
# enum lbib_collision
LBIB_COLLISION_BGK = 0
LBIB_COLLISION_TRT = 1
LBIB_COLLISION_MRT = 2
# enum lbib_stencil
LBIB_STENCIL_PHI2 = 2
LBIB_STENCIL_PHI3 = 3
LBIB_STENCIL_PHI4 = 4
LBIB_STENCIL_PHI4C = 5
# enum lbib_precision
LBIB_PRECISION_DOUBLE = 0
LBIB_PRECISION_FLOAT = 1
# enum lbib_face
LBIB_FACE_XMIN = 0
LBIB_FACE_XMAX = 1
LBIB_FACE_YMIN = 2
LBIB_FACE_YMAX = 3
LBIB_FACE_ZMIN = 4
LBIB_FACE_ZMAX = 5
# enum lbib_boundary
LBIB_BC_PERIODIC = 0
LBIB_BC_WALL = 1
LBIB_BC_MOVING_WALL = 2
# enum lbib_field
LBIB_FIELD_DENSITY = 1
LBIB_FIELD_VELOCITY = 2
LBIB_FIELD_FORCE = 3
LBIB_FIELD_SOLID = 4
# enum lbib_mesh_key
LBIB_MESH_MODEL = 1
LBIB_MESH_KS = 2
LBIB_MESH_KALPHA = 3
LBIB_MESH_KB = 4
LBIB_MESH_KV = 5
LBIB_MESH_KA = 6
LBIB_MESH_K_TETHER = 7
LBIB_MESH_VOLUME = 8
LBIB_MESH_AREA = 9
LBIB_MESH_TAYLOR_D = 10
LBIB_MESH_INCLINATION = 11
LBIB_MESH_CENTRE_X = 12
LBIB_MESH_CENTRE_Y = 13
LBIB_MESH_CENTRE_Z = 14
LBIB_MESH_ENERGY_STRAIN = 15
LBIB_MESH_ENERGY_BENDING = 16
LBIB_MESH_ENERGY_VOLUME = 17
LBIB_MESH_ENERGY_AREA = 18
LBIB_MESH_ENERGY_TETHER = 19
LBIB_MESH_EDGE_MEAN = 20
LBIB_MESH_EDGE_MAX = 21
LBIB_MESH_REF_VOLUME = 22
LBIB_MESH_REF_AREA = 23
LBIB_MESH_VOLUME_DRIFT = 24
LBIB_MESH_AREA_DRIFT = 25
LBIB_MESH_MAX_STRETCH = 26
LBIB_MESH_MIN_AREA_RATIO = 27
LBIB_MESH_REFERENCE_SHARERS = 28
LBIB_MESH_FRICTION = 29
LBIB_MESH_NODE_MASS = 30
# enum lbib_model
LBIB_MODEL_NONE = 0
LBIB_MODEL_TETHER = 1
LBIB_MODEL_SKALAK = 2
LBIB_MODEL_NEO_HOOKEAN = 3

# The header's version macros these bindings were written against.
LBIB_VERSION_NUMBER = 100
LBIB_ABI_VERSION = 1

# Value kind of every simulation option (the header's "int:/real:/vec3:" comments).
OPTION_KIND = {
    LBIB_OPT_TAU: "real",
    LBIB_OPT_COLLISION: "int",
    LBIB_OPT_TRT_MAGIC: "real",
    LBIB_OPT_STENCIL: "int",
    LBIB_OPT_BODY_FORCE: "vec3",
    LBIB_OPT_NUM_THREADS: "int",
    LBIB_OPT_PRECISION: "int",
    LBIB_OPT_VTK_FLOAT64: "int",
    LBIB_OPT_VTK_COMPRESS: "int",
    LBIB_OPT_GUARD_INTERVAL: "int",
    LBIB_OPT_GUARD_ROLLBACK: "int",
    LBIB_OPT_GUARD_MAX_MACH: "real",
    LBIB_OPT_GUARD_DENSITY_MIN: "real",
    LBIB_OPT_GUARD_DENSITY_MAX: "real",
    LBIB_OPT_GUARD_MAX_NODE_SPEED: "real",
    LBIB_OPT_GUARD_MAX_STRETCH: "real",
    LBIB_OPT_MEMBRANE_INTERVAL: "int",
    LBIB_OPT_SLAB_BALANCE: "int",
    LBIB_OPT_TEMPERATURE: "real",
    LBIB_OPT_SEED: "int",
}
# END GENERATED CONSTANTS

class lbib_sim(ctypes.Structure):
    """The opaque simulation handle; only POINTER(lbib_sim) is ever used."""


SimPtr = POINTER(lbib_sim)
_d = POINTER(c_double)
_i32 = POINTER(c_int32)
_i64 = POINTER(c_int64)
_u64 = POINTER(c_uint64)

# name: (restype, argtypes)
SIGNATURES = {
    "lbib_version_string": (c_char_p, []),
    "lbib_version_number": (c_int32, []),
    "lbib_abi_version": (c_int32, []),
    "lbib_status_string": (c_char_p, [c_int32]),
    "lbib_last_error": (c_char_p, []),
    "lbib_sim_create": (c_int32, [POINTER(SimPtr), c_int64, c_int64, c_int64]),
    "lbib_sim_destroy": (None, [SimPtr]),
    "lbib_sim_set_int": (c_int32, [SimPtr, c_int32, c_int64]),
    "lbib_sim_set_real": (c_int32, [SimPtr, c_int32, c_double]),
    "lbib_sim_set_vec3": (c_int32, [SimPtr, c_int32, _d]),
    "lbib_sim_get_int": (c_int32, [SimPtr, c_int32, _i64]),
    "lbib_sim_get_real": (c_int32, [SimPtr, c_int32, _d]),
    "lbib_sim_get_vec3": (c_int32, [SimPtr, c_int32, _d]),
    "lbib_sim_set_boundary": (c_int32, [SimPtr, c_int32, c_int32, _d]),
    "lbib_sim_get_boundary": (c_int32, [SimPtr, c_int32, _i32, _d]),
    "lbib_sim_set_solid": (c_int32, [SimPtr, POINTER(c_uint8), c_int64]),
    "lbib_sim_step": (c_int32, [SimPtr, c_int64]),
    "lbib_sim_get_step": (c_int32, [SimPtr, _i64]),
    "lbib_sim_get_size": (c_int32, [SimPtr, _i64, _i64, _i64]),
    "lbib_sim_copy_field": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_sim_set_field": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_sim_view_field": (c_int32, [SimPtr, c_int32, POINTER(_d), _i64, _u64]),
    "lbib_sim_get_generation": (c_int32, [SimPtr, _u64]),
    "lbib_mesh_add": (c_int32, [SimPtr, _d, c_int64, _i32, c_int64, _i32]),
    "lbib_mesh_add_sphere": (c_int32, [SimPtr, _d, c_double, c_int32, _i32]),
    "lbib_mesh_add_rbc": (c_int32, [SimPtr, _d, c_double, c_int32, _i32]),
    "lbib_mesh_add_ellipsoid": (c_int32, [SimPtr, _d, _d, c_int32, _i32]),
    "lbib_mesh_load": (c_int32, [SimPtr, c_char_p, _i32]),
    "lbib_mesh_set_reference": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_mesh_count": (c_int32, [SimPtr, _i64]),
    "lbib_mesh_get_ids": (c_int32, [SimPtr, _i32, c_int64]),
    "lbib_mesh_get_size": (c_int32, [SimPtr, c_int32, _i64, _i64]),
    "lbib_mesh_copy_triangles": (c_int32, [SimPtr, c_int32, _i32, c_int64]),
    "lbib_mesh_remove": (c_int32, [SimPtr, c_int32]),
    "lbib_mesh_set_int": (c_int32, [SimPtr, c_int32, c_int32, c_int64]),
    "lbib_mesh_get_int": (c_int32, [SimPtr, c_int32, c_int32, _i64]),
    "lbib_mesh_set_real": (c_int32, [SimPtr, c_int32, c_int32, c_double]),
    "lbib_mesh_get_real": (c_int32, [SimPtr, c_int32, c_int32, _d]),
    "lbib_mesh_set_forces": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_mesh_set_positions": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_mesh_set_velocities": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_mesh_set_anchors": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_mesh_copy_positions": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_mesh_copy_velocities": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_mesh_copy_forces": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_mesh_eval_forces": (c_int32, [SimPtr, c_int32, _d, c_int64]),
    "lbib_write_vtk": (c_int32, [SimPtr, c_char_p]),
    "lbib_checkpoint_save": (c_int32, [SimPtr, c_char_p]),
    "lbib_checkpoint_load": (c_int32, [POINTER(SimPtr), c_char_p]),
}


# ---- errors -----------------------------------------------------------------------
class LbibError(Exception):
    """A failed lbib call. `.status` is the lbib_status code, `.function` the C
    function the message names, str(e) the message of lbib_last_error()."""

    status = None

    def __init__(self, message, status=None):
        super().__init__(message)
        if status is not None:
            self.status = status
        self.message = message
        head = message.split(":", 1)[0]
        self.function = head if head.startswith("lbib_") else None


class InvalidArgumentError(LbibError, ValueError):
    """LBIB_EINVAL: NULL, out of range, NaN, bad length, unknown id."""
    status = LBIB_EINVAL


class OutOfMemoryError(LbibError, MemoryError):
    """LBIB_ENOMEM: an allocation failed or a size overflows."""
    status = LBIB_ENOMEM


class StateError(LbibError):
    """LBIB_ESTATE: not allowed in the current state (e.g. a lattice change after a step)."""
    status = LBIB_ESTATE


class FileIOError(LbibError, OSError):
    """LBIB_EIO: a file could not be opened, read, written or renamed."""
    status = LBIB_EIO


class UnstableError(LbibError, ArithmeticError):
    """LBIB_EUNSTABLE: the simulation became unstable; the failing step was not taken."""
    status = LBIB_EUNSTABLE


class NotSupportedError(LbibError):
    """LBIB_ENOTSUP: valid request that this build or model does not support."""
    status = LBIB_ENOTSUP


class FileFormatError(LbibError, ValueError):
    """LBIB_EFORMAT: a file's content is malformed, truncated or of another version."""
    status = LBIB_EFORMAT


class InternalError(LbibError):
    """LBIB_EINTERNAL: a bug in lbib (please report it)."""
    status = LBIB_EINTERNAL


class StaleViewError(StateError):
    """A View read after the simulation changed (a step, a setter, a mesh change) or
    was closed. Raised by the bindings, not by the library."""


ERRORS = {c.status: c for c in (InvalidArgumentError, OutOfMemoryError, StateError, FileIOError,
                                UnstableError, NotSupportedError, FileFormatError, InternalError)}


def error_for(status, message):
    cls = ERRORS.get(status, LbibError)
    return cls(message, status)


# ---- loading ----------------------------------------------------------------------
def find_library():
    """The path (or soname) of liblbib that will be loaded; see the module docstring."""
    env = os.environ.get("LBIB_LIBRARY")
    if env:
        if not os.path.isfile(env):
            raise ImportError(f"lbib: LBIB_LIBRARY={env!r} is not a file")
        return env
    here = os.path.dirname(os.path.abspath(__file__))
    for name in ("liblbib.so.%d" % LBIB_ABI_VERSION, "liblbib.so", "liblbib.dylib", "lbib.dll"):
        p = os.path.join(here, name)
        if os.path.isfile(p):
            return p
    found = ctypes.util.find_library("lbib")
    if found:
        return found
    root = os.path.normpath(os.path.join(here, "..", "..", ".."))
    cands = [p for p in glob.glob(os.path.join(root, "build*", "lib", "liblbib.so*")) if os.path.isfile(p)]
    if cands:
        return max(cands, key=os.path.getmtime)
    raise ImportError("lbib: cannot find liblbib; set LBIB_LIBRARY to the full path of liblbib.so")


class _Missing:
    """Stands for a header function that the loaded library lacks (an older liblbib)."""

    def __init__(self, name, path):
        self.__name__ = name
        self._path = path

    def __call__(self, *args):
        raise NotSupportedError(f"{self.__name__}: not in the loaded library {self._path} (older than these "
                                "bindings?)", LBIB_ENOTSUP)


class _CAPI:
    """Namespace of the declared C functions: capi.lbib_sim_step(sim, 1) etc."""

    def __init__(self, path):
        self.path = path
        self.dll = ctypes.CDLL(path)
        self.missing = []
        for name, (res, args) in SIGNATURES.items():
            try:
                fn = getattr(self.dll, name)
            except AttributeError:
                self.missing.append(name)
                setattr(self, name, _Missing(name, path))
                continue
            fn.restype = res
            fn.argtypes = args
            setattr(self, name, fn)


def _load():
    path = find_library()
    try:
        api = _CAPI(path)
    except OSError as e:
        raise ImportError(f"lbib: cannot load {path}: {e}") from e
    abi = api.lbib_abi_version()
    if abi != LBIB_ABI_VERSION:
        raise ImportError(f"lbib: {path} has ABI version {abi}, these bindings need {LBIB_ABI_VERSION}")
    return api


capi = _load()


def last_error():
    """The message of the last failed lbib call on this thread."""
    return capi.lbib_last_error().decode("utf-8", "replace")


def status_string(status):
    return capi.lbib_status_string(status).decode("utf-8", "replace")


def check(status):
    """Raise the LbibError subclass of a failed status, with lbib_last_error()."""
    if status != LBIB_OK:
        raise error_for(status, last_error())
    return status


def fsencode(path):
    """A file name as the NUL-terminated bytes the C API wants."""
    b = os.fsencode(path)
    if b"\0" in b:
        raise InvalidArgumentError(f"path {path!r} contains a NUL character", LBIB_EINVAL)
    return b
