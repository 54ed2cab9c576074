! A Fortran host of lbib through bindings/fortran/lbib.f90 only.
!
!  1. Momentum balance: a ring of 12 marker points in a periodic box, with the same
!     host force on every node set every step; the fluid is read through zero-copy
!     views. Guo forcing adds exactly the spread force to the momentum each step and
!     the velocity output carries half the force of the last step, so after n steps
!     sum(rho*u) - sum(F)/2 = n * sum(node forces), to round-off; the nodes move
!     along the force.
!  2. Force balance of a tethered sphere in a flow driven by a body force g: in the
!     steady state the tethers hold the sphere against the whole drive, so
!     sum(node forces) = -g * (number of fluid cells), and the mean node displacement
!     from the anchors is g*V/(k*nverts). The drag against the mean velocity is
!     compared with Hasimoto's periodic array of spheres (loosely: the hydrodynamic
!     radius of an immersed-boundary sphere is not exactly its nominal radius).
!  3. A checkpoint continues bit-identically; VTK files appear.
!  4. Refusals: status and message of bad calls, and that they change nothing.
!  5. Every other entry point once, with a result checked where it has one.
! Prints each failure and "N passed, M failed"; exits 1 on any failure.
program fortran_scene
  use, intrinsic :: iso_c_binding
  use, intrinsic :: ieee_arithmetic, only: ieee_value, ieee_quiet_nan
  use lbib
  implicit none

  integer :: npass = 0, nfail = 0

  call check(lbib_abi_version() == LBIB_BINDING_ABI_VERSION, "ABI version of the library vs the bindings")
  call check(lbib_version_number() == LBIB_BINDING_VERSION_NUMBER, "version number of the library vs the bindings")
  call check(len(lbib_version_string()) > 0, "version string: "//lbib_version_string())
  call check(index(lbib_status_string(LBIB_EINVAL), "EINVAL") > 0, "status string of LBIB_EINVAL")

  call momentum_balance()
  call tethered_sphere()
  call checkpoint_and_vtk()
  call refusals()
  call every_entry_point()

  print '(i0, a, i0, a)', npass, " passed, ", nfail, " failed"
  if (nfail > 0) error stop 1

contains

  subroutine check(cond, what)
    logical, intent(in) :: cond
    character(len=*), intent(in) :: what
    if (cond) then
      npass = npass + 1
    else
      nfail = nfail + 1
      print '(a)', "FAIL: " // what // "  [last error: " // lbib_last_error() // "]"
    end if
  end subroutine check

  !> A refused call: its status, and a message that names the function and contains hint.
  subroutine refused(st, expect, fname, hint)
    integer(c_int32_t), intent(in) :: st, expect
    character(len=*), intent(in) :: fname, hint
    character(len=16) :: a, b
    write (a, '(i0)') st
    write (b, '(i0)') expect
    call check(st == expect, fname // " returned " // trim(a) // ", expected " // trim(b))
    call check(index(lbib_last_error(), fname) > 0, "message lacks '" // fname // "'")
    call check(index(lbib_last_error(), hint) > 0, "message lacks '" // hint // "'")
  end subroutine refused

  logical function close_to(a, b, rtol)
    real(c_double), intent(in) :: a(:), b(:), rtol
    close_to = norm2(a - b) <= rtol * norm2(b)
  end function close_to

  ! --------------------------------------------------------------------------------
  subroutine momentum_balance()
    integer, parameter :: n = 16, nnodes = 12, nsteps = 200
    real(c_double), parameter :: f(3) = [2.0d-4, 1.0d-4, -5.0d-5]
    type(lbib_simulation) :: sim
    real(c_double), pointer :: u(:,:,:,:), frc(:,:,:,:), rho(:,:,:)
    real(c_double) :: xyz(3, nnodes), x0(3, nnodes), forces(3, nnodes), vel(3, nnodes)
    real(c_double) :: p(3), fsum(3), total(3), disp(3), vmean(3)
    real(c_double), parameter :: pi = acos(-1.0d0)
    integer(c_int64_t) :: g, gold, step
    integer(c_int32_t) :: id, st
    type(c_ptr) :: raw
    integer(c_int64_t) :: rawlen
    integer :: i, k, a

    call check(sim%create(n, n, n) == LBIB_OK, "create 16^3")
    call check(lbib_sim_set_real(sim%handle, LBIB_OPT_TAU, 0.8d0) == LBIB_OK, "tau 0.8")
    call check(lbib_sim_set_int(sim%handle, LBIB_OPT_STENCIL, int(LBIB_STENCIL_PHI4, c_int64_t)) == LBIB_OK, &
               "stencil phi4")
    ! A ring in the plane z = 0.3: its phi4 stencils wrap through the periodic z faces.
    do i = 1, nnodes
      xyz(:, i) = [8.0d0 + 4.0d0 * cos(2 * pi * (i - 1) / nnodes), 8.0d0 + 4.0d0 * sin(2 * pi * (i - 1) / nnodes), &
                   0.3d0]
      forces(:, i) = f
    end do
    x0 = xyz
    call check(lbib_mesh_add(sim%handle, xyz, int(nnodes, c_int64_t), ntris=0_c_int64_t, out_id=id) == LBIB_OK, &
               "add marker ring without triangles")

    st = sim%view_field(LBIB_FIELD_VELOCITY, u, gold)
    call check(st == LBIB_OK .and. associated(u), "view velocity before stepping")
    call check(all(shape(u) == [3, n, n, n]), "view shape (3,nx,ny,nz)")
    do k = 1, nsteps
      call check(lbib_mesh_set_forces(sim%handle, id, forces, int(3 * nnodes, c_int64_t)) == LBIB_OK, "set forces")
      call check(sim%step(1) == LBIB_OK, "step")
      if (mod(k, 50) == 0) then
        call check(.not. sim%view_valid(gold), "a view expires at the next step")
        st = sim%view_field(LBIB_FIELD_VELOCITY, u, g)
        call check(st == LBIB_OK .and. sim%view_valid(g), "fresh view is valid")
        gold = g
      end if
    end do
    st = lbib_sim_get_step(sim%handle, step)
    call check(st == LBIB_OK .and. step == nsteps, "step count")

    st = sim%view_field(LBIB_FIELD_VELOCITY, u, g)
    call check(st == LBIB_OK, "view velocity")
    st = sim%view_field(LBIB_FIELD_DENSITY, rho)
    call check(st == LBIB_OK .and. all(shape(rho) == [n, n, n]), "view density, shape (nx,ny,nz)")
    st = sim%view_field(LBIB_FIELD_FORCE, frc)
    call check(st == LBIB_OK, "view force")
    call check(sim%view_valid(g), "taking views does not expire views")
    ! The view is the library's memory, not a copy.
    st = lbib_sim_view_field(sim%handle, LBIB_FIELD_VELOCITY, raw, rawlen)
    call check(st == LBIB_OK .and. c_associated(raw, c_loc(u)) .and. rawlen == 3 * n**3, "view is zero-copy")

    do a = 1, 3
      p(a) = sum(rho * u(a, :, :, :))
      fsum(a) = sum(frc(a, :, :, :))
    end do
    total = nnodes * f
    call check(close_to(fsum, total, 1d-12), "spread force field sums to the node forces")
    call check(close_to(p - 0.5d0 * fsum, nsteps * total, 1d-9), "momentum = steps * total force")
    if (.not. close_to(p - 0.5d0 * fsum, nsteps * total, 1d-9)) print *, "momentum", p - 0.5d0 * fsum, &
        "expected", nsteps * total

    call check(lbib_mesh_copy_positions(sim%handle, id, xyz, int(3 * nnodes, c_int64_t)) == LBIB_OK, "positions")
    call check(lbib_mesh_copy_velocities(sim%handle, id, vel, int(3 * nnodes, c_int64_t)) == LBIB_OK, "velocities")
    disp = sum(xyz - x0, dim=2) / nnodes
    vmean = sum(vel, dim=2) / nnodes
    call check(dot_product(disp, f) > 0.99d0 * norm2(disp) * norm2(f), "nodes moved along the force")
    call check(dot_product(vmean, f) > 0.99d0 * norm2(vmean) * norm2(f), "node velocities along the force")
    ! Sanity of the scale: the nodes cannot outrun the fluid's mean momentum by orders.
    call check(norm2(disp) > 0 .and. norm2(disp) < 10.0d0, "node displacement of a sensible size")

    call sim%destroy()
    call check(.not. c_associated(sim%handle), "destroy clears the handle")
    call sim%destroy() ! idempotent
  end subroutine momentum_balance

  ! --------------------------------------------------------------------------------
  subroutine tethered_sphere()
    integer, parameter :: n = 16, nsteps = 2000
    real(c_double), parameter :: g(3) = [2.0d-6, 0.0d0, 0.0d0], radius = 3.0d0, ktether = 0.5d0
    real(c_double), parameter :: pi = acos(-1.0d0)
    type(lbib_simulation) :: sim
    real(c_double), allocatable :: x0(:, :), x(:, :), fn(:, :), u(:,:,:,:), rho(:,:,:)
    real(c_double) :: drive(3), ftot(3), disp(3), umean, mu, phi, target, lo, hi, ah, ktmp
    integer(c_int32_t) :: id, st
    integer(c_int64_t) :: nv, nt, model
    integer :: i

    call check(sim%create(n, n, n) == LBIB_OK, "create")
    call check(lbib_sim_set_real(sim%handle, LBIB_OPT_TAU, 1.0d0) == LBIB_OK, "tau 1")
    call check(lbib_sim_set_vec3(sim%handle, LBIB_OPT_BODY_FORCE, g) == LBIB_OK, "body force")
    call check(lbib_mesh_add_sphere(sim%handle, [8.0d0, 8.0d0, 8.0d0], radius, 2_c_int32_t, id) == LBIB_OK, &
               "add sphere")
    st = lbib_mesh_get_size(sim%handle, id, nv, nt)
    call check(st == LBIB_OK .and. nv == 162 .and. nt == 320, &
               "icosphere k=2 has 162 vertices and 320 triangles")
    call check(lbib_mesh_set_int(sim%handle, id, LBIB_MESH_MODEL, int(LBIB_MODEL_TETHER, c_int64_t)) == LBIB_OK, &
               "tether model")
    st = lbib_mesh_get_int(sim%handle, id, LBIB_MESH_MODEL, model)
    call check(st == LBIB_OK .and. &
               model == LBIB_MODEL_TETHER, "model reads back")
    call check(lbib_mesh_set_real(sim%handle, id, LBIB_MESH_K_TETHER, ktether) == LBIB_OK, "tether stiffness")
    st = lbib_mesh_get_real(sim%handle, id, LBIB_MESH_K_TETHER, ktmp)
    call check(st == LBIB_OK .and. ktmp == ktether, &
               "tether stiffness reads back")
    allocate(x0(3, nv), x(3, nv), fn(3, nv), u(3, n, n, n), rho(n, n, n))
    call check(lbib_mesh_copy_positions(sim%handle, id, x0, 3 * nv) == LBIB_OK, "anchor positions")

    call check(sim%step(nsteps) == LBIB_OK, "steps")
    call check(lbib_mesh_copy_forces(sim%handle, id, fn, 3 * nv) == LBIB_OK, "node forces")
    call check(lbib_mesh_copy_positions(sim%handle, id, x, 3 * nv) == LBIB_OK, "positions")
    drive = g * real(n, c_double)**3
    ftot = sum(fn, dim=2)
    ! The approach to the steady state has a slow tail (2e-4 at 2000 steps).
    call check(close_to(ftot, -drive, 5d-4), "tethers balance the body force on the whole fluid")
    if (.not. close_to(ftot, -drive, 5d-4)) print *, "tether force", ftot, "drive", drive
    disp = sum(x - x0, dim=2) / nv
    ! The tether law itself, node by node, at the final positions.
    call check(lbib_mesh_eval_forces(sim%handle, id, fn, 3 * nv) == LBIB_OK, "eval forces")
    call check(close_to(reshape(fn, [3 * nv]), reshape(-ktether * (x - x0), [3 * nv]), 1d-12), &
               "eval_forces gives -k (x - anchor)")
    call check(close_to(disp, drive / (ktether * nv), 5d-4), "mean displacement = g V / (k nverts)")

    ! Drag against Hasimoto (1959) for a simple cubic array of spheres of radius a:
    ! F = 6 pi mu a U / K(phi), K = 1 - 1.7601 phi^(1/3) + phi - 1.5593 phi^2, U the mean
    ! velocity over the box. Solved for the hydrodynamic radius a_h of the immersed
    ! sphere, which should exceed the nominal radius by less than one spacing.
    st = sim%copy_field(LBIB_FIELD_VELOCITY, u)
    call check(st == LBIB_OK, "copy velocity")
    st = sim%copy_field(LBIB_FIELD_DENSITY, rho)
    call check(st == LBIB_OK, "copy density")
    umean = sum(rho * u(1, :, :, :)) / real(n, c_double)**3
    mu = (1.0d0 - 0.5d0) / 3.0d0
    target = -ftot(1) / (6 * pi * mu * umean)
    lo = 1.0d0
    hi = 6.0d0
    do i = 1, 60
      ah = 0.5d0 * (lo + hi)
      phi = 4.0d0 / 3.0d0 * pi * ah**3 / real(n, c_double)**3
      if (ah / (1 - 1.7601d0 * phi**(1.0d0 / 3) + phi - 1.5593d0 * phi**2) > target) then
        hi = ah
      else
        lo = ah
      end if
    end do
    print '(a, f7.4, a, f7.4)', "tethered sphere: hydrodynamic radius ", ah, " for nominal radius ", radius
    call check(ah > radius .and. ah < radius + 1.0d0, "Hasimoto drag: hydrodynamic radius within one spacing")
    call sim%destroy()
  end subroutine tethered_sphere

  ! --------------------------------------------------------------------------------
  subroutine checkpoint_and_vtk()
    integer, parameter :: n = 8
    type(lbib_simulation) :: a, b, c
    real(c_double) :: ua(3, n, n, n), ub(3, n, n, n), xa(3, 2), xb(3, 2)
    real(c_double), pointer :: uc(:,:,:,:)
    real(c_double), target :: pts(3, 2)
    integer(c_int32_t) :: id, st
    integer(c_int64_t) :: step
    logical :: there
    type(c_ptr) :: raw

    call check(a%create(n, n, n) == LBIB_OK, "create")
    call check(lbib_sim_set_vec3(a%handle, LBIB_OPT_BODY_FORCE, [1d-5, 0d0, 2d-6]) == LBIB_OK, "body force")
    pts = reshape([2.5d0, 3d0, 4d0, 5d0, 4.2d0, 3.3d0], [3, 2])
    call check(lbib_mesh_add(a%handle, pts, 2_c_int64_t, ntris=0_c_int64_t, out_id=id) == LBIB_OK, "add points")
    call check(lbib_mesh_set_forces(a%handle, id, [1d-4, 0d0, 0d0, 0d0, -1d-4, 0d0], 6_c_int64_t) == LBIB_OK, &
               "forces")
    call check(a%step(5) == LBIB_OK, "step")
    call check(a%save("fortran_scene.ckpt") == LBIB_OK, "save checkpoint")
    call check(a%step(7) == LBIB_OK, "continue")
    call check(b%load("fortran_scene.ckpt") == LBIB_OK, "load checkpoint")
    call check(b%nx == n .and. b%ny == n .and. b%nz == n, "loaded size")
    st = lbib_sim_get_step(b%handle, step)
    call check(st == LBIB_OK .and. step == 5, "loaded step counter")
    call check(b%step(7) == LBIB_OK, "continue the copy")
    call check(a%copy_field(LBIB_FIELD_VELOCITY, ua) == LBIB_OK .and. &
               b%copy_field(LBIB_FIELD_VELOCITY, ub) == LBIB_OK, "velocities")
    call check(all(ua == ub), "a loaded checkpoint continues bit-identically (velocity)")
    call check(lbib_mesh_copy_positions(a%handle, id, xa, 6_c_int64_t) == LBIB_OK .and. &
               lbib_mesh_copy_positions(b%handle, id, xb, 6_c_int64_t) == LBIB_OK, "positions")
    call check(all(xa == xb), "a loaded checkpoint continues bit-identically (mesh ids and nodes)")

    call check(a%write_vtk("fortran_scene_vtk") == LBIB_OK, "write VTK")
    inquire (file="fortran_scene_vtk.vti", exist=there)
    call check(there, "fortran_scene_vtk.vti written")
    inquire (file="fortran_scene_vtk_mesh1.vtp", exist=there)
    call check(there, "fortran_scene_vtk_mesh1.vtp written")

    call refused(a%write_vtk(""), LBIB_EINVAL, "lbib_write_vtk", "")
    call refused(b%load("no/such/dir/x.ckpt"), LBIB_EIO, "lbib_checkpoint_load", "no/such/dir/x.ckpt")
    call check(c_associated(b%handle), "a failed load keeps the simulation it had")
    call write_text("fortran_bad.ckpt", "not a checkpoint")
    raw = c_loc(pts) ! anything non-NULL
    call refused(lbib_checkpoint_load(raw, "fortran_bad.ckpt"), LBIB_EFORMAT, "lbib_checkpoint_load", "")
    call check(.not. c_associated(raw), "raw lbib_checkpoint_load sets out to NULL on failure")
    call refused(a%save("no/such/dir/x.ckpt"), LBIB_EIO, "lbib_checkpoint_save", "")
    ! A handle set through the C interface: the type's methods take the size from the
    ! library, not from the fields that only create/load fill.
    call c%destroy()
    call check(lbib_checkpoint_load(c%handle, "fortran_scene.ckpt") == LBIB_OK, "raw load into c%handle")
    call check(c%view_field(LBIB_FIELD_VELOCITY, uc) == LBIB_OK, "view of a raw-loaded simulation")
    call check(all(shape(uc) == [3, n, n, n]), "its shape")
    call check(c%copy_field(LBIB_FIELD_VELOCITY, ub) == LBIB_OK, "copy from a raw-loaded simulation")
    call c%destroy()
    call a%destroy()
    call b%destroy()
  end subroutine checkpoint_and_vtk

  ! --------------------------------------------------------------------------------
  subroutine refusals()
    type(lbib_simulation) :: sim, none
    real(c_double) :: pts(3, 2), bad(3, 2), val
    real(c_double), pointer :: u(:,:,:,:), rho(:,:,:)
    real(c_double), allocatable :: wrong(:,:,:,:), flat(:,:,:)
    integer(c_int32_t) :: id, id2, st
    integer(c_int64_t) :: step0, gen0, step1, gen1
    real(c_double) :: nan

    nan = ieee_value(1.0d0, ieee_quiet_nan)
    ! A never-created simulation is a NULL handle.
    call refused(none%step(1), LBIB_EINVAL, "lbib_sim_step", "NULL")
    call check(none%generation() == -1, "generation of a NULL simulation")
    call check(none%create(0, 4, 4) == LBIB_EINVAL, "create with nx = 0")
    call check(.not. c_associated(none%handle), "failed create leaves the handle NULL")

    call check(sim%create(8, 8, 8) == LBIB_OK, "create")
    pts = reshape([4d0, 4d0, 4d0, 5d0, 4d0, 4d0], [3, 2])
    call check(lbib_mesh_add(sim%handle, pts, 2_c_int64_t, ntris=0_c_int64_t, out_id=id) == LBIB_OK, "add points")
    st = lbib_mesh_get_real(sim%handle, id, LBIB_MESH_CENTRE_X, val)
    call check(st == LBIB_OK .and. abs(val - 4.5d0) < 1d-12, "centre of a point set: the node mean")
    call check(sim%step(3) == LBIB_OK, "step")
    call check(lbib_sim_get_step(sim%handle, step0) == LBIB_OK, "step")
    gen0 = sim%generation()

    call refused(lbib_sim_set_real(sim%handle, LBIB_OPT_TAU, 0.5d0), LBIB_EINVAL, "lbib_sim_set_real", "tau")
    call refused(lbib_sim_set_real(sim%handle, LBIB_OPT_TAU, nan), LBIB_EINVAL, "lbib_sim_set_real", "tau")
    call refused(lbib_sim_set_real(sim%handle, LBIB_OPT_TEMPERATURE, -1d-5), LBIB_EINVAL, "lbib_sim_set_real", &
                 "TEMPERATURE")
    call refused(lbib_mesh_set_real(sim%handle, id, LBIB_MESH_FRICTION, 0d0), LBIB_EINVAL, "lbib_mesh_set_real", &
                 "FRICTION")
    call refused(lbib_mesh_set_real(sim%handle, id, LBIB_MESH_NODE_MASS, -1d0), LBIB_EINVAL, "lbib_mesh_set_real", &
                 "NODE_MASS")
    call refused(lbib_sim_set_boundary(sim%handle, LBIB_FACE_XMIN, LBIB_BC_WALL), LBIB_ESTATE, &
                 "lbib_sim_set_boundary", "first step")
    call refused(lbib_mesh_copy_positions(sim%handle, 999_c_int32_t, pts, 6_c_int64_t), LBIB_EINVAL, &
                 "lbib_mesh_copy_positions", "999")
    call refused(lbib_mesh_set_forces(sim%handle, id, pts, 5_c_int64_t), LBIB_EINVAL, "lbib_mesh_set_forces", "6")
    bad = 0
    bad(2, 2) = nan
    call refused(lbib_mesh_set_forces(sim%handle, id, bad, 6_c_int64_t), LBIB_EINVAL, "lbib_mesh_set_forces", &
                 "node 1")
    call refused(lbib_mesh_add(sim%handle, bad, 2_c_int64_t, ntris=0_c_int64_t, out_id=id2), LBIB_EINVAL, &
                 "lbib_mesh_add", "vertex 1")
    call refused(lbib_mesh_load(sim%handle, "no/such/file.off", id2), LBIB_EIO, "lbib_mesh_load", "no/such/file.off")
    call write_text("fortran_bad.off", "OFF" // new_line("a") // "6 8 0" // new_line("a") // "1 2" // new_line("a"))
    call refused(lbib_mesh_load(sim%handle, "fortran_bad.off", id2), LBIB_EFORMAT, "lbib_mesh_load", &
                 "fortran_bad.off")
    call refused(lbib_mesh_set_reference(sim%handle, id, pts, 6_c_int64_t), LBIB_EINVAL, "lbib_mesh_set_reference", &
                 "")
    call refused(lbib_mesh_get_real(sim%handle, id, 999_c_int32_t, val), LBIB_EINVAL, "lbib_mesh_get_real", "999")
    ! Refused by the module itself (rank of the pointer vs the field).
    call check(sim%view_field(LBIB_FIELD_DENSITY, u) == LBIB_EINVAL .and. .not. associated(u), &
               "rank-4 view of a scalar field")
    call check(index(lbib_last_error(), "rank-3") > 0, "module message names the rank to use")
    call check(sim%view_field(LBIB_FIELD_VELOCITY, rho) == LBIB_EINVAL, "rank-3 view of a vector field")
    call check(sim%view_field(42_c_int32_t, rho) == LBIB_EINVAL, "view of an unknown field")
    call check(index(lbib_last_error(), "lbib_sim_view_field") > 0, "unknown field: the library's message")
    ! A module refusal, then a failed call through the C interfaces: the later message.
    call check(sim%view_field(LBIB_FIELD_DENSITY, u) == LBIB_EINVAL, "rank-4 view of a scalar field, again")
    call refused(lbib_sim_set_real(sim%handle, LBIB_OPT_TAU, 0.2d0), LBIB_EINVAL, "lbib_sim_set_real", "tau")
    ! copy_field checks the array's shape, not only its size (w(nx,ny,nz,3) has 3*n too).
    allocate(wrong(8, 8, 8, 3), flat(8, 8, 4))
    call check(sim%copy_field(LBIB_FIELD_VELOCITY, wrong) == LBIB_EINVAL, "copy into u(nx,ny,nz,3)")
    call check(index(lbib_last_error(), "u must have shape (3, 8, 8, 8), got (8, 8, 8, 3)") > 0, &
               "the module names the shape: " // lbib_last_error())
    call check(sim%copy_field(LBIB_FIELD_DENSITY, flat) == LBIB_EINVAL, "copy into rho of the wrong shape")
    deallocate(wrong, flat)

    st = lbib_sim_get_step(sim%handle, step1)
    call check(st == LBIB_OK .and. step1 == step0, "refusals took no step")
    gen1 = sim%generation()
    call check(gen1 == gen0, "refusals changed nothing (generation)")
    call sim%destroy()
    call refused(sim%step(1), LBIB_EINVAL, "lbib_sim_step", "NULL")
  end subroutine refusals

  subroutine write_text(path, text)
    character(len=*), intent(in) :: path, text
    integer :: u
    open (newunit=u, file=path, status="replace", action="write", form="formatted", access="stream")
    write (u, '(a)', advance="no") text
    close (u)
  end subroutine write_text

  ! --------------------------------------------------------------------------------
  ! Every entry point not used above (tests/bindings/check_fortran.py checks that this
  ! file names each function of the header).
  subroutine every_entry_point()
    integer, parameter :: n = 8
    type(lbib_simulation) :: sim
    integer(c_int8_t) :: mask(n * n * n)
    real(c_double) :: solid(n, n, n), dens(n * n * n), r
    real(c_double), allocatable :: x(:), f(:)
    integer(c_int32_t) :: sphere, rbc, ell, loaded, pts, ids(8), st
    integer(c_int32_t), allocatable :: tris(:)
    integer(c_int64_t) :: cnt, nv, nt, iv, nx, ny, nz
    real(c_double) :: oct(3, 6), v3(3)
    integer(c_int32_t) :: kind
    character(len=256) :: line
    character(len=:), allocatable :: off
    type(c_ptr) :: raw
    integer :: i

    st = lbib_sim_create(raw, 2_c_int64_t, 3_c_int64_t, 4_c_int64_t)
    call check(st == LBIB_OK .and. c_associated(raw), "raw create")
    call lbib_sim_destroy(raw)
    call lbib_sim_destroy(c_null_ptr)

    call check(sim%create(n, n, n) == LBIB_OK, "create")
    st = lbib_sim_get_size(sim%handle, nx, ny, nz)
    call check(st == LBIB_OK .and. nx == n .and. ny == n .and. nz == n, &
               "get size")
    st = lbib_sim_get_size(sim%handle, nz=nz)
    call check(st == LBIB_OK .and. nz == n, "get size with absent (NULL) nx, ny")
    st = lbib_sim_get_real(sim%handle, LBIB_OPT_TAU, r)
    call check(st == LBIB_OK .and. r == 1.0d0, "default tau")
    st = lbib_sim_get_int(sim%handle, LBIB_OPT_COLLISION, iv)
    call check(st == LBIB_OK .and. iv == LBIB_COLLISION_TRT, &
               "default collision")
    call check(lbib_sim_set_boundary(sim%handle, LBIB_FACE_ZMIN, LBIB_BC_WALL) == LBIB_OK, "wall")
    call check(lbib_sim_set_boundary(sim%handle, LBIB_FACE_ZMAX, LBIB_BC_MOVING_WALL, [0.01d0, 0.0d0, 0.0d0]) &
               == LBIB_OK, "moving wall")
    st = lbib_sim_get_boundary(sim%handle, LBIB_FACE_ZMAX, kind, v3)
    call check(st == LBIB_OK .and. kind == LBIB_BC_MOVING_WALL .and. all(v3 == [0.01d0, 0.0d0, 0.0d0]), &
               "get boundary")
    st = lbib_sim_get_boundary(sim%handle, LBIB_FACE_XMIN, kind)
    call check(st == LBIB_OK .and. kind == LBIB_BC_PERIODIC, "get boundary without velocity")
    call check(lbib_sim_set_vec3(sim%handle, LBIB_OPT_BODY_FORCE, [1d-6, 0d0, 2d-6]) == LBIB_OK, "body force")
    st = lbib_sim_get_vec3(sim%handle, LBIB_OPT_BODY_FORCE, v3)
    call check(st == LBIB_OK .and. all(v3 == [1d-6, 0d0, 2d-6]), "get body force")
    call check(lbib_sim_set_vec3(sim%handle, LBIB_OPT_BODY_FORCE, [0d0, 0d0, 0d0]) == LBIB_OK, "no body force")
    mask = 0
    mask(1:n * n) = 1 ! the plane z = 0
    call check(lbib_sim_set_solid(sim%handle, mask, int(n**3, c_int64_t)) == LBIB_OK, "set solid")
    st = sim%copy_field(LBIB_FIELD_SOLID, solid)
    call check(st == LBIB_OK .and. sum(solid) == n * n, "solid field")
    dens = 1.01d0
    call check(lbib_sim_set_field(sim%handle, LBIB_FIELD_DENSITY, dens, int(n**3, c_int64_t)) == LBIB_OK, &
               "set density")
    st = lbib_sim_copy_field(sim%handle, LBIB_FIELD_DENSITY, dens, int(n**3, c_int64_t))
    call check(st == LBIB_OK .and. &
               abs(dens(n * n * n) - 1.01d0) < 1d-12 .and. dens(1) == 0, "density reads back (0 in solids)")

    call check(lbib_mesh_add_sphere(sim%handle, [4d0, 4d0, 4.5d0], 1.5d0, 1_c_int32_t, sphere) == LBIB_OK, "sphere")
    call check(lbib_mesh_add_rbc(sim%handle, [4d0, 4d0, 4.5d0], 2.5d0, 1_c_int32_t, rbc) == LBIB_OK, "rbc")
    call check(lbib_mesh_add_ellipsoid(sim%handle, [4d0, 4d0, 4.5d0], [2d0, 1.5d0, 1d0], 1_c_int32_t, ell) &
               == LBIB_OK, "ellipsoid")
    ! An octahedron as an OFF file, counter-clockwise seen from outside.
    oct = reshape([1d0, 0d0, 0d0, -1d0, 0d0, 0d0, 0d0, 1d0, 0d0, 0d0, -1d0, 0d0, 0d0, 0d0, 1d0, 0d0, 0d0, -1d0], [3, 6])
    off = "OFF" // new_line("a") // "6 8 0" // new_line("a")
    do i = 1, 6
      write (line, '(3(f8.3,1x))') 4.0d0 + 2 * oct(1, i), 4.0d0 + 2 * oct(2, i), 4.5d0 + 2 * oct(3, i)
      off = off // trim(line) // new_line("a")
    end do
    off = off // "3 0 2 4" // new_line("a") // "3 1 4 2" // new_line("a") // "3 0 4 3" // new_line("a") // &
          "3 1 3 4" // new_line("a") // "3 0 5 2" // new_line("a") // "3 1 2 5" // new_line("a") // &
          "3 0 3 5" // new_line("a") // "3 1 5 3" // new_line("a")
    call write_text("fortran_octahedron.off", off)
    call check(lbib_mesh_load(sim%handle, "fortran_octahedron.off", loaded) == LBIB_OK, "load OFF")
    st = lbib_mesh_get_size(sim%handle, loaded, nv, nt)
    call check(st == LBIB_OK .and. nv == 6 .and. nt == 8, "loaded size")
    allocate(tris(3 * nt))
    st = lbib_mesh_copy_triangles(sim%handle, loaded, tris, 3 * nt)
    call check(st == LBIB_OK .and. &
               all(tris >= 0 .and. tris < 6), "triangles, 0-based")
    call check(lbib_mesh_add(sim%handle, reshape(oct, [18]) + 4.0d0, 6_c_int64_t, tris, 8_c_int64_t, pts) == LBIB_OK, &
               "add with triangles")

    st = lbib_mesh_count(sim%handle, cnt)
    call check(st == LBIB_OK .and. cnt == 5, "mesh count")
    st = lbib_mesh_get_ids(sim%handle, ids, cnt)
    call check(st == LBIB_OK .and. ids(1) == sphere .and. ids(5) == pts, "ids")
    call check(lbib_mesh_remove(sim%handle, rbc) == LBIB_OK, "remove")
    st = lbib_mesh_count(sim%handle, cnt)
    call check(st == LBIB_OK .and. cnt == 4, "count after remove")

    st = lbib_mesh_get_size(sim%handle, sphere, nverts=nv)
    call check(st == LBIB_OK .and. nv == 42, "sphere k=1: 42 nodes")
    allocate(x(3 * nv), f(3 * nv))
    call check(lbib_mesh_copy_positions(sim%handle, sphere, x, 3 * nv) == LBIB_OK, "positions")
    call check(lbib_mesh_set_reference(sim%handle, sphere, x, 3 * nv) == LBIB_OK, "set reference")
    x = x + 0.1d0
    call check(lbib_mesh_set_positions(sim%handle, sphere, x, 3 * nv) == LBIB_OK, "set positions")
    call check(lbib_mesh_set_anchors(sim%handle, sphere, x, 3 * nv) == LBIB_OK, "set anchors")
    st = lbib_mesh_copy_positions(sim%handle, sphere, f, 3 * nv)
    call check(st == LBIB_OK .and. all(abs(f - x) < 1d-15), "positions moved by 0.1")
    f = 1d-6
    call check(lbib_mesh_set_forces(sim%handle, sphere, f, 3 * nv) == LBIB_OK, "set forces")
    call check(lbib_sim_step(sim%handle, 2_c_int64_t) == LBIB_OK, "step")
    st = lbib_mesh_copy_forces(sim%handle, sphere, f, 3 * nv)
    call check(st == LBIB_OK .and. all(abs(f - 1d-6) < 1d-15), &
               "node forces = host forces under MODEL_NONE")
    call check(lbib_mesh_copy_velocities(sim%handle, sphere, f, 3 * nv) == LBIB_OK, "velocities")
    call refused(lbib_mesh_set_velocities(sim%handle, sphere, f, 3 * nv), LBIB_EINVAL, &
                 "lbib_mesh_set_velocities", "no mass")
    call check(lbib_mesh_set_real(sim%handle, sphere, LBIB_MESH_NODE_MASS, 0.5d0) == LBIB_OK, "node mass")
    f = 1d-3
    call check(lbib_mesh_set_velocities(sim%handle, sphere, f, 3 * nv) == LBIB_OK, "set velocities")
    st = lbib_mesh_copy_velocities(sim%handle, sphere, x, 3 * nv)
    call check(st == LBIB_OK .and. all(x == 1d-3), "velocities as set")
    st = lbib_mesh_eval_forces(sim%handle, sphere, f, 3 * nv)
    call check(st == LBIB_OK .and. all(f == 0), &
               "no model forces under MODEL_NONE")
    st = lbib_sim_get_generation(sim%handle, cnt)
    call check(st == LBIB_OK .and. sim%view_valid(cnt), "generation")
    call sim%destroy()
  end subroutine every_entry_point

end program fortran_scene
