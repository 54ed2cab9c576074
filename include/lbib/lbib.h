/*
 * lbib — lattice Boltzmann + immersed boundary engine, public C API.
 *
 * This is the only header a host code needs. It compiles as C99 (-pedantic) and
 * as C++. Everything here is part of the ABI promise of LBIB_ABI_VERSION.
 *
 * Conventions that hold for every function below (stated once, here):
 *
 *  - Status: every function returns an int32_t status, LBIB_OK (0) or one of the
 *    negative lbib_status codes, unless its documentation says otherwise. On
 *    failure, lbib_last_error() gives a message naming the function, the argument
 *    and the offending value, and the call has changed nothing: bad input is
 *    refused before any state moves.
 *  - Ownership: the library copies what it is given and copies out what it is
 *    asked for, into caller buffers whose length (a count of elements, not of
 *    bytes) is passed and checked. The simulation owns its meshes; meshes are
 *    named by int32_t ids that are never reused within one simulation.
 *  - Views: lbib_sim_view_field() lends a read-only pointer into library memory.
 *    It stays valid until the next call that changes the simulation (a step, a
 *    setter, a mesh change) or its destruction; the generation counter returned
 *    with it changes whenever the view expires, so wrappers can check it.
 *  - Threads: one handle is used by one thread at a time; different handles are
 *    fully independent and may be used concurrently. lbib_last_error() is
 *    thread-local. There is no global state besides the registry of live handles.
 *  - Units: lattice units, Δx = Δt = 1, reference density 1. Node (i, j, k) sits at
 *    position (i, j, k). A wall on a face lies half a spacing beyond the last fluid
 *    node (halfway bounce-back), so a channel of n nodes has width n. Mesh positions
 *    use the same coordinates.
 *  - Field layout: cell index x + nx*(y + ny*z), vector components innermost, i.e.
 *    Fortran/Julia u(3,nx,ny,nz), NumPy (nz,ny,nx,3), VTK point order.
 *  - The library never prints, never exits, and no C++ exception crosses this API.
 */
#ifndef LBIB_LBIB_H
#define LBIB_LBIB_H

#include <stdint.h>

#define LBIB_VERSION_MAJOR 0
#define LBIB_VERSION_MINOR 1
#define LBIB_VERSION_PATCH 0
#define LBIB_VERSION_STRING "0.1.0"
/* Version as one number, major*10000 + minor*100 + patch (compare with the
 * run-time lbib_version_number() to check header against library). */
#define LBIB_VERSION_NUMBER (LBIB_VERSION_MAJOR * 10000 + LBIB_VERSION_MINOR * 100 + LBIB_VERSION_PATCH)
/* ABI version; equals the SONAME of liblbib.so. */
#define LBIB_ABI_VERSION 1

#if defined(_WIN32)
#  if defined(LBIB_BUILDING_LIBRARY)
#    define LBIB_API __declspec(dllexport)
#  else
#    define LBIB_API __declspec(dllimport)
#  endif
#elif defined(__GNUC__)
#  define LBIB_API __attribute__((visibility("default")))
#else
#  define LBIB_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Opaque simulation handle. */
typedef struct lbib_sim lbib_sim;

/* ---------------------------------------------------------------------------
 * Status codes. Explicit numbers that are never renumbered; new ones are appended.
 * ------------------------------------------------------------------------- */
enum lbib_status {
    LBIB_OK = 0,
    LBIB_EINVAL = -1,     /* an argument is invalid (NULL, out of range, NaN, bad length) */
    LBIB_ENOMEM = -2,     /* an allocation failed or a size overflows */
    LBIB_ESTATE = -3,     /* the call is not allowed in the current state */
    LBIB_EIO = -4,        /* a file could not be opened, read, written or renamed */
    LBIB_EUNSTABLE = -5,  /* the simulation became unstable or left its valid regime */
    LBIB_ENOTSUP = -6,    /* valid request that this build or model does not support */
    LBIB_EFORMAT = -7,    /* a file's content is malformed, truncated or of another version */
    LBIB_EINTERNAL = -8   /* an unexpected internal error (a bug: please report it) */
};

/* ---------------------------------------------------------------------------
 * Simulation options (keys of lbib_sim_set_int / _real / _vec3 and getters).
 * ------------------------------------------------------------------------- */
enum lbib_option {
    LBIB_OPT_TAU = 1,          /* real: BGK relaxation time / TRT-MRT shear time, > 1/2. Default 1 */
    LBIB_OPT_COLLISION = 2,    /* int: lbib_collision. Default LBIB_COLLISION_TRT */
    LBIB_OPT_TRT_MAGIC = 3,    /* real: TRT magic parameter Λ > 0. Default 3/16 */
    LBIB_OPT_STENCIL = 4,      /* int: lbib_stencil of the IBM. Default LBIB_STENCIL_PHI2 */
    LBIB_OPT_BODY_FORCE = 5,   /* vec3: uniform force density on every fluid cell. Default 0 */
    LBIB_OPT_NUM_THREADS = 6,  /* int: OpenMP threads of this simulation, 0 = OpenMP default */
    LBIB_OPT_PRECISION = 7,    /* int: lbib_precision of the populations; lattice-changing */
    LBIB_OPT_VTK_FLOAT64 = 8,  /* int: 1 = lbib_write_vtk writes Float64, 0 = Float32 (default) */
    LBIB_OPT_VTK_COMPRESS = 9, /* int: 1 = zlib-compressed VTK (default), 0 = raw */
    /* Stability guards (see lbib_sim_step). Cheap checks run every step; the full
     * check every LBIB_OPT_GUARD_INTERVAL steps. */
    LBIB_OPT_GUARD_INTERVAL = 10,      /* int: steps between full checks, 0 = off. Default 100 */
    LBIB_OPT_GUARD_ROLLBACK = 11,      /* int: 1 = keep the state of the last good check in memory
                                          and return to it on a failure (default), 0 = no copy */
    LBIB_OPT_GUARD_MAX_MACH = 12,      /* real: largest local Mach number |u|·√3. Default 0.5 */
    LBIB_OPT_GUARD_DENSITY_MIN = 13,   /* real: smallest density. Default 0.5 */
    LBIB_OPT_GUARD_DENSITY_MAX = 14,   /* real: largest density. Default 2 */
    LBIB_OPT_GUARD_MAX_NODE_SPEED = 15,/* real: largest mesh node speed (Δx per step). Default 0.2 */
    LBIB_OPT_GUARD_MAX_STRETCH = 16,   /* real: largest principal stretch of a triangle against its
                                          reference (its inverse bounds compression). Default 4 */
    /* Multi-rate membranes: the model forces of every mesh (membrane model and
     * tether) are evaluated on the steps whose count before the step is a multiple
     * of N, and on the first step after any change made from outside; the steps in
     * between apply the forces of the last evaluation (a zero-order hold; host
     * forces are applied as set, every step). The membrane part of a step then
     * costs about 1/N as much; the forces lag the positions by (N - 1)/2 steps on
     * average, an error of first order in N - 1, and a membrane stiff enough to be
     * near its explicit stability limit at N = 1 fails at a smaller stiffness as
     * N grows (the guards report it). N = 1: every step (default, no held forces
     * stored). Saved in checkpoints, with the held forces. */
    LBIB_OPT_MEMBRANE_INTERVAL = 17,   /* int: N >= 1, steps between model force evaluations. Default 1 */
    /* With meshes, each thread steps one slab of z planes (spreading and
     * interpolation inside the fluid step). 1: the planes per thread follow the
     * planes' measured costs of the steps before, so that a thread with more
     * meshes in its slab, or on a busier core, gets fewer planes (default); 0: the
     * even split. The results are the same bits either way. Not saved in
     * checkpoints (a loaded simulation balances). */
    LBIB_OPT_SLAB_BALANCE = 18,        /* int: 1 = balanced (default), 0 = even split */
    /* Thermal fluctuations (fluctuating lattice Boltzmann, docs/design.md): kT in
     * lattice units. Every cell then holds <ρ u_a²> = kT and <δρ²> = 3 kT ρ in
     * equilibrium, and nodes with a finite LBIB_MESH_FRICTION get the Langevin
     * force of seed eq. 6.15 (variance 2 kT Γ per component and step). Needs BGK or
     * TRT (MRT with a temperature: LBIB_ENOTSUP). The random numbers are a function
     * of (seed, step, cell) alone: the same for any number of threads, and a
     * checkpoint resumes them. Both saved in checkpoints. */
    LBIB_OPT_TEMPERATURE = 19,         /* real: kT >= 0 (finite). Default 0: no noise, no cost */
    LBIB_OPT_SEED = 20                 /* int: seed >= 0 of the thermal noise. Default 0 */
};

/* Read-only self-report of a simulation, through lbib_sim_get_real. Each is
 * computed when asked (a pass over the fluid for the fluid figures). */
enum lbib_report {
    LBIB_REPORT_MAX_MACH = 100,       /* max over fluid cells of |u|·√3 */
    LBIB_REPORT_TAU_MARGIN = 101,     /* τ − 1/2: the distance from BGK's stability edge */
    LBIB_REPORT_MASS = 102,           /* Σ ρ over fluid cells */
    LBIB_REPORT_MASS_DRIFT = 103,     /* (mass − mass at the first step) / mass at the first step */
    LBIB_REPORT_FORCE_BALANCE = 104,  /* |Σ_X f(X) − Σ of the forces that went in| / Σ |forces|:
                                         momentum balance of the last step's spreading (round-off) */
    LBIB_REPORT_MAX_NODE_SPEED = 105, /* largest node speed of the last step (0 before this
                                         simulation's first step, after a load too) */
    LBIB_REPORT_LAST_GOOD_STEP = 106, /* step a failing step returns to (with rollback on): the
                                         last passed full guard check, or the last call that
                                         replaced state the guards copy (a field, solids, the
                                         precision, a mesh added or removed, node positions or
                                         velocities, friction or mass; a load), or the start */
    /* Wall-clock seconds spent in lbib_sim_step since the simulation was created (or
     * loaded), in total and by part of the step; the parts sum to about the total.
     * Cheap to keep (a clock read per part per step); for profiling a scene. */
    LBIB_REPORT_TIME_STEP = 107,      /* whole steps */
    LBIB_REPORT_TIME_FORCES = 108,    /* node forces (membrane models, tethers, host) and node checks */
    LBIB_REPORT_TIME_SPREAD = 109,    /* spreading (eq. 6.5) and the force field's reset */
    LBIB_REPORT_TIME_FLUID = 110,     /* collision, streaming and boundaries */
    LBIB_REPORT_TIME_INTERP = 111,    /* velocity on the nodes' supports, interpolation (eq. 6.6), node update */
    LBIB_REPORT_TIME_GUARDS = 112,    /* full guard checks and rollback copies */
    LBIB_REPORT_TIME_WAIT = 113       /* steps with meshes: the threads waiting for each other halfway
                                         through the fluid step (the imbalance of the split of the
                                         planes, LBIB_OPT_SLAB_BALANCE), averaged over the threads */
};

enum lbib_collision {
    LBIB_COLLISION_BGK = 0,
    LBIB_COLLISION_TRT = 1,
    LBIB_COLLISION_MRT = 2
};

/* Discrete delta functions of the IBM, δ(x) = φ(x)φ(y)φ(z), seed eqs. 6.8–6.11. */
enum lbib_stencil {
    LBIB_STENCIL_PHI2 = 2,   /* linear, 2 points per axis (eq. 6.11) */
    LBIB_STENCIL_PHI3 = 3,   /* 3 points per axis (eq. 6.10) */
    LBIB_STENCIL_PHI4 = 4,   /* Peskin's 4-point function (eq. 6.8) */
    LBIB_STENCIL_PHI4C = 5   /* cosine approximation of φ4 (eq. 6.9) */
};

enum lbib_precision {
    LBIB_PRECISION_DOUBLE = 0,
    LBIB_PRECISION_FLOAT = 1
};

/* Faces of the box, for lbib_sim_set_boundary. */
enum lbib_face {
    LBIB_FACE_XMIN = 0,
    LBIB_FACE_XMAX = 1,
    LBIB_FACE_YMIN = 2,
    LBIB_FACE_YMAX = 3,
    LBIB_FACE_ZMIN = 4,
    LBIB_FACE_ZMAX = 5
};

enum lbib_boundary {
    LBIB_BC_PERIODIC = 0,     /* both faces of an axis must be periodic together */
    LBIB_BC_WALL = 1,         /* no-slip, halfway bounce-back */
    LBIB_BC_MOVING_WALL = 2   /* halfway bounce-back with a tangential wall velocity */
};

/* Fields for lbib_sim_copy_field / _set_field / _view_field. */
enum lbib_field {
    LBIB_FIELD_DENSITY = 1,   /* 1 value per cell */
    LBIB_FIELD_VELOCITY = 2,  /* 3 values per cell */
    LBIB_FIELD_FORCE = 3,     /* 3 values per cell */
    LBIB_FIELD_SOLID = 4      /* 1 value per cell, 1.0 for solid cells (copy/view only) */
};

/* ---------------------------------------------------------------------------
 * Mesh keys (lbib_mesh_set_int / _set_real / _get_real).
 * ------------------------------------------------------------------------- */
enum lbib_mesh_key {
    LBIB_MESH_MODEL = 1,       /* int: lbib_model. Default LBIB_MODEL_NONE */
    LBIB_MESH_KS = 2,          /* real: strain (shear) modulus κS */
    LBIB_MESH_KALPHA = 3,      /* real: Skalak area dilation modulus κα */
    LBIB_MESH_KB = 4,          /* real: bending modulus κB */
    LBIB_MESH_KV = 5,          /* real: volume modulus κV */
    LBIB_MESH_KA = 6,          /* real: global area modulus κA */
    LBIB_MESH_K_TETHER = 7,    /* real: tether spring stiffness (LBIB_MODEL_TETHER) */
    LBIB_MESH_VOLUME = 8,      /* get: enclosed volume */
    LBIB_MESH_AREA = 9,        /* get: surface area */
    LBIB_MESH_TAYLOR_D = 10,   /* get: Taylor deformation (L−B)/(L+B) of the inertia ellipsoid */
    LBIB_MESH_INCLINATION = 11,/* get: angle (radians) of the longest axis to the x axis in the x-z plane */
    LBIB_MESH_CENTRE_X = 12,   /* get: centre of mass (of the enclosed volume; node mean for point sets) */
    LBIB_MESH_CENTRE_Y = 13,
    LBIB_MESH_CENTRE_Z = 14,
    LBIB_MESH_ENERGY_STRAIN = 15,  /* get: energies of each term at the current positions */
    LBIB_MESH_ENERGY_BENDING = 16,
    LBIB_MESH_ENERGY_VOLUME = 17,
    LBIB_MESH_ENERGY_AREA = 18,
    LBIB_MESH_ENERGY_TETHER = 19,
    LBIB_MESH_EDGE_MEAN = 20,  /* get: mean edge length over Δx (node spacing) */
    LBIB_MESH_EDGE_MAX = 21,   /* get: longest edge over Δx */
    LBIB_MESH_REF_VOLUME = 22, /* get: volume of the reference shape */
    LBIB_MESH_REF_AREA = 23,   /* get: area of the reference shape */
    LBIB_MESH_VOLUME_DRIFT = 24, /* get: (V − V0)/V0, V0 = volume when the mesh was added */
    LBIB_MESH_AREA_DRIFT = 25,   /* get: (A − A0)/A0, A0 = area of the reference shape */
    LBIB_MESH_MAX_STRETCH = 26,  /* get: largest principal stretch of any triangle */
    LBIB_MESH_MIN_AREA_RATIO = 27,/* get: smallest triangle area over its reference area */
    LBIB_MESH_REFERENCE_SHARERS = 28,/* get: meshes (this one included) that read this mesh's one
                                  copy of the reference data (0 for marker points), see lbib_mesh_set_reference */
    /* Viscous coupling (seed section 6.4, docs/design.md): the nodes are particles of
     * mass m with friction Γ against the fluid instead of following it (no slip). */
    LBIB_MESH_FRICTION = 29,   /* real: friction Γ of each node, 1e-300 <= Γ, +inf allowed (the
                                  default: no slip, eq. 6.6). Finite: ẋ = u + (F − m ẍ)/Γ
                                  (eq. 6.19 with inertia) */
    LBIB_MESH_NODE_MASS = 30   /* real: mass m >= 0 of each node (default 0). With Γ = +inf too a
                                  mass > 0 takes its momentum from the fluid (one step late: a
                                  stability limit on m, docs/design.md). lbib_mesh_set_positions
                                  keeps the nodes' velocities and that momentum;
                                  lbib_mesh_set_velocities sets the velocities */
};

enum lbib_model {
    LBIB_MODEL_NONE = 0,         /* only the forces the host sets */
    LBIB_MODEL_TETHER = 1,       /* each node tied to its anchor by a spring */
    LBIB_MODEL_SKALAK = 2,       /* Skalak strain law + optional bending/volume/area */
    LBIB_MODEL_NEO_HOOKEAN = 3   /* neo-Hookean strain law + optional bending/volume/area */
};

/* ---------------------------------------------------------------------------
 * Versions and errors
 * ------------------------------------------------------------------------- */

/* Returns the library's version, e.g. "0.1.0". Static storage, never NULL. */
LBIB_API const char *lbib_version_string(void);
/* Returns the library's version as major*10000 + minor*100 + patch. */
LBIB_API int32_t lbib_version_number(void);
/* Returns the ABI version of the library (its SONAME). */
LBIB_API int32_t lbib_abi_version(void);
/* Returns a static, never-NULL English name for a status code ("LBIB_EINVAL:
 * invalid argument"); unknown codes give "unknown status". */
LBIB_API const char *lbib_status_string(int32_t status);
/* Returns the message of the last failed call on this thread ("" if none has
 * failed). Thread-local; successful calls leave it alone. The pointer stays valid
 * until the next failing lbib_* call on the same thread. */
LBIB_API const char *lbib_last_error(void);

/* ---------------------------------------------------------------------------
 * Simulation life cycle and options
 * ------------------------------------------------------------------------- */

/* Creates a simulation of nx*ny*nz fluid cells, all faces periodic, at rest with
 * density 1, TRT collision with τ = 1.
 *   out  [out] receives the new handle (set to NULL on failure); owned by the caller,
 *              release with lbib_sim_destroy.
 *   nx, ny, nz [in] cell counts, each ≥ 1, product representable and allocatable.
 * Returns LBIB_OK, LBIB_EINVAL (NULL out, size ≤ 0), LBIB_ENOMEM (overflow or
 * allocation failure). */
LBIB_API int32_t lbib_sim_create(lbib_sim **out, int64_t nx, int64_t ny, int64_t nz);

/* Destroys a simulation and everything it owns; views into it expire.
 * NULL is fine (no-op). Returns nothing. */
LBIB_API void lbib_sim_destroy(lbib_sim *sim);

/* Sets an integer option (LBIB_OPT_COLLISION, _STENCIL, _NUM_THREADS, _PRECISION,
 * _VTK_*, _GUARD_INTERVAL, _GUARD_ROLLBACK, _MEMBRANE_INTERVAL, _SLAB_BALANCE).
 * Returns LBIB_OK, LBIB_EINVAL (NULL sim, unknown key, value out of range),
 * LBIB_ESTATE (a lattice-changing option after the first step). */
LBIB_API int32_t lbib_sim_set_int(lbib_sim *sim, int32_t key, int64_t value);

/* Sets a real option (LBIB_OPT_TAU > 1/2, LBIB_OPT_TRT_MAGIC > 0).
 * Returns LBIB_OK, LBIB_EINVAL (NULL sim, unknown key, NaN/inf, out of range). */
LBIB_API int32_t lbib_sim_set_real(lbib_sim *sim, int32_t key, double value);

/* Sets a 3-vector option (LBIB_OPT_BODY_FORCE). v [in] 3 finite doubles.
 * Returns LBIB_OK, LBIB_EINVAL (NULL sim or v, unknown key, non-finite value). */
LBIB_API int32_t lbib_sim_set_vec3(lbib_sim *sim, int32_t key, const double v[3]);

/* Reads an integer option back into *out. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_get_int(const lbib_sim *sim, int32_t key, int64_t *out);
/* Reads a real option back into *out. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_get_real(const lbib_sim *sim, int32_t key, double *out);
/* Reads a 3-vector option (LBIB_OPT_BODY_FORCE) back into out [out], 3 doubles.
 * Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_get_vec3(const lbib_sim *sim, int32_t key, double out[3]);

/* Sets the boundary condition of one face.
 *   face     [in] lbib_face
 *   kind     [in] lbib_boundary; LBIB_BC_PERIODIC must be set on both faces of an
 *                 axis (setting it on one face sets the axis periodic)
 *   velocity [in] wall velocity (3 doubles, the component normal to the face must
 *                 be 0, |u| < 0.3) for LBIB_BC_MOVING_WALL; NULL otherwise
 * A wall on one face of a periodic axis makes the opposite face a wall too (an
 * axis is periodic or walled); lbib_sim_get_boundary reads the faces back.
 * Returns LBIB_OK, LBIB_EINVAL (also: a nonzero velocity for a kind that does not
 * move; a wall that would cut a mesh node off the fluid, as lbib_mesh_add refuses),
 * LBIB_ESTATE (changing the kind after the first step; a moving wall's velocity
 * may change at any time). */
LBIB_API int32_t lbib_sim_set_boundary(lbib_sim *sim, int32_t face, int32_t kind,
                                       const double velocity[3]);
/* Reads one face's boundary back: *kind [out] (lbib_boundary) and, if velocity is
 * not NULL, the wall velocity [out] (3 doubles, zeros unless LBIB_BC_MOVING_WALL).
 * Returns LBIB_OK, LBIB_EINVAL (NULL sim or kind, face out of range). */
LBIB_API int32_t lbib_sim_get_boundary(const lbib_sim *sim, int32_t face, int32_t *kind,
                                       double velocity[3]);

/* Marks solid cells (bounce-back obstacles). mask [in] len = nx*ny*nz bytes,
 * nonzero = solid. Populations of cells that turn fluid are set to equilibrium
 * at rest. Returns LBIB_OK, LBIB_EINVAL (also: a mask that leaves a mesh node
 * without a fluid cell in its stencil, under the stencil set now; setting
 * LBIB_OPT_STENCIL checks the same), LBIB_ESTATE (after the first step). */
LBIB_API int32_t lbib_sim_set_solid(lbib_sim *sim, const uint8_t *mask, int64_t len);

/* Advances the simulation by nsteps ≥ 0 time steps (the order of one step is
 * documented in README/docs: forces, spreading, collision+streaming, macroscopic
 * fields, interpolation, node update).
 * Stability guards: every step, at no extra memory traffic, a density that is
 * not finite or not positive, node forces or positions that are not finite, a
 * node without fluid cells in its stencil (it left the fluid through a wall or
 * into a solid), a node faster than LBIB_OPT_GUARD_MAX_NODE_SPEED; every
 * LBIB_OPT_GUARD_INTERVAL steps, densities outside [DENSITY_MIN, DENSITY_MAX],
 * a local Mach number above MAX_MACH, and triangles stretched beyond MAX_STRETCH,
 * compressed below 1/MAX_STRETCH² of their area or turned inside out.
 * Returns LBIB_OK, LBIB_EINVAL (NULL sim, nsteps < 0), LBIB_EUNSTABLE: the
 * message names what tripped, where (cell, or mesh and node or triangle) and at
 * which step. With LBIB_OPT_GUARD_ROLLBACK (default) the simulation is returned
 * to the state of the last passed check (LBIB_REPORT_LAST_GOOD_STEP), never a
 * half-updated one; without it, it stays at the last completed step. */
LBIB_API int32_t lbib_sim_step(lbib_sim *sim, int64_t nsteps);

/* Number of completed steps into *out. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_get_step(const lbib_sim *sim, int64_t *out);

/* Grid size into *nx, *ny, *nz (any of them may be NULL). Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_get_size(const lbib_sim *sim, int64_t *nx, int64_t *ny, int64_t *nz);

/* Copies a field of the current state into dst.
 *   field [in] lbib_field; dst [out] len doubles; len must equal cells*components.
 * Density and velocity are the macroscopic moments of the populations, with the
 * half-force shift u = (Σ f c + F/2)/ρ using the force field of the last step.
 * FORCE is the total Eulerian force density of the last step (body force + host
 * field + spread membrane forces); before the first step, body force + host field.
 * Solid cells read ρ = 0, u = 0. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_copy_field(const lbib_sim *sim, int32_t field, double *dst, int64_t len);

/* Sets a field. DENSITY or VELOCITY re-initialises the populations of every fluid
 * cell to the equilibrium of the given density (> 0) and velocity (|u| < 1/√3)
 * together with the current other moment. FORCE sets the host Eulerian force
 * density, which persists and is added in every later step until set again.
 * src [in] len doubles, finite. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_set_field(lbib_sim *sim, int32_t field, const double *src, int64_t len);

/* Lends a read-only view of a field (same content and layout as copy_field).
 *   out [out] pointer to *len doubles owned by the simulation;
 *   generation [out] a counter that changes whenever the view expires.
 * The pointer is valid until the next call that changes the simulation or its
 * destruction. Not thread-safe against other calls on the same handle.
 * Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_view_field(lbib_sim *sim, int32_t field, const double **out,
                                     int64_t *len, uint64_t *generation);

/* Current generation of the simulation's state into *out: it changes on every call
 * that changes the simulation, so a view taken at generation g is valid while the
 * generation is still g. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_sim_get_generation(const lbib_sim *sim, uint64_t *out);


/* ---------------------------------------------------------------------------
 * Meshes: triangle surfaces (or marker point sets) immersed in the fluid.
 * Forces on nodes are spread to the fluid (seed eq. 6.5); node velocities are
 * interpolated from it (eq. 6.6) and the nodes move by explicit Euler (eq. 6.12).
 * All arrays are xyz triplets per node (3*nverts doubles) or index triplets per
 * triangle (3*ntris int32_t, counter-clockwise seen from outside).
 * ------------------------------------------------------------------------- */

/* Adds a mesh. Positions and triangles are copied in and validated: finite
 * coordinates, indices in range, no degenerate triangles; a surface with triangles
 * must be closed, manifold and consistently oriented (a mesh whose normals all point
 * inward is flipped, anything else is refused); ntris = 0 gives a set of marker
 * points (tracers). Every node must have a fluid cell in its stencil.
 *   xyz [in] 3*nverts doubles; tris [in] 3*ntris int32 (may be NULL if ntris = 0)
 *   out_id [out] the new mesh id (> 0, never reused in this simulation)
 * The mesh starts with LBIB_MODEL_NONE, zero host forces, its reference shape and
 * tether anchors equal to the given positions. Meshes may be added at any time.
 * Returns LBIB_OK, LBIB_EINVAL (the message names the first offending vertex,
 * triangle or edge). */
LBIB_API int32_t lbib_mesh_add(lbib_sim *sim, const double *xyz, int64_t nverts,
                               const int32_t *tris, int64_t ntris, int32_t *out_id);

/* Adds an icosphere of 10*4^k + 2 vertices (k = subdivisions, 0..9; k = 3 gives
 * 642) with its vertices on the sphere of the given centre and radius (> 0).
 * Otherwise as lbib_mesh_add, except that the reference shape is the same surface
 * around the origin (the same stress-free shape; all cells a generator makes with
 * one size share one copy of it, see lbib_mesh_set_reference); so for
 * lbib_mesh_add_rbc and lbib_mesh_add_ellipsoid. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_add_sphere(lbib_sim *sim, const double centre[3], double radius,
                                      int32_t subdivisions, int32_t *out_id);

/* Adds an Evans–Fung biconcave red blood cell of large radius `radius`, axis of
 * symmetry along z, built from the icosphere of `subdivisions` (see docs/membrane.md).
 * Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_add_rbc(lbib_sim *sim, const double centre[3], double radius,
                                   int32_t subdivisions, int32_t *out_id);

/* Adds an axis-aligned ellipsoid with semi-axes semi_axes [in] (each > 0), built
 * from the icosphere of `subdivisions`. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_add_ellipsoid(lbib_sim *sim, const double centre[3],
                                         const double semi_axes[3], int32_t subdivisions,
                                         int32_t *out_id);

/* Reads a mesh file (OFF; PLY ASCII or binary little endian; STL ASCII or binary,
 * chosen by extension) and adds it as lbib_mesh_add does.
 *   path [in] NUL-terminated file name, copied.
 * Returns LBIB_OK, LBIB_EINVAL (NULL path, invalid surface), LBIB_EIO (cannot
 * open or read), LBIB_EFORMAT (malformed content; the message gives file:line),
 * LBIB_ENOTSUP (an extension other than .off, .ply, .stl). */
LBIB_API int32_t lbib_mesh_load(lbib_sim *sim, const char *path, int32_t *out_id);

/* Sets the reference (stress-free) shape of a surface mesh, xyz [in] 3*nverts
 * finite doubles with the mesh's topology: a cell can start deformed, a capsule
 * pre-inflated. Also resets the reference dihedral angles, V0 and A0.
 * Meshes with the same triangles and bitwise the same reference coordinates read one
 * shared copy of the reference data (~370 bytes per vertex, of which every force
 * evaluation reads up to ~220, with strain and bending on): for many cells of one
 * type, give each the same array (the shape around the origin, say: only the shape matters, not where it is
 * or how it is turned). The results are the same bits either way. The generators
 * (lbib_mesh_add_sphere, _rbc, _ellipsoid) do this themselves: their reference is
 * the generated shape around the origin. LBIB_MESH_REFERENCE_SHARERS counts sharers.
 * Returns LBIB_OK, LBIB_EINVAL (marker points, degenerate reference triangle, a
 * reference inside out: negative enclosed volume with the mesh's outward triangles). */
LBIB_API int32_t lbib_mesh_set_reference(lbib_sim *sim, int32_t id, const double *xyz, int64_t len);

/* Number of meshes into *out. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_count(const lbib_sim *sim, int64_t *out);

/* Ids of all meshes in increasing order into dst [out], len = lbib_mesh_count.
 * Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_get_ids(const lbib_sim *sim, int32_t *dst, int64_t len);

/* Vertex and triangle counts of mesh id (either pointer may be NULL).
 * Returns LBIB_OK, LBIB_EINVAL (unknown id). */
LBIB_API int32_t lbib_mesh_get_size(const lbib_sim *sim, int32_t id, int64_t *nverts, int64_t *ntris);

/* Copies the triangles (after any orientation fix) into dst [out], len = 3*ntris.
 * Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_copy_triangles(const lbib_sim *sim, int32_t id, int32_t *dst, int64_t len);

/* Removes mesh id and frees it. Returns LBIB_OK, LBIB_EINVAL (unknown id). */
LBIB_API int32_t lbib_mesh_remove(lbib_sim *sim, int32_t id);

/* Sets an integer mesh key (LBIB_MESH_MODEL). Elastic models need a closed surface.
 * Returns LBIB_OK, LBIB_EINVAL, LBIB_ENOTSUP. */
LBIB_API int32_t lbib_mesh_set_int(lbib_sim *sim, int32_t id, int32_t key, int64_t value);
/* Reads an integer mesh key into *out. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_get_int(const lbib_sim *sim, int32_t id, int32_t key, int64_t *out);

/* Sets a real mesh key (moduli, finite and >= 0). A modulus of 0 switches its term
 * off at no cost. LBIB_MESH_FRICTION takes Γ >= 1e-300 or +inf, LBIB_MESH_NODE_MASS
 * m >= 0 (finite); with Γ = +inf and m = 0 (the defaults) the nodes follow the fluid
 * exactly as without them. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_set_real(lbib_sim *sim, int32_t id, int32_t key, double value);
/* Reads a real mesh key (moduli or observables, see lbib_mesh_key) into *out.
 * Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_get_real(const lbib_sim *sim, int32_t id, int32_t key, double *out);

/* Sets the host forces on the nodes, f [in] 3*nverts finite doubles. They persist:
 * every later step adds them to the model forces until they are set again (set
 * zeros to remove them). Returns LBIB_OK, LBIB_EINVAL (NaN/inf names the node). */
LBIB_API int32_t lbib_mesh_set_forces(lbib_sim *sim, int32_t id, const double *f, int64_t len);

/* Moves the nodes to xyz [in] (3*nverts finite doubles, every node with fluid
 * support). The reference shape and tether anchors are not moved.
 * Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_set_positions(lbib_sim *sim, int32_t id, const double *xyz, int64_t len);

/* Sets the velocities v(t) of the nodes [in], 3*nverts finite doubles: the initial
 * condition of nodes with mass (LBIB_MESH_NODE_MASS > 0), whose update starts from
 * them (docs/design.md), e.g. a particle launched into the fluid. The momentum
 * m (v − v_before) the call gives the nodes is the host's: the fluid receives it
 * through the nodes' reaction as they slow down. Massless nodes have no velocity of
 * their own (the next step's follows from the fluid and the forces alone): for them
 * the call is refused. Returns LBIB_OK, LBIB_EINVAL (NaN/inf names the node; a mesh
 * without node mass). */
LBIB_API int32_t lbib_mesh_set_velocities(lbib_sim *sim, int32_t id, const double *v, int64_t len);

/* Moves the tether anchors (LBIB_MODEL_TETHER) to xyz [in], 3*nverts finite
 * doubles: how a host drives a rigid obstacle along a prescribed path.
 * Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_set_anchors(lbib_sim *sim, int32_t id, const double *xyz, int64_t len);

/* Copies node positions, velocities of the last step (eq. 6.6: the fluid's at the
 * node; with a finite LBIB_MESH_FRICTION the nodes' own) or total node forces of
 * the last step (model + host) into dst [out], len = 3*nverts. For nodes with mass
 * (LBIB_MESH_NODE_MASS > 0) the forces are those the last step spread to the fluid:
 * model + host − m (v_prev − v_prev2), where v_prev is what copy_velocities returned
 * before that step and v_prev2 the step before (the reaction to the nodes' last
 * acceleration, docs/design.md). Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_copy_positions(const lbib_sim *sim, int32_t id, double *dst, int64_t len);
LBIB_API int32_t lbib_mesh_copy_velocities(const lbib_sim *sim, int32_t id, double *dst, int64_t len);
LBIB_API int32_t lbib_mesh_copy_forces(const lbib_sim *sim, int32_t id, double *dst, int64_t len);

/* Model forces at the current positions, without stepping and without the host
 * forces, into dst [out], len = 3*nverts. Returns LBIB_OK, LBIB_EINVAL. */
LBIB_API int32_t lbib_mesh_eval_forces(lbib_sim *sim, int32_t id, double *dst, int64_t len);


/* ---------------------------------------------------------------------------
 * Output and checkpoints. Every file is written to a temporary in the same
 * directory and renamed into place: a crash never leaves a half-written file,
 * and a failed write leaves an existing file untouched.
 * ------------------------------------------------------------------------- */

/* Writes the current state as VTK XML files that ParaView and VTK read:
 * <path_prefix>.vti (ImageData: density, velocity, force, and solid where there are
 * solid cells) and, for each
 * mesh, <path_prefix>_mesh<id>.vtp (PolyData: positions, triangles, node velocity
 * and force, per-triangle area ratio A/A0 and largest principal stretch). Float32
 * or Float64 and zlib compression per LBIB_OPT_VTK_FLOAT64 / _COMPRESS; the step
 * number is stored as TimeValue. path_prefix [in] NUL-terminated, copied.
 * Returns LBIB_OK, LBIB_EINVAL (NULL or empty prefix), LBIB_EIO. */
LBIB_API int32_t lbib_write_vtk(const lbib_sim *sim, const char *path_prefix);

/* Saves the full state (populations, boundaries, solids, every option, host
 * fields, meshes with their reference shapes and moduli, step counter) into one
 * zlib-compressed file with magic, format version, sizes and CRC32 checks.
 * A simulation loaded from it continues bit-identically.
 * Returns LBIB_OK, LBIB_EINVAL (NULL path), LBIB_EIO. */
LBIB_API int32_t lbib_checkpoint_save(const lbib_sim *sim, const char *path);

/* Creates a new simulation from a checkpoint file; *out is set to NULL on failure
 * and owned by the caller on success (lbib_sim_destroy).
 * Returns LBIB_OK, LBIB_EINVAL (NULL argument), LBIB_EIO (cannot read),
 * LBIB_EFORMAT (not a checkpoint, other format version, truncated, corrupted,
 * inconsistent sizes; the message says which). */
LBIB_API int32_t lbib_checkpoint_load(lbib_sim **out, const char *path);

#ifdef __cplusplus
}
#endif

#endif /* LBIB_LBIB_H */
