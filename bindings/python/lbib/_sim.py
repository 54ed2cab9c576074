"""The high layer: Sim, Mesh and View over the ctypes declarations of _capi."""
from __future__ import annotations

import ctypes
from ctypes import POINTER, byref, c_double, c_int32, c_int64, c_uint8, c_uint64

import numpy as np

from . import _capi as C
from ._capi import StaleViewError, capi, check

_dp = POINTER(c_double)

FIELDS = {"density": C.LBIB_FIELD_DENSITY, "velocity": C.LBIB_FIELD_VELOCITY,
          "force": C.LBIB_FIELD_FORCE, "solid": C.LBIB_FIELD_SOLID}
_COMPONENTS = {C.LBIB_FIELD_DENSITY: 1, C.LBIB_FIELD_VELOCITY: 3, C.LBIB_FIELD_FORCE: 3, C.LBIB_FIELD_SOLID: 1}
FACES = {"xmin": C.LBIB_FACE_XMIN, "xmax": C.LBIB_FACE_XMAX, "ymin": C.LBIB_FACE_YMIN,
         "ymax": C.LBIB_FACE_YMAX, "zmin": C.LBIB_FACE_ZMIN, "zmax": C.LBIB_FACE_ZMAX}
BOUNDARIES = {"periodic": C.LBIB_BC_PERIODIC, "wall": C.LBIB_BC_WALL, "moving_wall": C.LBIB_BC_MOVING_WALL}


def _names(prefix):
    """{"tau": LBIB_OPT_TAU, ...}: the header's names without prefix, in lower case."""
    return {name[len(prefix):].lower(): value for name, value in vars(C).items()
            if name.startswith(prefix) and name.isupper()}


OPTIONS = _names("LBIB_OPT_")
REPORTS = _names("LBIB_REPORT_")
# Names for the integer values of some options, so that Sim(..., collision="bgk") reads well.
OPTION_VALUES = {
    C.LBIB_OPT_COLLISION: {"bgk": C.LBIB_COLLISION_BGK, "trt": C.LBIB_COLLISION_TRT, "mrt": C.LBIB_COLLISION_MRT},
    C.LBIB_OPT_STENCIL: {"phi2": C.LBIB_STENCIL_PHI2, "phi3": C.LBIB_STENCIL_PHI3, "phi4": C.LBIB_STENCIL_PHI4,
                         "phi4c": C.LBIB_STENCIL_PHI4C},
    C.LBIB_OPT_PRECISION: {"double": C.LBIB_PRECISION_DOUBLE, "float": C.LBIB_PRECISION_FLOAT},
}
MESH_KEYS = _names("LBIB_MESH_")
MODELS = {"none": C.LBIB_MODEL_NONE, "tether": C.LBIB_MODEL_TETHER, "skalak": C.LBIB_MODEL_SKALAK,
          "neo_hookean": C.LBIB_MODEL_NEO_HOOKEAN}


_RANGE = {32: (-(2**31), 2**31 - 1), 64: (-(2**63), 2**63 - 1)}


def _int(v, what, bits=64):
    """v as a Python int that fits the C integer it is passed as (ctypes would wrap
    2**64 + 3 to 3 without a word); a float or other non-integer is refused too."""
    if isinstance(v, np.bool_):
        v = bool(v)
    if not isinstance(v, (int, np.integer)):  # (bool is an int: True is 1)
        raise C.InvalidArgumentError(f"{what} must be an integer, got {v!r}", C.LBIB_EINVAL)
    lo, hi = _RANGE[bits]
    if not lo <= int(v) <= hi:
        raise C.InvalidArgumentError(f"{what} = {int(v)} does not fit a {bits}-bit integer", C.LBIB_EINVAL)
    return int(v)


def _key(table, what, k):
    if isinstance(k, str):
        try:
            return table[k.lower()]
        except KeyError:
            raise C.InvalidArgumentError(f"unknown {what} {k!r}; one of {sorted(table)}", C.LBIB_EINVAL) from None
    return _int(k, what, 32)


def _doubles(a):
    """a as a C-contiguous float64 array and a pointer to it (keep the array alive)."""
    arr = np.ascontiguousarray(a, dtype=np.float64)
    return arr, arr.ctypes.data_as(_dp)


def _vec3(a, what):
    """Exactly 3 doubles: the C API reads 3 values from such a pointer, unchecked."""
    arr, p = _doubles(a)
    if arr.size != 3:
        raise C.InvalidArgumentError(f"{what} needs 3 values, got {arr.size}", C.LBIB_EINVAL)
    return arr, p


def _rows3(a, what):
    """An (n, 3) array of doubles (any shape with a multiple of 3 values)."""
    arr, p = _doubles(a)
    if arr.size % 3:
        raise C.InvalidArgumentError(f"{what} needs 3 values per node, got {arr.size} values", C.LBIB_EINVAL)
    return arr, p


class _Handle:
    """Owns one lbib_sim*. Destroyed when the last reference goes: the Sim's, or that of
    an array taken from one of its views (so such an array never points at freed
    memory, even after Sim.close())."""

    __slots__ = ("ptr",)
    _destroy = capi.lbib_sim_destroy  # bound now: module globals may be gone at shutdown

    def __init__(self, ptr):
        self.ptr = ptr

    def __del__(self):
        if self.ptr:
            type(self)._destroy(self.ptr)
            self.ptr = None


class Sim:
    """A simulation of nx*ny*nz cells (all faces periodic, fluid at rest, TRT, tau = 1).

        with lbib.Sim((nx, ny, nz), tau=0.8, stencil="phi4") as sim:
            sim.set_boundary("ymin", "wall"); sim.set_boundary("ymax", "wall")
            sim.set_option("body_force", (1e-6, 0, 0))
            sim.step(100)
            u = sim.copy("velocity")          # NumPy (nz, ny, nx, 3), a copy

    Keyword arguments are options (see set_option). close() is idempotent; a closed
    Sim passes NULL to the library, which refuses with InvalidArgumentError. Every
    failed call raises the LbibError subclass of its status with the library's
    message, and changes nothing.
    """

    def __init__(self, shape, **options):
        nx, ny, nz = (_int(n, "shape") for n in shape)
        ptr = C.SimPtr()
        check(capi.lbib_sim_create(byref(ptr), nx, ny, nz))
        self._h = _Handle(ptr)
        self._shape = (nx, ny, nz)
        for k, v in options.items():
            self.set_option(k, v)

    @classmethod
    def load(cls, path):
        """A new Sim from a checkpoint file written by save()."""
        ptr = C.SimPtr()
        check(capi.lbib_checkpoint_load(byref(ptr), C.fsencode(path)))
        self = cls.__new__(cls)
        self._h = _Handle(ptr)
        nx, ny, nz = c_int64(), c_int64(), c_int64()
        check(capi.lbib_sim_get_size(ptr, byref(nx), byref(ny), byref(nz)))
        self._shape = (nx.value, ny.value, nz.value)
        return self

    # ---- life cycle ----
    @property
    def _ptr(self):
        return self._h.ptr if self._h is not None else None

    def close(self):
        """Destroy the simulation (idempotent). Views expire; arrays already taken from
        views keep the memory alive until they are gone."""
        self._h = None

    @property
    def closed(self):
        return self._h is None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __repr__(self):
        state = "closed" if self.closed else f"step {self.step_count}"
        return f"<lbib.Sim {self._shape[0]}x{self._shape[1]}x{self._shape[2]}, {state}>"

    # ---- sizes and counters ----
    @property
    def shape(self):
        """(nx, ny, nz)."""
        return self._shape

    @property
    def cells(self):
        return self._shape[0] * self._shape[1] * self._shape[2]

    def field_shape(self, field):
        """NumPy shape of a field: (nz, ny, nx, 3) or (nz, ny, nx)."""
        nx, ny, nz = self._shape
        f = _key(FIELDS, "field", field)
        comps = _COMPONENTS.get(f, 1)
        return (nz, ny, nx, 3) if comps == 3 else (nz, ny, nx)

    @property
    def step_count(self):
        out = c_int64()
        check(capi.lbib_sim_get_step(self._ptr, byref(out)))
        return out.value

    @property
    def generation(self):
        out = c_uint64()
        check(capi.lbib_sim_get_generation(self._ptr, byref(out)))
        return out.value

    # ---- options ----
    def set_option(self, key, value):
        """Set an option by name ("tau", "collision", "stencil", "body_force", ...) or by
        LBIB_OPT_* key. Integer options take their names too: collision="bgk",
        stencil="phi4", precision="float"."""
        k = _key(OPTIONS, "option", key)
        kind = C.OPTION_KIND.get(k)
        if kind == "real":
            check(capi.lbib_sim_set_real(self._ptr, k, float(value)))
        elif kind == "vec3":
            v, p = _vec3(value, f"option {key!r}")
            check(capi.lbib_sim_set_vec3(self._ptr, k, p))
        else:  # int, or a key unknown to the bindings: let the library judge it
            if isinstance(value, str):
                value = _key(OPTION_VALUES.get(k, {}), f"value of option {key!r}", value)
            check(capi.lbib_sim_set_int(self._ptr, k, _int(value, f"option {key!r}")))

    def get_option(self, key):
        """Read an option back: a float, an int, or for vector options ("body_force") a
        numpy array of 3."""
        k = _key(OPTIONS, "option", key)
        if C.OPTION_KIND.get(k) == "real":
            out = c_double()
            check(capi.lbib_sim_get_real(self._ptr, k, byref(out)))
        elif C.OPTION_KIND.get(k) == "vec3":
            v = np.zeros(3)
            check(capi.lbib_sim_get_vec3(self._ptr, k, v.ctypes.data_as(_dp)))
            return v
        else:
            out = c_int64()
            check(capi.lbib_sim_get_int(self._ptr, k, byref(out)))
        return out.value

    def report(self, key):
        """A self-report figure by name ("max_mach", "mass_drift", "force_balance", ...) or
        LBIB_REPORT_* key, computed when asked."""
        out = c_double()
        check(capi.lbib_sim_get_real(self._ptr, _key(REPORTS, "report", key), byref(out)))
        return out.value

    def set_boundary(self, face, kind, velocity=None):
        """face "xmin".."zmax", kind "periodic" | "wall" | "moving_wall" (with velocity)."""
        f = _key(FACES, "face", face)
        b = _key(BOUNDARIES, "boundary kind", kind)
        if velocity is None:
            check(capi.lbib_sim_set_boundary(self._ptr, f, b, None))
        else:
            v, p = _vec3(velocity, "velocity")
            check(capi.lbib_sim_set_boundary(self._ptr, f, b, p))

    def boundary(self, face):
        """(kind, velocity) of a face: kind as LBIB_BC_* value, velocity a numpy array of 3."""
        f = _key(FACES, "face", face)
        kind, v = c_int32(), np.zeros(3)
        check(capi.lbib_sim_get_boundary(self._ptr, f, byref(kind), v.ctypes.data_as(_dp)))
        return kind.value, v

    def set_solid(self, mask):
        """Solid cells from a mask of shape (nz, ny, nx) (anything nonzero is solid)."""
        m = np.ascontiguousarray(np.asarray(mask) != 0, dtype=np.uint8)
        check(capi.lbib_sim_set_solid(self._ptr, m.ctypes.data_as(POINTER(c_uint8)), m.size))

    # ---- stepping and fields ----
    def step(self, nsteps=1):
        check(capi.lbib_sim_step(self._ptr, _int(nsteps, "nsteps")))

    def copy(self, field):
        """A copy of a field as a NumPy array (nz, ny, nx, 3) or (nz, ny, nx)."""
        f = _key(FIELDS, "field", field)
        shape = self.field_shape(f) if f in _COMPONENTS else (self.cells,)
        out = np.empty(shape, dtype=np.float64)
        check(capi.lbib_sim_copy_field(self._ptr, f, out.ctypes.data_as(_dp), out.size))
        return out

    def set_field(self, field, values):
        """Set DENSITY, VELOCITY (re-initialises the populations) or the host FORCE field
        from an array of the field's shape (its size must match)."""
        f = _key(FIELDS, "field", field)
        v, p = _doubles(values)
        check(capi.lbib_sim_set_field(self._ptr, f, p, v.size))

    def view(self, field):
        """A zero-copy, read-only View of a field, valid until the simulation next changes."""
        return View(self, field)

    # ---- meshes ----
    def add_mesh(self, xyz, triangles=None):
        """Add a mesh from node positions (n, 3) and triangles (m, 3) of 0-based indices,
        or marker points without triangles. Returns a Mesh."""
        x, px = _rows3(xyz, "xyz")
        out = c_int32()
        if triangles is None or np.size(triangles) == 0:
            check(capi.lbib_mesh_add(self._ptr, px, x.size // 3, None, 0, byref(out)))
        else:
            t0 = np.asarray(triangles)
            # (indices as given: a float index or one beyond int32 would be cut silently)
            if t0.size and not np.issubdtype(t0.dtype, np.integer):
                raise C.InvalidArgumentError(f"triangle indices must be integers, got {t0.dtype}", C.LBIB_EINVAL)
            if t0.size and (t0.min() < _RANGE[32][0] or t0.max() > _RANGE[32][1]):
                raise C.InvalidArgumentError("a triangle index does not fit a 32-bit integer", C.LBIB_EINVAL)
            t = np.ascontiguousarray(t0, dtype=np.int32)
            if t.size % 3:
                raise C.InvalidArgumentError(f"triangles need 3 indices each, got {t.size}", C.LBIB_EINVAL)
            check(capi.lbib_mesh_add(self._ptr, px, x.size // 3, t.ctypes.data_as(POINTER(c_int32)), t.size // 3,
                                     byref(out)))
        return Mesh(self, out.value)

    def add_sphere(self, centre, radius, subdivisions=3):
        """An icosphere of 10*4^k + 2 nodes (k = subdivisions)."""
        c, pc = _vec3(centre, "centre")
        out = c_int32()
        check(capi.lbib_mesh_add_sphere(self._ptr, pc, float(radius), _int(subdivisions, "subdivisions", 32),
                                        byref(out)))
        return Mesh(self, out.value)

    def add_rbc(self, centre, radius, subdivisions=3):
        """A biconcave red blood cell, axis along z."""
        c, pc = _vec3(centre, "centre")
        out = c_int32()
        check(capi.lbib_mesh_add_rbc(self._ptr, pc, float(radius), _int(subdivisions, "subdivisions", 32),
                                     byref(out)))
        return Mesh(self, out.value)

    def add_ellipsoid(self, centre, semi_axes, subdivisions=3):
        c, pc = _vec3(centre, "centre")
        a, pa = _vec3(semi_axes, "semi_axes")
        out = c_int32()
        check(capi.lbib_mesh_add_ellipsoid(self._ptr, pc, pa, _int(subdivisions, "subdivisions", 32), byref(out)))
        return Mesh(self, out.value)

    def load_mesh(self, path):
        """Add a mesh read from an OFF, PLY or STL file."""
        out = c_int32()
        check(capi.lbib_mesh_load(self._ptr, C.fsencode(path), byref(out)))
        return Mesh(self, out.value)

    def mesh(self, id):
        """The Mesh of an id (checked: an unknown id raises InvalidArgumentError)."""
        m = Mesh(self, _int(id, "mesh id", 32))
        m.size  # noqa: B018 -- raises for an unknown id
        return m

    @property
    def meshes(self):
        """All meshes, in increasing id order."""
        n = c_int64()
        check(capi.lbib_mesh_count(self._ptr, byref(n)))
        ids = (c_int32 * max(n.value, 1))()
        check(capi.lbib_mesh_get_ids(self._ptr, ids, n.value))
        return [Mesh(self, ids[i]) for i in range(n.value)]

    # ---- files ----
    def write_vtk(self, path_prefix):
        """<prefix>.vti and <prefix>_mesh<id>.vtp for each mesh."""
        check(capi.lbib_write_vtk(self._ptr, C.fsencode(path_prefix)))

    def save(self, path):
        """A checkpoint that Sim.load continues bit-identically."""
        check(capi.lbib_checkpoint_save(self._ptr, C.fsencode(path)))


class Mesh:
    """A mesh of a Sim, named by its id. Arrays are (n, 3) copies."""

    def __init__(self, sim, id):
        self.sim = sim
        self.id = _int(id, "mesh id", 32)

    def __repr__(self):
        return f"<lbib.Mesh {self.id} of {self.sim!r}>"

    def __eq__(self, other):
        return isinstance(other, Mesh) and other.sim is self.sim and other.id == self.id

    def __hash__(self):
        return hash((id(self.sim), self.id))

    @property
    def size(self):
        """(nverts, ntris)."""
        nv, nt = c_int64(), c_int64()
        check(capi.lbib_mesh_get_size(self.sim._ptr, self.id, byref(nv), byref(nt)))
        return nv.value, nt.value

    @property
    def nverts(self):
        return self.size[0]

    @property
    def ntris(self):
        return self.size[1]

    def _copy(self, fn):
        out = np.empty((self.nverts, 3), dtype=np.float64)
        check(fn(self.sim._ptr, self.id, out.ctypes.data_as(_dp), out.size))
        return out

    def _set(self, fn, values):
        v, p = _doubles(values)
        check(fn(self.sim._ptr, self.id, p, v.size))

    @property
    def positions(self):
        return self._copy(capi.lbib_mesh_copy_positions)

    @positions.setter
    def positions(self, xyz):
        self._set(capi.lbib_mesh_set_positions, xyz)

    @property
    def velocities(self):
        """Node velocities of the last step (eq. 6.6; with a finite friction the nodes' own)."""
        return self._copy(capi.lbib_mesh_copy_velocities)

    @velocities.setter
    def velocities(self, v):
        """Velocities of nodes with mass (node_mass > 0): the start of their update."""
        self._set(capi.lbib_mesh_set_velocities, v)

    @property
    def forces(self):
        """Total node forces of the last step (model + host)."""
        return self._copy(capi.lbib_mesh_copy_forces)

    def set_forces(self, f):
        """Host forces on the nodes; they persist until set again."""
        self._set(capi.lbib_mesh_set_forces, f)

    def set_anchors(self, xyz):
        """Tether anchors (LBIB_MODEL_TETHER)."""
        self._set(capi.lbib_mesh_set_anchors, xyz)

    def set_reference(self, xyz):
        """Reference (stress-free) shape of a surface."""
        self._set(capi.lbib_mesh_set_reference, xyz)

    def eval_forces(self):
        """Model forces at the current positions, without stepping."""
        return self._copy(capi.lbib_mesh_eval_forces)

    @property
    def triangles(self):
        out = np.empty((self.ntris, 3), dtype=np.int32)
        check(capi.lbib_mesh_copy_triangles(self.sim._ptr, self.id, out.ctypes.data_as(POINTER(c_int32)), out.size))
        return out

    @property
    def model(self):
        return self.get("model")

    @model.setter
    def model(self, m):
        self.set("model", _key(MODELS, "model", m))

    def set(self, key, value):
        """Set a mesh key by name ("model", "ks", "kb", "k_tether", ...) or LBIB_MESH_* value."""
        k = _key(MESH_KEYS, "mesh key", key)
        if k == C.LBIB_MESH_MODEL:
            check(capi.lbib_mesh_set_int(self.sim._ptr, self.id, k, _key(MODELS, "model", value)))
        else:
            check(capi.lbib_mesh_set_real(self.sim._ptr, self.id, k, float(value)))

    def get(self, key):
        """Read a mesh key: moduli or observables ("volume", "area", "taylor_d", ...)."""
        k = _key(MESH_KEYS, "mesh key", key)
        if k == C.LBIB_MESH_MODEL:
            out = c_int64()
            check(capi.lbib_mesh_get_int(self.sim._ptr, self.id, k, byref(out)))
        else:
            out = c_double()
            check(capi.lbib_mesh_get_real(self.sim._ptr, self.id, k, byref(out)))
        return out.value

    def remove(self):
        check(capi.lbib_mesh_remove(self.sim._ptr, self.id))


class View:
    """A zero-copy, read-only view of a field of a Sim.

    `view.array` (also `np.asarray(view)`, `view[...]`) is a read-only NumPy array of
    the field's shape over the library's memory. Every access checks the simulation's
    generation counter and raises StaleViewError once the simulation has changed (a
    step, a setter, a mesh change, close()). An array you keep from an earlier access
    is not checked: it may show stale values after the next step (it never points at
    freed memory: it keeps the simulation's memory alive). Take `.array` again after
    each step, or `.copy()` what must outlive it.
    """

    def __init__(self, sim, field):
        self.sim = sim
        self.field = _key(FIELDS, "field", field)
        ptr = _dp()
        n = c_int64()
        gen = c_uint64()
        check(capi.lbib_sim_view_field(sim._ptr, self.field, byref(ptr), byref(n), byref(gen)))
        self.generation = gen.value
        self._handle = sim._h
        buf = ctypes.cast(ptr, POINTER(c_double * n.value)).contents
        buf._lbib_handle = sim._h  # the array's base keeps the simulation's memory alive
        arr = np.frombuffer(buf, dtype=np.float64)
        shape = sim.field_shape(self.field)
        arr = arr.reshape(shape) if arr.size == int(np.prod(shape)) else arr
        arr.flags.writeable = False
        self._array = arr

    @property
    def valid(self):
        """Whether the view still shows the current state."""
        if self.sim.closed or self.sim._h is not self._handle:
            return False
        return self.sim.generation == self.generation

    @property
    def array(self):
        if not self.valid:
            raise StaleViewError(f"view of field {self.field} taken at generation {self.generation} has expired "
                                 "(the simulation changed or was closed); take a new view", C.LBIB_ESTATE)
        return self._array

    def __array__(self, dtype=None, copy=None):
        a = self.array
        if copy:
            a = a.copy()
        return a if dtype is None else a.astype(dtype, copy=False)

    def __getitem__(self, index):
        return self.array[index]

    @property
    def shape(self):
        return self._array.shape

    def copy(self):
        return self.array.copy()

    def __repr__(self):
        return f"<lbib.View field {self.field} shape {self._array.shape} {'valid' if self.valid else 'expired'}>"
