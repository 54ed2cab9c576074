!> lbib — Fortran bindings of the C ABI in include/lbib/lbib.h.
!>
!> One module over iso_c_binding, in two layers:
!>
!>  1. The C functions themselves, as bind(c) interfaces with the C names, so that
!>     `lbib_sim_step(sim, 10_c_int64_t)` is the C call. Every by-value argument has
!>     `value`; pointers to data are Fortran arrays or scalars passed by reference;
!>     arguments the header allows to be NULL are `optional` (absent = NULL).
!>     Kinds: int32_t -> integer(c_int32_t), int64_t -> integer(c_int64_t),
!>     double -> real(c_double), uint8_t -> integer(c_int8_t), and the one uint64_t
!>     (the generation counter) -> integer(c_int64_t): same bits, read as signed; only
!>     equality of generations is meaningful, so the sign never matters.
!>     Functions that take or return C strings have a raw interface named c_<name>
!>     and a Fortran wrapper with the plain name: lbib_last_error() returns a
!>     character(len=:), allocatable; lbib_mesh_load(sim, path, id) takes any
!>     character(len=*) path (trailing blanks are trimmed, a NUL is appended); so do
!>     lbib_write_vtk, lbib_checkpoint_save and lbib_checkpoint_load.
!>  2. type(lbib_simulation): create/destroy/step, load/save (checkpoints), write_vtk,
!>     copy_field into Fortran arrays
!>     u(3,nx,ny,nz) or rho(nx,ny,nz), and view_field, which points a Fortran pointer
!>     u(:,:,:,:) of shape (3,nx,ny,nz) at the library's memory without a copy.
!>     A view is read-only (do not write through it) and expires at the next call
!>     that changes the simulation; view_valid(generation) says whether it still holds.
!>     The type has no finalizer on purpose (a Fortran assignment copies the handle,
!>     and finalizing a copy would destroy the original's simulation): call destroy.
!>
!> Status codes are the lbib_status constants; the named constants of every enum of
!> the header are here with the same names and values (tests/bindings/check_fortran.py
!> compares them, and every interface, against the header).
!> The header's version macros are LBIB_BINDING_VERSION_NUMBER and
!> LBIB_BINDING_ABI_VERSION (Fortran names are case-insensitive, so LBIB_ABI_VERSION
!> would clash with the function lbib_abi_version()).
module lbib
  use, intrinsic :: iso_c_binding
  implicit none
  private :: c_strlen, binding_error, set_binding_error

  ! BEGIN GENERATED CONSTANTS (tools/bindings/sync_constants.py)
  ! ---- version of the header these bindings were written against ----------------
  integer(c_int32_t), parameter :: LBIB_BINDING_VERSION_NUMBER = 100
  integer(c_int32_t), parameter :: LBIB_BINDING_ABI_VERSION = 1

  ! ---- enum lbib_status ----------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_OK = 0
  integer(c_int32_t), parameter :: LBIB_EINVAL = -1
  integer(c_int32_t), parameter :: LBIB_ENOMEM = -2
  integer(c_int32_t), parameter :: LBIB_ESTATE = -3
  integer(c_int32_t), parameter :: LBIB_EIO = -4
  integer(c_int32_t), parameter :: LBIB_EUNSTABLE = -5
  integer(c_int32_t), parameter :: LBIB_ENOTSUP = -6
  integer(c_int32_t), parameter :: LBIB_EFORMAT = -7
  integer(c_int32_t), parameter :: LBIB_EINTERNAL = -8

  ! ---- enum lbib_option ----------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_OPT_TAU = 1
  integer(c_int32_t), parameter :: LBIB_OPT_COLLISION = 2
  integer(c_int32_t), parameter :: LBIB_OPT_TRT_MAGIC = 3
  integer(c_int32_t), parameter :: LBIB_OPT_STENCIL = 4
  integer(c_int32_t), parameter :: LBIB_OPT_BODY_FORCE = 5
  integer(c_int32_t), parameter :: LBIB_OPT_NUM_THREADS = 6
  integer(c_int32_t), parameter :: LBIB_OPT_PRECISION = 7
  integer(c_int32_t), parameter :: LBIB_OPT_VTK_FLOAT64 = 8
  integer(c_int32_t), parameter :: LBIB_OPT_VTK_COMPRESS = 9
  integer(c_int32_t), parameter :: LBIB_OPT_GUARD_INTERVAL = 10
  integer(c_int32_t), parameter :: LBIB_OPT_GUARD_ROLLBACK = 11
  integer(c_int32_t), parameter :: LBIB_OPT_GUARD_MAX_MACH = 12
  integer(c_int32_t), parameter :: LBIB_OPT_GUARD_DENSITY_MIN = 13
  integer(c_int32_t), parameter :: LBIB_OPT_GUARD_DENSITY_MAX = 14
  integer(c_int32_t), parameter :: LBIB_OPT_GUARD_MAX_NODE_SPEED = 15
  integer(c_int32_t), parameter :: LBIB_OPT_GUARD_MAX_STRETCH = 16
  integer(c_int32_t), parameter :: LBIB_OPT_MEMBRANE_INTERVAL = 17
  integer(c_int32_t), parameter :: LBIB_OPT_SLAB_BALANCE = 18
  integer(c_int32_t), parameter :: LBIB_OPT_TEMPERATURE = 19
  integer(c_int32_t), parameter :: LBIB_OPT_SEED = 20

  ! ---- enum lbib_report ----------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_REPORT_MAX_MACH = 100
  integer(c_int32_t), parameter :: LBIB_REPORT_TAU_MARGIN = 101
  integer(c_int32_t), parameter :: LBIB_REPORT_MASS = 102
  integer(c_int32_t), parameter :: LBIB_REPORT_MASS_DRIFT = 103
  integer(c_int32_t), parameter :: LBIB_REPORT_FORCE_BALANCE = 104
  integer(c_int32_t), parameter :: LBIB_REPORT_MAX_NODE_SPEED = 105
  integer(c_int32_t), parameter :: LBIB_REPORT_LAST_GOOD_STEP = 106
  integer(c_int32_t), parameter :: LBIB_REPORT_TIME_STEP = 107
  integer(c_int32_t), parameter :: LBIB_REPORT_TIME_FORCES = 108
  integer(c_int32_t), parameter :: LBIB_REPORT_TIME_SPREAD = 109
  integer(c_int32_t), parameter :: LBIB_REPORT_TIME_FLUID = 110
  integer(c_int32_t), parameter :: LBIB_REPORT_TIME_INTERP = 111
  integer(c_int32_t), parameter :: LBIB_REPORT_TIME_GUARDS = 112
  integer(c_int32_t), parameter :: LBIB_REPORT_TIME_WAIT = 113

  ! ---- enum lbib_collision -------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_COLLISION_BGK = 0
  integer(c_int32_t), parameter :: LBIB_COLLISION_TRT = 1
  integer(c_int32_t), parameter :: LBIB_COLLISION_MRT = 2

  ! ---- enum lbib_stencil ---------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_STENCIL_PHI2 = 2
  integer(c_int32_t), parameter :: LBIB_STENCIL_PHI3 = 3
  integer(c_int32_t), parameter :: LBIB_STENCIL_PHI4 = 4
  integer(c_int32_t), parameter :: LBIB_STENCIL_PHI4C = 5

  ! ---- enum lbib_precision -------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_PRECISION_DOUBLE = 0
  integer(c_int32_t), parameter :: LBIB_PRECISION_FLOAT = 1

  ! ---- enum lbib_face ------------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_FACE_XMIN = 0
  integer(c_int32_t), parameter :: LBIB_FACE_XMAX = 1
  integer(c_int32_t), parameter :: LBIB_FACE_YMIN = 2
  integer(c_int32_t), parameter :: LBIB_FACE_YMAX = 3
  integer(c_int32_t), parameter :: LBIB_FACE_ZMIN = 4
  integer(c_int32_t), parameter :: LBIB_FACE_ZMAX = 5

  ! ---- enum lbib_boundary --------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_BC_PERIODIC = 0
  integer(c_int32_t), parameter :: LBIB_BC_WALL = 1
  integer(c_int32_t), parameter :: LBIB_BC_MOVING_WALL = 2

  ! ---- enum lbib_field -----------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_FIELD_DENSITY = 1
  integer(c_int32_t), parameter :: LBIB_FIELD_VELOCITY = 2
  integer(c_int32_t), parameter :: LBIB_FIELD_FORCE = 3
  integer(c_int32_t), parameter :: LBIB_FIELD_SOLID = 4

  ! ---- enum lbib_mesh_key --------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_MESH_MODEL = 1
  integer(c_int32_t), parameter :: LBIB_MESH_KS = 2
  integer(c_int32_t), parameter :: LBIB_MESH_KALPHA = 3
  integer(c_int32_t), parameter :: LBIB_MESH_KB = 4
  integer(c_int32_t), parameter :: LBIB_MESH_KV = 5
  integer(c_int32_t), parameter :: LBIB_MESH_KA = 6
  integer(c_int32_t), parameter :: LBIB_MESH_K_TETHER = 7
  integer(c_int32_t), parameter :: LBIB_MESH_VOLUME = 8
  integer(c_int32_t), parameter :: LBIB_MESH_AREA = 9
  integer(c_int32_t), parameter :: LBIB_MESH_TAYLOR_D = 10
  integer(c_int32_t), parameter :: LBIB_MESH_INCLINATION = 11
  integer(c_int32_t), parameter :: LBIB_MESH_CENTRE_X = 12
  integer(c_int32_t), parameter :: LBIB_MESH_CENTRE_Y = 13
  integer(c_int32_t), parameter :: LBIB_MESH_CENTRE_Z = 14
  integer(c_int32_t), parameter :: LBIB_MESH_ENERGY_STRAIN = 15
  integer(c_int32_t), parameter :: LBIB_MESH_ENERGY_BENDING = 16
  integer(c_int32_t), parameter :: LBIB_MESH_ENERGY_VOLUME = 17
  integer(c_int32_t), parameter :: LBIB_MESH_ENERGY_AREA = 18
  integer(c_int32_t), parameter :: LBIB_MESH_ENERGY_TETHER = 19
  integer(c_int32_t), parameter :: LBIB_MESH_EDGE_MEAN = 20
  integer(c_int32_t), parameter :: LBIB_MESH_EDGE_MAX = 21
  integer(c_int32_t), parameter :: LBIB_MESH_REF_VOLUME = 22
  integer(c_int32_t), parameter :: LBIB_MESH_REF_AREA = 23
  integer(c_int32_t), parameter :: LBIB_MESH_VOLUME_DRIFT = 24
  integer(c_int32_t), parameter :: LBIB_MESH_AREA_DRIFT = 25
  integer(c_int32_t), parameter :: LBIB_MESH_MAX_STRETCH = 26
  integer(c_int32_t), parameter :: LBIB_MESH_MIN_AREA_RATIO = 27
  integer(c_int32_t), parameter :: LBIB_MESH_REFERENCE_SHARERS = 28
  integer(c_int32_t), parameter :: LBIB_MESH_FRICTION = 29
  integer(c_int32_t), parameter :: LBIB_MESH_NODE_MASS = 30

  ! ---- enum lbib_model -----------------------------------------------------------------
  integer(c_int32_t), parameter :: LBIB_MODEL_NONE = 0
  integer(c_int32_t), parameter :: LBIB_MODEL_TETHER = 1
  integer(c_int32_t), parameter :: LBIB_MODEL_SKALAK = 2
  integer(c_int32_t), parameter :: LBIB_MODEL_NEO_HOOKEAN = 3
  ! END GENERATED CONSTANTS

  ! ================================================================================
  ! Layer 1: the C functions
  ! ================================================================================
  interface
    ! ---- versions and errors --------------------------------------------------------
    function c_lbib_version_string() bind(c, name="lbib_version_string") result(r)
      import :: c_ptr
      type(c_ptr) :: r
    end function c_lbib_version_string

    function lbib_version_number() bind(c, name="lbib_version_number") result(r)
      import :: c_int32_t
      integer(c_int32_t) :: r
    end function lbib_version_number

    function lbib_abi_version() bind(c, name="lbib_abi_version") result(r)
      import :: c_int32_t
      integer(c_int32_t) :: r
    end function lbib_abi_version

    function c_lbib_status_string(status) bind(c, name="lbib_status_string") result(r)
      import :: c_int32_t, c_ptr
      integer(c_int32_t), value :: status
      type(c_ptr) :: r
    end function c_lbib_status_string

    function c_lbib_last_error() bind(c, name="lbib_last_error") result(r)
      import :: c_ptr
      type(c_ptr) :: r
    end function c_lbib_last_error

    ! ---- simulation life cycle and options ------------------------------------------
    function lbib_sim_create(out, nx, ny, nz) bind(c, name="lbib_sim_create") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), intent(out) :: out
      integer(c_int64_t), value :: nx, ny, nz
      integer(c_int32_t) :: r
    end function lbib_sim_create

    subroutine lbib_sim_destroy(sim) bind(c, name="lbib_sim_destroy")
      import :: c_ptr
      type(c_ptr), value :: sim
    end subroutine lbib_sim_destroy

    function lbib_sim_set_int(sim, key, val) bind(c, name="lbib_sim_set_int") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: key
      integer(c_int64_t), value :: val
      integer(c_int32_t) :: r
    end function lbib_sim_set_int

    function lbib_sim_set_real(sim, key, val) bind(c, name="lbib_sim_set_real") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: key
      real(c_double), value :: val
      integer(c_int32_t) :: r
    end function lbib_sim_set_real

    function lbib_sim_set_vec3(sim, key, v) bind(c, name="lbib_sim_set_vec3") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: key
      real(c_double), intent(in) :: v(3)
      integer(c_int32_t) :: r
    end function lbib_sim_set_vec3

    function lbib_sim_get_int(sim, key, out) bind(c, name="lbib_sim_get_int") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: key
      integer(c_int64_t), intent(out) :: out
      integer(c_int32_t) :: r
    end function lbib_sim_get_int

    function lbib_sim_get_real(sim, key, out) bind(c, name="lbib_sim_get_real") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: key
      real(c_double), intent(out) :: out
      integer(c_int32_t) :: r
    end function lbib_sim_get_real

    function lbib_sim_get_vec3(sim, key, out) bind(c, name="lbib_sim_get_vec3") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: key
      real(c_double), intent(out) :: out(3)
      integer(c_int32_t) :: r
    end function lbib_sim_get_vec3

    !> velocity: absent (NULL) unless bc_kind is LBIB_BC_MOVING_WALL.
    function lbib_sim_set_boundary(sim, face, bc_kind, velocity) bind(c, name="lbib_sim_set_boundary") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: face
      integer(c_int32_t), value :: bc_kind
      real(c_double), intent(in), optional :: velocity(3)
      integer(c_int32_t) :: r
    end function lbib_sim_set_boundary

    !> velocity: absent (NULL) or 3 doubles, the wall velocity (zeros unless moving).
    function lbib_sim_get_boundary(sim, face, bc_kind, velocity) bind(c, name="lbib_sim_get_boundary") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: face
      integer(c_int32_t), intent(out) :: bc_kind
      real(c_double), intent(out), optional :: velocity(3)
      integer(c_int32_t) :: r
    end function lbib_sim_get_boundary

    !> mask: nx*ny*nz bytes, nonzero = solid.
    function lbib_sim_set_solid(sim, mask, length) bind(c, name="lbib_sim_set_solid") result(r)
      import :: c_int32_t, c_int64_t, c_int8_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int8_t), intent(in) :: mask(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_sim_set_solid

    function lbib_sim_step(sim, nsteps) bind(c, name="lbib_sim_step") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int64_t), value :: nsteps
      integer(c_int32_t) :: r
    end function lbib_sim_step

    function lbib_sim_get_step(sim, out) bind(c, name="lbib_sim_get_step") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int64_t), intent(out) :: out
      integer(c_int32_t) :: r
    end function lbib_sim_get_step

    function lbib_sim_get_size(sim, nx, ny, nz) bind(c, name="lbib_sim_get_size") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int64_t), intent(out), optional :: nx, ny, nz
      integer(c_int32_t) :: r
    end function lbib_sim_get_size

    function lbib_sim_copy_field(sim, field, dst, length) bind(c, name="lbib_sim_copy_field") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: field
      real(c_double), intent(out) :: dst(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_sim_copy_field

    function lbib_sim_set_field(sim, field, src, length) bind(c, name="lbib_sim_set_field") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: field
      real(c_double), intent(in) :: src(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_sim_set_field

    !> out: a C pointer to length doubles owned by the simulation (read-only); see
    !> lbib_simulation%view_field for the Fortran-pointer form.
    function lbib_sim_view_field(sim, field, out, length, generation) bind(c, name="lbib_sim_view_field") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: field
      type(c_ptr), intent(out) :: out
      integer(c_int64_t), intent(out) :: length
      integer(c_int64_t), intent(out), optional :: generation
      integer(c_int32_t) :: r
    end function lbib_sim_view_field

    function lbib_sim_get_generation(sim, out) bind(c, name="lbib_sim_get_generation") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int64_t), intent(out) :: out
      integer(c_int32_t) :: r
    end function lbib_sim_get_generation

    ! ---- meshes --------------------------------------------------------------------
    !> xyz(3*nverts); tris(3*ntris), 0-based vertex indices, may be absent if ntris = 0.
    function lbib_mesh_add(sim, xyz, nverts, tris, ntris, out_id) bind(c, name="lbib_mesh_add") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      real(c_double), intent(in) :: xyz(*)
      integer(c_int64_t), value :: nverts
      integer(c_int32_t), intent(in), optional :: tris(*)
      integer(c_int64_t), value :: ntris
      integer(c_int32_t), intent(out) :: out_id
      integer(c_int32_t) :: r
    end function lbib_mesh_add

    function lbib_mesh_add_sphere(sim, centre, radius, subdivisions, out_id) &
        bind(c, name="lbib_mesh_add_sphere") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      real(c_double), intent(in) :: centre(3)
      real(c_double), value :: radius
      integer(c_int32_t), value :: subdivisions
      integer(c_int32_t), intent(out) :: out_id
      integer(c_int32_t) :: r
    end function lbib_mesh_add_sphere

    function lbib_mesh_add_rbc(sim, centre, radius, subdivisions, out_id) &
        bind(c, name="lbib_mesh_add_rbc") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      real(c_double), intent(in) :: centre(3)
      real(c_double), value :: radius
      integer(c_int32_t), value :: subdivisions
      integer(c_int32_t), intent(out) :: out_id
      integer(c_int32_t) :: r
    end function lbib_mesh_add_rbc

    function lbib_mesh_add_ellipsoid(sim, centre, semi_axes, subdivisions, out_id) &
        bind(c, name="lbib_mesh_add_ellipsoid") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      real(c_double), intent(in) :: centre(3)
      real(c_double), intent(in) :: semi_axes(3)
      integer(c_int32_t), value :: subdivisions
      integer(c_int32_t), intent(out) :: out_id
      integer(c_int32_t) :: r
    end function lbib_mesh_add_ellipsoid

    !> path: NUL-terminated; the wrapper lbib_mesh_load takes a Fortran string.
    function c_lbib_mesh_load(sim, path, out_id) bind(c, name="lbib_mesh_load") result(r)
      import :: c_int32_t, c_char, c_ptr
      type(c_ptr), value :: sim
      character(kind=c_char), intent(in) :: path(*)
      integer(c_int32_t), intent(out) :: out_id
      integer(c_int32_t) :: r
    end function c_lbib_mesh_load

    function lbib_mesh_set_reference(sim, id, xyz, length) bind(c, name="lbib_mesh_set_reference") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(in) :: xyz(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_set_reference

    function lbib_mesh_count(sim, out) bind(c, name="lbib_mesh_count") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int64_t), intent(out) :: out
      integer(c_int32_t) :: r
    end function lbib_mesh_count

    function lbib_mesh_get_ids(sim, dst, length) bind(c, name="lbib_mesh_get_ids") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), intent(out) :: dst(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_get_ids

    function lbib_mesh_get_size(sim, id, nverts, ntris) bind(c, name="lbib_mesh_get_size") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      integer(c_int64_t), intent(out), optional :: nverts, ntris
      integer(c_int32_t) :: r
    end function lbib_mesh_get_size

    function lbib_mesh_copy_triangles(sim, id, dst, length) bind(c, name="lbib_mesh_copy_triangles") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      integer(c_int32_t), intent(out) :: dst(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_copy_triangles

    function lbib_mesh_remove(sim, id) bind(c, name="lbib_mesh_remove") result(r)
      import :: c_int32_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      integer(c_int32_t) :: r
    end function lbib_mesh_remove

    function lbib_mesh_set_int(sim, id, key, val) bind(c, name="lbib_mesh_set_int") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      integer(c_int32_t), value :: key
      integer(c_int64_t), value :: val
      integer(c_int32_t) :: r
    end function lbib_mesh_set_int

    function lbib_mesh_get_int(sim, id, key, out) bind(c, name="lbib_mesh_get_int") result(r)
      import :: c_int32_t, c_int64_t, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      integer(c_int32_t), value :: key
      integer(c_int64_t), intent(out) :: out
      integer(c_int32_t) :: r
    end function lbib_mesh_get_int

    function lbib_mesh_set_real(sim, id, key, val) bind(c, name="lbib_mesh_set_real") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      integer(c_int32_t), value :: key
      real(c_double), value :: val
      integer(c_int32_t) :: r
    end function lbib_mesh_set_real

    function lbib_mesh_get_real(sim, id, key, out) bind(c, name="lbib_mesh_get_real") result(r)
      import :: c_int32_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      integer(c_int32_t), value :: key
      real(c_double), intent(out) :: out
      integer(c_int32_t) :: r
    end function lbib_mesh_get_real

    function lbib_mesh_set_forces(sim, id, f, length) bind(c, name="lbib_mesh_set_forces") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(in) :: f(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_set_forces

    function lbib_mesh_set_positions(sim, id, xyz, length) bind(c, name="lbib_mesh_set_positions") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(in) :: xyz(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_set_positions

    function lbib_mesh_set_velocities(sim, id, v, length) bind(c, name="lbib_mesh_set_velocities") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(in) :: v(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_set_velocities

    function lbib_mesh_set_anchors(sim, id, xyz, length) bind(c, name="lbib_mesh_set_anchors") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(in) :: xyz(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_set_anchors

    function lbib_mesh_copy_positions(sim, id, dst, length) bind(c, name="lbib_mesh_copy_positions") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(out) :: dst(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_copy_positions

    function lbib_mesh_copy_velocities(sim, id, dst, length) bind(c, name="lbib_mesh_copy_velocities") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(out) :: dst(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_copy_velocities

    function lbib_mesh_copy_forces(sim, id, dst, length) bind(c, name="lbib_mesh_copy_forces") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(out) :: dst(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_copy_forces

    function lbib_mesh_eval_forces(sim, id, dst, length) bind(c, name="lbib_mesh_eval_forces") result(r)
      import :: c_int32_t, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: sim
      integer(c_int32_t), value :: id
      real(c_double), intent(out) :: dst(*)
      integer(c_int64_t), value :: length
      integer(c_int32_t) :: r
    end function lbib_mesh_eval_forces

    ! ---- output and checkpoints (wrappers with Fortran strings below) ----------------
    function c_lbib_write_vtk(sim, path_prefix) bind(c, name="lbib_write_vtk") result(r)
      import :: c_int32_t, c_char, c_ptr
      type(c_ptr), value :: sim
      character(kind=c_char), intent(in) :: path_prefix(*)
      integer(c_int32_t) :: r
    end function c_lbib_write_vtk

    function c_lbib_checkpoint_save(sim, path) bind(c, name="lbib_checkpoint_save") result(r)
      import :: c_int32_t, c_char, c_ptr
      type(c_ptr), value :: sim
      character(kind=c_char), intent(in) :: path(*)
      integer(c_int32_t) :: r
    end function c_lbib_checkpoint_save

    function c_lbib_checkpoint_load(out, path) bind(c, name="lbib_checkpoint_load") result(r)
      import :: c_int32_t, c_char, c_ptr
      type(c_ptr), intent(out) :: out
      character(kind=c_char), intent(in) :: path(*)
      integer(c_int32_t) :: r
    end function c_lbib_checkpoint_load

    ! ---- libc --------------------------------------------------------------------
    function c_strlen(s) bind(c, name="strlen") result(n)
      import :: c_ptr, c_size_t
      type(c_ptr), value :: s
      integer(c_size_t) :: n
    end function c_strlen
  end interface

  ! ================================================================================
  ! Layer 2: type(lbib_simulation)
  ! ================================================================================
  !> A simulation handle with its grid size. Default-initialised to "no simulation";
  !> every procedure on an uncreated or destroyed one returns LBIB_EINVAL from the
  !> library ("sim is NULL"). Copies share the handle: destroy exactly one of them.
  type :: lbib_simulation
    type(c_ptr) :: handle = c_null_ptr
    integer(c_int64_t) :: nx = 0, ny = 0, nz = 0
  contains
    procedure :: create => lbib_simulation_create
    procedure :: destroy => lbib_simulation_destroy
    procedure :: load => lbib_simulation_load
    procedure :: save => lbib_simulation_save
    procedure :: write_vtk => lbib_simulation_write_vtk
    procedure :: step => lbib_simulation_step
    procedure :: generation => lbib_simulation_generation
    procedure :: view_valid => lbib_simulation_view_valid
    procedure, private :: copy_vector => lbib_simulation_copy_vector
    procedure, private :: copy_scalar => lbib_simulation_copy_scalar
    generic :: copy_field => copy_vector, copy_scalar
    procedure, private :: view_vector => lbib_simulation_view_vector
    procedure, private :: view_scalar => lbib_simulation_view_scalar
    generic :: view_field => view_vector, view_scalar
  end type lbib_simulation

  !> Message of the last refusal made by this module itself (not by the library),
  !> e.g. a rank-4 view of the scalar density, and the library's message at that
  !> moment. Cleared at the start of every layer-2 call; lbib_last_error() returns it
  !> while set and the library's message has not changed since (a later failed call
  !> through the C interfaces has its own). Per thread under OpenMP.
  character(len=:), allocatable :: binding_error, binding_error_lib
  !$omp threadprivate(binding_error, binding_error_lib)

contains

  ! ---- strings ---------------------------------------------------------------------

  !> A Fortran string as a NUL-terminated C string (trailing blanks trimmed).
  function lbib_c_string(s) result(cs)
    character(len=*), intent(in) :: s
    character(kind=c_char, len=:), allocatable :: cs
    cs = trim(s) // c_null_char
  end function lbib_c_string

  !> A NUL-terminated C string (a library-owned pointer) copied into a Fortran string;
  !> a NULL pointer gives "".
  function lbib_f_string(p) result(s)
    type(c_ptr), intent(in) :: p
    character(len=:), allocatable :: s
    character(kind=c_char), pointer :: chars(:)
    integer :: n, i
    if (.not. c_associated(p)) then
      s = ""
      return
    end if
    n = int(c_strlen(p))
    call c_f_pointer(p, chars, [n])
    allocate(character(len=n) :: s)
    do i = 1, n
      s(i:i) = chars(i)
    end do
  end function lbib_f_string

  !> The library's version, e.g. "0.1.0".
  function lbib_version_string() result(s)
    character(len=:), allocatable :: s
    s = lbib_f_string(c_lbib_version_string())
  end function lbib_version_string

  !> The English name of a status code ("LBIB_EINVAL: invalid argument").
  function lbib_status_string(status) result(s)
    integer(c_int32_t), intent(in) :: status
    character(len=:), allocatable :: s
    s = lbib_f_string(c_lbib_status_string(status))
  end function lbib_status_string

  !> The message of the last failed call on this thread: the library's, or the
  !> module's own if the last layer-2 call refused before reaching the library and no
  !> call has failed in the library since.
  function lbib_last_error() result(s)
    character(len=:), allocatable :: s
    s = lbib_f_string(c_lbib_last_error())
    if (allocated(binding_error)) then
      if (s == binding_error_lib) s = binding_error
    end if
  end function lbib_last_error

  !> lbib_mesh_load with a Fortran file name.
  function lbib_mesh_load(sim, path, out_id) result(r)
    type(c_ptr), intent(in) :: sim
    character(len=*), intent(in) :: path
    integer(c_int32_t), intent(out) :: out_id
    integer(c_int32_t) :: r
    r = c_lbib_mesh_load(sim, lbib_c_string(path), out_id)
  end function lbib_mesh_load

  !> lbib_write_vtk with a Fortran path prefix.
  function lbib_write_vtk(sim, path_prefix) result(r)
    type(c_ptr), intent(in) :: sim
    character(len=*), intent(in) :: path_prefix
    integer(c_int32_t) :: r
    r = c_lbib_write_vtk(sim, lbib_c_string(path_prefix))
  end function lbib_write_vtk

  !> lbib_checkpoint_save with a Fortran file name.
  function lbib_checkpoint_save(sim, path) result(r)
    type(c_ptr), intent(in) :: sim
    character(len=*), intent(in) :: path
    integer(c_int32_t) :: r
    r = c_lbib_checkpoint_save(sim, lbib_c_string(path))
  end function lbib_checkpoint_save

  !> lbib_checkpoint_load with a Fortran file name; out is a new raw handle (C_NULL_PTR
  !> on failure). lbib_simulation%load wraps it into the derived type.
  function lbib_checkpoint_load(out, path) result(r)
    type(c_ptr), intent(out) :: out
    character(len=*), intent(in) :: path
    integer(c_int32_t) :: r
    r = c_lbib_checkpoint_load(out, lbib_c_string(path))
  end function lbib_checkpoint_load

  subroutine set_binding_error(msg)
    character(len=*), intent(in) :: msg
    binding_error = msg
    binding_error_lib = lbib_f_string(c_lbib_last_error())
  end subroutine set_binding_error

  !> The simulation's size from the library (not the cached nx, ny, nz, which a
  !> handle set through the C interfaces, e.g. by lbib_checkpoint_load, lacks).
  subroutine live_size(self, n)
    class(lbib_simulation), intent(in) :: self
    integer(c_int64_t), intent(out) :: n(3)
    n = 0
    if (lbib_sim_get_size(self%handle, n(1), n(2), n(3)) /= LBIB_OK) n = 0
  end subroutine live_size

  ! ---- type(lbib_simulation) ------------------------------------------------------

  !> Creates a simulation of nx*ny*nz cells (all faces periodic, at rest). A previous
  !> simulation held by self is NOT destroyed (it may be shared by a copy): destroy
  !> it first. Returns the library status.
  function lbib_simulation_create(self, nx, ny, nz) result(r)
    class(lbib_simulation), intent(inout) :: self
    integer, intent(in) :: nx, ny, nz
    integer(c_int32_t) :: r
    type(c_ptr) :: h
    if (allocated(binding_error)) deallocate(binding_error)
    r = lbib_sim_create(h, int(nx, c_int64_t), int(ny, c_int64_t), int(nz, c_int64_t))
    if (r /= LBIB_OK) return
    self%handle = h
    self%nx = nx
    self%ny = ny
    self%nz = nz
  end function lbib_simulation_create

  !> Destroys the simulation (idempotent: a second call, or one on a never-created
  !> simulation, does nothing). Views into it become invalid.
  subroutine lbib_simulation_destroy(self)
    class(lbib_simulation), intent(inout) :: self
    if (c_associated(self%handle)) call lbib_sim_destroy(self%handle)
    self%handle = c_null_ptr
    self%nx = 0
    self%ny = 0
    self%nz = 0
  end subroutine lbib_simulation_destroy

  !> Creates the simulation from a checkpoint file (as create: a previous simulation
  !> held by self is not destroyed). Returns the library status.
  function lbib_simulation_load(self, path) result(r)
    class(lbib_simulation), intent(inout) :: self
    character(len=*), intent(in) :: path
    integer(c_int32_t) :: r
    type(c_ptr) :: h
    integer(c_int64_t) :: nx, ny, nz
    if (allocated(binding_error)) deallocate(binding_error)
    r = lbib_checkpoint_load(h, path)
    if (r /= LBIB_OK) return
    r = lbib_sim_get_size(h, nx, ny, nz)
    if (r /= LBIB_OK) then
      call lbib_sim_destroy(h)
      return
    end if
    self%handle = h
    self%nx = nx
    self%ny = ny
    self%nz = nz
  end function lbib_simulation_load

  !> Saves a checkpoint. Returns the library status.
  function lbib_simulation_save(self, path) result(r)
    class(lbib_simulation), intent(in) :: self
    character(len=*), intent(in) :: path
    integer(c_int32_t) :: r
    if (allocated(binding_error)) deallocate(binding_error)
    r = lbib_checkpoint_save(self%handle, path)
  end function lbib_simulation_save

  !> Writes <prefix>.vti and one <prefix>_mesh<id>.vtp per mesh. Returns the status.
  function lbib_simulation_write_vtk(self, path_prefix) result(r)
    class(lbib_simulation), intent(in) :: self
    character(len=*), intent(in) :: path_prefix
    integer(c_int32_t) :: r
    if (allocated(binding_error)) deallocate(binding_error)
    r = lbib_write_vtk(self%handle, path_prefix)
  end function lbib_simulation_write_vtk

  !> Advances by nsteps time steps. Returns the library status.
  function lbib_simulation_step(self, nsteps) result(r)
    class(lbib_simulation), intent(in) :: self
    integer, intent(in) :: nsteps
    integer(c_int32_t) :: r
    if (allocated(binding_error)) deallocate(binding_error)
    r = lbib_sim_step(self%handle, int(nsteps, c_int64_t))
  end function lbib_simulation_step

  !> The current generation of the state (changes whenever views expire); -1 if the
  !> simulation is not live.
  function lbib_simulation_generation(self) result(g)
    class(lbib_simulation), intent(in) :: self
    integer(c_int64_t) :: g
    if (lbib_sim_get_generation(self%handle, g) /= LBIB_OK) g = -1
  end function lbib_simulation_generation

  !> Whether a view taken at generation g is still valid.
  function lbib_simulation_view_valid(self, g) result(ok)
    class(lbib_simulation), intent(in) :: self
    integer(c_int64_t), intent(in) :: g
    logical :: ok
    integer(c_int64_t) :: now
    ok = .false.
    if (lbib_sim_get_generation(self%handle, now) == LBIB_OK) ok = (now == g)
  end function lbib_simulation_view_valid

  !> Copies a vector field (LBIB_FIELD_VELOCITY, _FORCE) into u(3,nx,ny,nz).
  function lbib_simulation_copy_vector(self, field, u) result(r)
    class(lbib_simulation), intent(in) :: self
    integer(c_int32_t), intent(in) :: field
    real(c_double), contiguous, intent(out) :: u(:,:,:,:)
    integer(c_int32_t) :: r
    integer(c_int64_t) :: n(3)
    character(len=160) :: msg
    if (allocated(binding_error)) deallocate(binding_error)
    call live_size(self, n)
    ! (the right number of values in another shape, w(nx,ny,nz,3) say, would be
    ! filled silently in the wrong layout)
    if (c_associated(self%handle) .and. n(1) > 0 .and. &
        any(shape(u, kind=c_int64_t) /= [3_c_int64_t, n(1), n(2), n(3)])) then
      write (msg, '(a,3(i0,a),4(i0,a))') "lbib_simulation%copy_field: u must have shape (3, ", n(1), ", ", &
          n(2), ", ", n(3), "), got (", size(u, 1), ", ", size(u, 2), ", ", size(u, 3), ", ", size(u, 4), ")"
      call set_binding_error(trim(msg))
      r = LBIB_EINVAL
      return
    end if
    r = lbib_sim_copy_field(self%handle, field, u, size(u, kind=c_int64_t))
  end function lbib_simulation_copy_vector

  !> Copies a scalar field (LBIB_FIELD_DENSITY, _SOLID) into rho(nx,ny,nz).
  function lbib_simulation_copy_scalar(self, field, rho) result(r)
    class(lbib_simulation), intent(in) :: self
    integer(c_int32_t), intent(in) :: field
    real(c_double), contiguous, intent(out) :: rho(:,:,:)
    integer(c_int32_t) :: r
    integer(c_int64_t) :: n(3)
    character(len=160) :: msg
    if (allocated(binding_error)) deallocate(binding_error)
    call live_size(self, n)
    if (c_associated(self%handle) .and. n(1) > 0 .and. any(shape(rho, kind=c_int64_t) /= n)) then
      write (msg, '(a,3(i0,a),3(i0,a))') "lbib_simulation%copy_field: rho must have shape (", n(1), ", ", &
          n(2), ", ", n(3), "), got (", size(rho, 1), ", ", size(rho, 2), ", ", size(rho, 3), ")"
      call set_binding_error(trim(msg))
      r = LBIB_EINVAL
      return
    end if
    r = lbib_sim_copy_field(self%handle, field, rho, size(rho, kind=c_int64_t))
  end function lbib_simulation_copy_scalar

  !> Points u at a vector field, shape (3,nx,ny,nz), without a copy. Read-only; valid
  !> while view_valid(generation) holds (until the next step, setter or mesh change).
  !> On failure u is nullified.
  function lbib_simulation_view_vector(self, field, u, generation) result(r)
    class(lbib_simulation), intent(in) :: self
    integer(c_int32_t), intent(in) :: field
    real(c_double), pointer, intent(out) :: u(:,:,:,:)
    integer(c_int64_t), intent(out), optional :: generation
    integer(c_int32_t) :: r
    type(c_ptr) :: p
    integer(c_int64_t) :: n, g, sz(3)
    if (allocated(binding_error)) deallocate(binding_error)
    nullify(u)
    r = lbib_sim_view_field(self%handle, field, p, n, g)
    if (r /= LBIB_OK) return
    call live_size(self, sz)
    if (n /= 3 * product(sz)) then
      call set_binding_error("lbib_simulation%view_field: field has one value per cell; " // &
                             "view it with a rank-3 pointer rho(:,:,:)")
      r = LBIB_EINVAL
      return
    end if
    call c_f_pointer(p, u, [3_c_int64_t, sz(1), sz(2), sz(3)])
    if (present(generation)) generation = g
  end function lbib_simulation_view_vector

  !> Points rho at a scalar field, shape (nx,ny,nz), without a copy (as view_vector).
  function lbib_simulation_view_scalar(self, field, rho, generation) result(r)
    class(lbib_simulation), intent(in) :: self
    integer(c_int32_t), intent(in) :: field
    real(c_double), pointer, intent(out) :: rho(:,:,:)
    integer(c_int64_t), intent(out), optional :: generation
    integer(c_int32_t) :: r
    type(c_ptr) :: p
    integer(c_int64_t) :: n, g, sz(3)
    if (allocated(binding_error)) deallocate(binding_error)
    nullify(rho)
    r = lbib_sim_view_field(self%handle, field, p, n, g)
    if (r /= LBIB_OK) return
    call live_size(self, sz)
    if (n /= product(sz)) then
      call set_binding_error("lbib_simulation%view_field: field has three values per cell; " // &
                             "view it with a rank-4 pointer u(:,:,:,:)")
      r = LBIB_EINVAL
      return
    end if
    call c_f_pointer(p, rho, [sz(1), sz(2), sz(3)])
    if (present(generation)) generation = g
  end function lbib_simulation_view_scalar

end module lbib
