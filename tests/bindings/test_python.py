"""Tests of the Python bindings (bindings/python/lbib) against a real liblbib.

Run by ctest as  LBIB_LIBRARY=<liblbib.so> /usr/bin/python3 -m pytest -q tests/bindings/test_python.py
with bindings/python on PYTHONPATH.
"""
import ctypes
import math
import os
import subprocess
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "bindings", "python"))
sys.path.insert(0, os.path.join(ROOT, "tools", "bindings"))

import lbib  # noqa: E402
import lbib_header  # noqa: E402
from lbib import _capi  # noqa: E402


def ring(n, centre, radius, z):
    t = 2 * np.pi * np.arange(n) / n
    return np.stack([centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t), np.full(n, z)], axis=1)


# ---------------------------------------------------------------------------------
# Physics: the same scenes as tests/bindings/fortran_scene.f90
# ---------------------------------------------------------------------------------
def test_momentum_balance_of_host_forces_on_marker_points():
    """Guo forcing adds the spread force to the momentum each step and the velocity
    carries half the last force: sum(rho u) - sum(F)/2 = steps * sum(node forces)."""
    n, nsteps = 16, 200
    f = np.array([2e-4, 1e-4, -5e-5])
    with lbib.Sim((n, n, n), tau=0.8, stencil="phi4") as sim:
        x0 = ring(12, (8.0, 8.0), 4.0, 0.3)  # phi4 stencils wrap through the periodic z faces
        mesh = sim.add_mesh(x0)
        assert mesh.size == (12, 0)
        forces = np.tile(f, (12, 1))
        for _ in range(nsteps):
            mesh.set_forces(forces)
            sim.step()
        assert sim.step_count == nsteps
        u, rho, frc = sim.view("velocity"), sim.view("density"), sim.view("force")
        assert u.shape == (n, n, n, 3) and rho.shape == (n, n, n)
        p = (rho.array[..., None] * u.array).sum(axis=(0, 1, 2))
        fsum = frc.array.sum(axis=(0, 1, 2))
        total = 12 * f
        np.testing.assert_allclose(fsum, total, rtol=1e-12)
        np.testing.assert_allclose(p - fsum / 2, nsteps * total, rtol=1e-9)
        disp = (mesh.positions - x0).mean(axis=0)
        vel = mesh.velocities.mean(axis=0)
        assert disp @ f > 0.99 * np.linalg.norm(disp) * np.linalg.norm(f)
        assert vel @ f > 0.99 * np.linalg.norm(vel) * np.linalg.norm(f)
        # The copies agree with the views.
        np.testing.assert_array_equal(sim.copy("velocity"), u.array)


def test_viscous_coupling_keys_by_name_and_momentum():
    """Friction and node mass by name; fluid + node momentum, less the reaction the
    nodes still owe the fluid, m (v(t) - v(t-1)), grows by the host forces exactly."""
    n, nsteps, m = 12, 40, 0.5
    f = np.array([[2e-4, 1e-4, -5e-5], [-1e-4, 5e-5, 1e-4]])
    with lbib.Sim((n, n, n), tau=0.8) as sim:
        mesh = sim.add_mesh([[3.2, 4.5, 6.1], [8.7, 7.3, 2.9]])
        assert mesh.get("friction") == math.inf and mesh.get("node_mass") == 0.0
        mesh.set("friction", 1.5)
        mesh.set("node_mass", m)
        assert (mesh.get("friction"), mesh.get("node_mass")) == (1.5, m)
        mesh.set_forces(f)
        vprev = np.zeros((2, 3))
        for _ in range(nsteps):
            vprev = mesh.velocities
            sim.step()
        v = mesh.velocities
        rho, u, frc = sim.copy("density"), sim.copy("velocity"), sim.copy("force")
        p = (rho[..., None] * u).sum(axis=(0, 1, 2)) - frc.sum(axis=(0, 1, 2)) / 2
        balance = p + m * v.sum(axis=0) - m * (v - vprev).sum(axis=0)
        np.testing.assert_allclose(balance, nsteps * f.sum(axis=0), rtol=1e-9)
        assert np.abs(m * (v - vprev)).max() > 1e-3 * np.abs(f).max()  # the reaction term matters


def test_body_force_and_boundaries_read_back():
    """get_option("body_force") and boundary(face): what was set; a wall on one face
    walls the other face of the axis; a shape beyond int64 is refused before C sees it."""
    with lbib.Sim((6, 6, 6), body_force=(1e-6, 0, -2e-6)) as sim:
        np.testing.assert_array_equal(sim.get_option("body_force"), [1e-6, 0, -2e-6])
        sim.set_boundary("zmax", "moving_wall", (0.01, 0, 0))
        kind, v = sim.boundary("zmax")
        assert kind == lbib.LBIB_BC_MOVING_WALL and list(v) == [0.01, 0, 0]
        assert sim.boundary("zmin")[0] == lbib.LBIB_BC_WALL
        assert sim.boundary("xmin")[0] == lbib.LBIB_BC_PERIODIC
    with pytest.raises(lbib.InvalidArgumentError):
        lbib.Sim((2**64 + 8, 8, 8))


def test_launched_particle_first_step():
    """velocities = ... sets a massive node's v(t); in the first step the fluid is at
    rest, so the implicit drag gives v(1) = m v0 / (m + friction)."""
    v0 = np.array([[0.01, -0.004, 0.002]])
    with lbib.Sim((8, 8, 8)) as sim:
        mesh = sim.add_mesh([[3.3, 4.6, 2.8]])
        mesh.set("friction", 0.5)
        mesh.set("node_mass", 0.5)
        mesh.velocities = v0
        np.testing.assert_array_equal(mesh.velocities, v0)
        sim.step()
        np.testing.assert_allclose(mesh.velocities, 0.5 * v0, rtol=1e-15)


def test_temperature_by_name_and_mrt_refused():
    """kT and seed by name; a fluctuating fluid moves; MRT with noise is NotSupportedError."""
    with lbib.Sim((8, 8, 8), temperature=1e-5, seed=5) as sim:
        assert sim.get_option("temperature") == 1e-5 and sim.get_option("seed") == 5
        sim.step(20)
        assert np.abs(sim.copy("velocity")).max() > 1e-4
        gen = sim.generation
        with pytest.raises(lbib.NotSupportedError) as e:
            sim.set_option("collision", "mrt")
        assert "MRT" in str(e.value) and sim.generation == gen
        assert sim.get_option("collision") == lbib.LBIB_COLLISION_TRT


def test_units_convert_as_the_cli_does():
    """lbib.Units: the factors of `lbib run`'s report (docs/scenes.md), tau from a
    viscosity and back, round trips, refusals."""
    u = lbib.Units(dx=1e-6, dt=1e-7, rho=1000.0)
    assert math.isclose(u.tau(1e-6), 0.8, rel_tol=1e-12)  # water at 1 um, 0.1 us
    assert math.isclose(u.viscosity(0.8), 1e-6, rel_tol=1e-12)
    for kind, lat, si in [("energy", 1e-6, 1e-19), ("friction", 2.0, 2e-8), ("mass", 0.1, 1e-16),
                          ("kT", 1e-6, 1e-19), ("ks", 5e-3, 5e-3 * 1e3 * 1e-18 / 1e-14),
                          ("kb", 1e-3, 1e-3 * 1e3 * 1e-30 / 1e-14), ("kv", 1.0, 1e3 * 1e-12 / 1e-14),
                          ("velocity", 1e-4, 1e-3), ("force_density", 1e-6, 1e-6 * 1e3 * 1e-6 / 1e-14),
                          ("force", 1e-4, 1e-4 * 1e3 * 1e-24 / 1e-14), ("density", 1.0, 1000.0),
                          ("shear_rate", 1e-3, 1e4), ("length", 16, 1.6e-5), ("time", 20, 2e-6)]:
        assert math.isclose(u.to_si(kind, lat), si, rel_tol=1e-12), kind
        assert math.isclose(u.to_lattice(kind, si), lat, rel_tol=1e-12), kind
    for bad in [dict(dx=0, dt=1), dict(dx=1, dt=-1), dict(dx=1, dt=1, rho=math.nan), dict(dx=math.inf, dt=1)]:
        with pytest.raises(ValueError):
            lbib.Units(**bad)
    with pytest.raises(ValueError):
        u.factor("colour")
    with pytest.raises(ValueError):
        u.viscosity(0.5)


def test_tethered_sphere_holds_the_body_force():
    """Steady state: the tethers hold the sphere against the whole drive, sum(F) = -g V;
    Hasimoto's drag of a cubic array gives a hydrodynamic radius within one spacing."""
    n, g, a, k = 16, 2e-6, 3.0, 0.5
    with lbib.Sim((n, n, n), tau=1.0, body_force=(g, 0, 0)) as sim:
        s = sim.add_sphere((8, 8, 8), a, subdivisions=2)
        assert s.size == (162, 320)
        s.model = "tether"
        s.set("k_tether", k)
        assert s.model == lbib.LBIB_MODEL_TETHER and s.get("k_tether") == k
        anchors = s.positions
        sim.step(2000)
        ftot = s.forces.sum(axis=0)
        drive = np.array([g * n**3, 0, 0])
        np.testing.assert_allclose(ftot, -drive, rtol=5e-4, atol=1e-12)
        x = s.positions
        np.testing.assert_allclose(s.eval_forces(), -k * (x - anchors), rtol=1e-12, atol=1e-18)
        umean = (sim.copy("density") * sim.copy("velocity")[..., 0]).mean()
        target = -ftot[0] / (6 * np.pi * (1.0 - 0.5) / 3 * umean)

        def a_over_k(r):
            phi = 4 / 3 * np.pi * r**3 / n**3
            return r / (1 - 1.7601 * phi ** (1 / 3) + phi - 1.5593 * phi**2)

        lo, hi = 1.0, 6.0
        for _ in range(60):
            mid = (lo + hi) / 2
            lo, hi = (lo, mid) if a_over_k(mid) > target else (mid, hi)
        assert a < lo < a + 1


def test_checkpoint_continues_bit_identically_and_vtk(tmp_path):
    with lbib.Sim((8, 8, 8), body_force=(1e-5, 0, 2e-6)) as a:
        m = a.add_mesh([[2.5, 3, 4], [5, 4.2, 3.3]])
        m.set_forces([[1e-4, 0, 0], [0, -1e-4, 0]])
        a.step(5)
        a.save(tmp_path / "a.ckpt")
        a.step(7)
        with lbib.Sim.load(tmp_path / "a.ckpt") as b:
            assert b.shape == (8, 8, 8) and b.step_count == 5
            b.step(7)
            np.testing.assert_array_equal(a.copy("velocity"), b.copy("velocity"))
            np.testing.assert_array_equal(m.positions, b.mesh(m.id).positions)
        a.write_vtk(tmp_path / "out")
        assert (tmp_path / "out.vti").read_bytes().lstrip().startswith(b"<")
        assert (tmp_path / f"out_mesh{m.id}.vtp").exists()


# ---------------------------------------------------------------------------------
# Views
# ---------------------------------------------------------------------------------
def test_views_are_zero_copy_read_only_and_expire():
    with lbib.Sim((4, 5, 6)) as sim:
        sim.set_option("body_force", (1e-5, 0, 0))
        v = sim.view("velocity")
        assert v.valid and v.shape == (6, 5, 4, 3)
        # Zero copy: the array is the library's buffer.
        ptr = ctypes.POINTER(ctypes.c_double)()
        n = ctypes.c_int64()
        lbib.capi.lbib_sim_view_field(sim._ptr, lbib.LBIB_FIELD_VELOCITY, ctypes.byref(ptr), ctypes.byref(n), None)
        assert v.array.ctypes.data == ctypes.cast(ptr, ctypes.c_void_p).value and n.value == 6 * 5 * 4 * 3
        with pytest.raises(ValueError):
            v.array[0, 0, 0, 0] = 1.0  # read-only
        sim.step()
        assert not v.valid
        for read in (lambda: v.array, lambda: np.asarray(v), lambda: v[0], lambda: v.copy()):
            with pytest.raises(lbib.StaleViewError) as e:
                read()
            assert e.value.status == lbib.LBIB_ESTATE and "expired" in str(e.value)
        assert isinstance(e.value, lbib.StateError)
        # A fresh view sees the new state, as the copy does.
        w = sim.view("velocity")
        np.testing.assert_array_equal(np.asarray(w), sim.copy("velocity"))
        assert w.array[..., 0].min() > 0
        # Setters and mesh changes expire views too; failed calls do not.
        d = sim.view("density")
        with pytest.raises(lbib.InvalidArgumentError):
            sim.set_option("tau", 0.2)
        assert d.valid
        sim.set_option("tau", 0.9)
        assert not d.valid
        d = sim.view("density")
        mesh = sim.add_mesh([[1.0, 1.0, 1.0]])
        assert not d.valid
        d = sim.view("density")
        mesh.remove()
        assert not d.valid


def test_view_keeps_memory_alive_after_close():
    sim = lbib.Sim((4, 4, 4), body_force=(1e-4, 0, 0))
    sim.step(3)
    v = sim.view("velocity")
    kept = v.array
    expected = sim.copy("velocity")
    sim.close()
    assert not v.valid
    with pytest.raises(lbib.StaleViewError):
        v.array
    # The array taken before close still reads the (last) state, not freed memory.
    np.testing.assert_array_equal(kept, expected)
    del kept, v


def test_view_keeps_its_sim():
    def make():
        sim = lbib.Sim((3, 3, 3))
        return sim.view("density")

    v = make()  # the Sim is unreachable except through the view
    assert v.valid
    np.testing.assert_array_equal(v.array, np.ones((3, 3, 3)))


# ---------------------------------------------------------------------------------
# Life cycle
# ---------------------------------------------------------------------------------
def test_context_manager_and_idempotent_close():
    with lbib.Sim((2, 2, 2)) as sim:
        assert not sim.closed
    assert sim.closed
    sim.close()
    sim.close()
    with pytest.raises(lbib.InvalidArgumentError) as e:
        sim.step()
    assert "sim is NULL" in str(e.value) and e.value.function == "lbib_sim_step"
    with pytest.raises(RuntimeError):
        with lbib.Sim((2, 2, 2)) as s2:
            raise RuntimeError("boom")
    assert s2.closed
    assert "closed" in repr(s2)


def test_shapes_and_layout():
    """u[z, y, x] is the velocity of node (x, y, z): set a field that encodes x, y, z."""
    nx, ny, nz = 3, 4, 5
    with lbib.Sim((nx, ny, nz)) as sim:
        z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
        u = np.stack([x, y, z], axis=-1) * 1e-3
        sim.set_field("velocity", u)
        got = sim.copy("velocity")
        assert got.shape == (nz, ny, nx, 3)
        np.testing.assert_allclose(got, u, atol=1e-15)
        flat = np.empty(3 * nx * ny * nz)
        lbib.check(lbib.capi.lbib_sim_copy_field(sim._ptr, lbib.LBIB_FIELD_VELOCITY,
                                                 flat.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), flat.size))
        c = 2 + nx * (1 + ny * 3)  # x=2, y=1, z=3
        np.testing.assert_allclose(flat[3 * c:3 * c + 3], [2e-3, 1e-3, 3e-3], atol=1e-15)
        mask = np.zeros((nz, ny, nx), dtype=bool)
        mask[0] = True
        sim.set_solid(mask)
        np.testing.assert_array_equal(sim.copy("solid"), mask.astype(float))
        assert sim.copy("density")[0].max() == 0.0


def test_meshes_and_keys(tmp_path):
    with lbib.Sim((12, 12, 12), collision="bgk", stencil="phi3") as sim:
        assert sim.get_option("collision") == lbib.LBIB_COLLISION_BGK
        assert sim.get_option("stencil") == lbib.LBIB_STENCIL_PHI3
        assert sim.get_option("tau") == 1.0
        s = sim.add_sphere((6, 6, 6), 2.0, 1)
        assert 0.8 < s.get("volume") / (4 / 3 * np.pi * 8) < 1.0  # an inscribed polyhedron of 42 nodes
        assert s.get("centre_z") == pytest.approx(6.0, abs=1e-12)
        r = sim.add_rbc((6, 6, 6), 3.0, 1)
        e = sim.add_ellipsoid((6, 6, 6), (3, 2, 1.5), 1)
        off = tmp_path / "oct.off"
        v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]) * 2.0 + 6
        tris = [[0, 2, 4], [1, 4, 2], [0, 4, 3], [1, 3, 4], [0, 5, 2], [1, 2, 5], [0, 3, 5], [1, 5, 3]]
        off.write_text("OFF\n6 8 0\n" + "".join(f"{a} {b} {c}\n" for a, b, c in v) +
                       "".join(f"3 {a} {b} {c}\n" for a, b, c in tris))
        o = sim.load_mesh(off)
        t = sim.add_mesh(v, tris)
        assert [m.id for m in sim.meshes] == [s.id, r.id, e.id, o.id, t.id]
        assert o.size == (6, 8) and o.triangles.shape == (8, 3)
        np.testing.assert_array_equal(np.sort(t.triangles, axis=None), np.sort(np.array(tris), axis=None))
        r.remove()
        assert r not in sim.meshes and len(sim.meshes) == 4
        with pytest.raises(lbib.InvalidArgumentError, match=f"no mesh with id {r.id}"):
            r.positions
        x = s.positions + 0.25
        s.set_reference(s.positions)
        s.positions = x
        s.set_anchors(x)
        np.testing.assert_array_equal(s.positions, x)
        s.set_forces(np.full((s.nverts, 3), 1e-6))
        sim.step(2)
        np.testing.assert_allclose(s.forces, 1e-6, rtol=1e-12)
        np.testing.assert_array_equal(s.eval_forces(), 0)
        pts = sim.add_mesh([[3.0, 4.0, 5.0], [5.0, 4.0, 5.0]])
        assert pts.get("centre_x") == pytest.approx(4.0, abs=1e-12)
        assert sim.mesh(pts.id) == pts


def test_cells_of_one_shape_share_their_reference():
    # The generators' cells of one size share one copy of the reference data; a mesh
    # whose reference coordinates are bitwise another's joins it (lbib_mesh_set_reference).
    with lbib.Sim((16, 16, 16)) as sim:
        a = sim.add_rbc((5, 5, 8), 3.0, 1)
        b = sim.add_rbc((11, 11, 8), 3.0, 1)
        c = sim.add_rbc((8, 8, 8), 2.5, 1)
        assert [m.get("reference_sharers") for m in (a, b, c)] == [2, 2, 1]
        b.set_reference(a.positions)  # b's own reference now: around a's centre
        assert [m.get("reference_sharers") for m in (a, b)] == [1, 1]
        d = sim.add_mesh(a.positions, a.triangles)  # reference = these positions = b's
        assert [m.get("reference_sharers") for m in (b, d)] == [2, 2]
        assert sim.add_mesh([[3.0, 4.0, 5.0]]).get("reference_sharers") == 0


def test_slab_balance_option_changes_no_result():
    # LBIB_OPT_SLAB_BALANCE (planes per thread by measured cost, or the even split)
    # changes how the threads share a step with meshes, never a bit of the result.
    def run(balance):
        with lbib.Sim((24, 24, 32)) as sim:
            sim.set_option("num_threads", 2)
            sim.set_option("slab_balance", balance)
            assert sim.get_option("slab_balance") == balance
            sim.set_option("body_force", (2e-5, 0, 0))
            for k, z in enumerate((4.0, 12.5, 21.0, 29.5)):
                m = sim.add_rbc((6 + 4 * k, 12, z), 4.0, 2)
                m.set("model", "skalak")
                m.set("ks", 2e-3)
            sim.step(12)
            return sim.copy("velocity")
    assert np.array_equal(run(1), run(0))


# ---------------------------------------------------------------------------------
# Errors: every refusal raises its subclass with the library's message, changes nothing
# ---------------------------------------------------------------------------------
@pytest.fixture
def stepped():
    with lbib.Sim((8, 8, 8)) as sim:
        mesh = sim.add_mesh([[4.0, 4.0, 4.0], [5.0, 4.0, 4.0]])
        sim.step(3)
        yield sim, mesh


REFUSALS = [
    # (what, call(sim, mesh), exception, words the message must contain)
    ("tau = 1/2", lambda s, m: s.set_option("tau", 0.5), lbib.InvalidArgumentError, ["lbib_sim_set_real", "tau"]),
    ("tau < 1/2", lambda s, m: s.set_option("tau", 0.25), lbib.InvalidArgumentError, ["tau", "0.25"]),
    ("tau NaN", lambda s, m: s.set_option("tau", math.nan), lbib.InvalidArgumentError, ["tau"]),
    ("magic < 0", lambda s, m: s.set_option("trt_magic", -1), lbib.InvalidArgumentError, ["lbib_sim_set_real"]),
    ("body force inf", lambda s, m: s.set_option("body_force", (math.inf, 0, 0)), lbib.InvalidArgumentError,
     ["finite"]),
    ("unknown option key", lambda s, m: s.set_option(999, 1), lbib.InvalidArgumentError, ["999"]),
    ("unknown option name", lambda s, m: s.set_option("viscosity", 1), lbib.InvalidArgumentError, ["viscosity"]),
    ("collision 7", lambda s, m: s.set_option("collision", 7), lbib.InvalidArgumentError, ["LBIB_OPT_COLLISION"]),
    ("lattice change after a step", lambda s, m: s.set_option("precision", "float"), lbib.StateError,
     ["first step"]),
    ("wall after a step", lambda s, m: s.set_boundary("xmin", "wall"), lbib.StateError, ["first step"]),
    ("moving wall without velocity", lambda s, m: s.set_boundary("ymax", "moving_wall"), lbib.InvalidArgumentError,
     ["velocity"]),
    ("solid after a step", lambda s, m: s.set_solid(np.zeros((8, 8, 8))), lbib.StateError, ["first step"]),
    ("negative steps", lambda s, m: s.step(-1), lbib.InvalidArgumentError, ["lbib_sim_step"]),
    ("field of the wrong size", lambda s, m: s.set_field("velocity", np.zeros((8, 8, 8, 2))),
     lbib.InvalidArgumentError, ["lbib_sim_set_field"]),
    ("unknown field", lambda s, m: s.copy(42), lbib.InvalidArgumentError, ["field"]),
    ("NaN velocity field", lambda s, m: s.set_field("velocity", np.full((8, 8, 8, 3), math.nan)),
     lbib.InvalidArgumentError, ["lbib_sim_set_field"]),
    ("unknown mesh id", lambda s, m: s.mesh(999), lbib.InvalidArgumentError, ["no mesh with id 999"]),
    ("forces of the wrong length", lambda s, m: m.set_forces(np.zeros((3, 3))), lbib.InvalidArgumentError,
     ["lbib_mesh_set_forces", "6", "9"]),
    ("NaN force", lambda s, m: m.set_forces([[0, 0, 0], [0, math.nan, 0]]), lbib.InvalidArgumentError,
     ["node 1"]),
    ("positions of the wrong length", lambda s, m: setattr(m, "positions", np.zeros(3)), lbib.InvalidArgumentError,
     ["lbib_mesh_set_positions"]),
    ("NaN vertex", lambda s, m: s.add_mesh([[1, 1, 1], [math.nan, 1, 1]]), lbib.InvalidArgumentError,
     ["vertex 1"]),
    ("triangle out of range", lambda s, m: s.add_mesh([[1, 1, 1], [2, 1, 1], [1, 2, 1]], [[0, 1, 7]]),
     lbib.InvalidArgumentError, ["triangle 0", "7"]),
    ("xyz not in rows of 3", lambda s, m: s.add_mesh([1.0, 2.0]), lbib.InvalidArgumentError, ["3 values"]),
    ("negative modulus", lambda s, m: m.set("k_tether", -1), lbib.InvalidArgumentError, ["K_TETHER"]),
    ("zero friction", lambda s, m: m.set("friction", 0.0), lbib.InvalidArgumentError, ["FRICTION"]),
    ("negative temperature", lambda s, m: s.set_option("temperature", -1e-5), lbib.InvalidArgumentError,
     ["TEMPERATURE"]),
    ("infinite node mass", lambda s, m: m.set("node_mass", math.inf), lbib.InvalidArgumentError, ["NODE_MASS"]),
    ("nsteps beyond int64", lambda s, m: s.step(2**64 + 3), lbib.InvalidArgumentError, ["nsteps", "64-bit"]),
    ("nsteps a float", lambda s, m: s.step(2.5), lbib.InvalidArgumentError, ["nsteps", "integer"]),
    ("mesh id beyond int32", lambda s, m: s.mesh(2**32 + 1), lbib.InvalidArgumentError, ["mesh id", "32-bit"]),
    ("seed beyond int64", lambda s, m: s.set_option("seed", 2**63), lbib.InvalidArgumentError, ["seed", "64-bit"]),
    ("subdivisions beyond int32", lambda s, m: s.add_sphere((4, 4, 4), 2.0, 2**32 + 1), lbib.InvalidArgumentError,
     ["subdivisions"]),
    ("triangle index beyond int32", lambda s, m: s.add_mesh([[1, 1, 1], [2, 1, 1], [1, 2, 1]], [[0, 1, 2 + 2**32]]),
     lbib.InvalidArgumentError, ["32-bit"]),
    ("float triangle index", lambda s, m: s.add_mesh([[1, 1, 1], [2, 1, 1], [1, 2, 1]], [[0, 1, 0.7]]),
     lbib.InvalidArgumentError, ["integers"]),
    ("velocity for a wall", lambda s, m: s.set_boundary("ymin", "wall", (0.01, 0, 0)), lbib.InvalidArgumentError,
     ["MOVING_WALL"]),
    ("velocities of massless nodes", lambda s, m: setattr(m, "velocities", np.zeros((2, 3))),
     lbib.InvalidArgumentError, ["lbib_mesh_set_velocities", "no mass"]),
    ("elastic model on points", lambda s, m: setattr(m, "model", "skalak"), lbib.InvalidArgumentError,
     ["marker points"]),
    ("unknown mesh key", lambda s, m: m.get(999), lbib.InvalidArgumentError, ["999"]),
    ("sphere radius 0", lambda s, m: s.add_sphere((4, 4, 4), 0.0, 1), lbib.InvalidArgumentError,
     ["lbib_mesh_add_sphere"]),
    ("reference of marker points", lambda s, m: m.set_reference(m.positions), lbib.InvalidArgumentError,
     ["lbib_mesh_set_reference"]),
    ("centre of 2 values", lambda s, m: s.add_sphere((4, 4), 1.0, 1), lbib.InvalidArgumentError, ["centre"]),
    ("missing mesh file", lambda s, m: s.load_mesh("no/such/file.off"), lbib.FileIOError, ["no/such/file.off"]),
    ("missing checkpoint", lambda s, m: lbib.Sim.load("no/such/file.ckpt"), lbib.FileIOError,
     ["lbib_checkpoint_load"]),
    ("unwritable checkpoint", lambda s, m: s.save("no/such/dir/x.ckpt"), lbib.FileIOError,
     ["lbib_checkpoint_save"]),
    ("empty VTK prefix", lambda s, m: s.write_vtk(""), lbib.InvalidArgumentError, ["lbib_write_vtk"]),
    ("NUL in a path", lambda s, m: s.write_vtk("a\0b"), lbib.InvalidArgumentError, ["NUL"]),
]


@pytest.mark.parametrize("what,call,exc,words", REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusals(stepped, what, call, exc, words):
    sim, mesh = stepped
    gen, step, pos = sim.generation, sim.step_count, mesh.positions
    with pytest.raises(exc) as e:
        call(sim, mesh)
    assert isinstance(e.value, lbib.LbibError)
    assert e.value.status == exc.status
    for w in words:
        assert w in str(e.value), f"message {str(e.value)!r} lacks {w!r}"
    assert (sim.generation, sim.step_count) == (gen, step), "a refused call changed the simulation"
    np.testing.assert_array_equal(mesh.positions, pos)


def test_malformed_files(tmp_path, stepped):
    sim, _ = stepped
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n6 8 0\n1 2\n")
    with pytest.raises(lbib.FileFormatError, match="bad.off") as e:
        sim.load_mesh(bad)
    assert e.value.status == lbib.LBIB_EFORMAT and isinstance(e.value, ValueError)
    ck = tmp_path / "bad.ckpt"
    ck.write_bytes(b"not a checkpoint at all")
    with pytest.raises(lbib.FileFormatError):
        lbib.Sim.load(ck)


def test_create_refusals():
    with pytest.raises(lbib.InvalidArgumentError, match="lbib_sim_create"):
        lbib.Sim((0, 4, 4))
    with pytest.raises(lbib.InvalidArgumentError):
        lbib.Sim((4, -3, 4))
    with pytest.raises(lbib.OutOfMemoryError) as e:
        lbib.Sim((1 << 40, 1 << 40, 4))
    assert isinstance(e.value, MemoryError) and "too large" in str(e.value)
    with pytest.raises(lbib.InvalidArgumentError, match="tau"):
        lbib.Sim((2, 2, 2), tau=0.5)  # a failing option in the constructor: nothing leaks


def test_unstable_step_is_not_taken():
    with lbib.Sim((8, 8, 8)) as sim:
        m = sim.add_mesh([[4.0, 4.0, 4.0]])
        m.set_forces([[1e3, 0, 0]])
        with pytest.raises(lbib.UnstableError, match="step") as e:
            sim.step(5)
        assert e.value.status == lbib.LBIB_EUNSTABLE
        # The failing step was not taken: the state is a completed (or rolled-back) one.
        assert 0 <= sim.step_count < 5
        assert np.isfinite(sim.copy("density")).all() and np.isfinite(m.positions).all()


def test_null_handles_through_the_low_layer():
    c = lbib.capi
    out = ctypes.c_int64()
    assert c.lbib_sim_get_step(None, ctypes.byref(out)) == lbib.LBIB_EINVAL
    assert "sim is NULL" in lbib.last_error()
    assert c.lbib_sim_create(None, 2, 2, 2) == lbib.LBIB_EINVAL
    assert "out is NULL" in lbib.last_error()
    c.lbib_sim_destroy(None)  # a no-op
    with lbib.Sim((2, 2, 2)) as sim:
        assert c.lbib_mesh_count(sim._ptr, None) == lbib.LBIB_EINVAL
        assert c.lbib_sim_set_vec3(sim._ptr, lbib.LBIB_OPT_BODY_FORCE, None) == lbib.LBIB_EINVAL
        assert c.lbib_mesh_load(sim._ptr, None, ctypes.byref(ctypes.c_int32())) == lbib.LBIB_EINVAL
        assert "path is NULL" in lbib.last_error()
    with pytest.raises(ctypes.ArgumentError):
        c.lbib_sim_step(12345, 1)  # argtypes refuse a bare integer for a handle


def test_every_status_has_its_exception():
    for status, cls in lbib.ERRORS.items():
        e = _capi.error_for(status, "lbib_x: message")
        assert type(e) is cls and e.status == status and e.function == "lbib_x"
        assert lbib.status_string(status).startswith(
            [k for k, v in vars(_capi).items() if k.startswith("LBIB_E") and v == status][0])
    e = _capi.error_for(-99, "odd")
    assert type(e) is lbib.LbibError and e.status == -99 and e.function is None
    header_status = [v for k, v in lbib_header.parse().constants.items()
                     if k.startswith("LBIB_E") and v != 0]
    assert sorted(header_status) == sorted(lbib.ERRORS), "a status code without its exception class"


# ---------------------------------------------------------------------------------
# Coverage: the bindings against the header
# ---------------------------------------------------------------------------------
CT = {"int32_t": ctypes.c_int32, "int64_t": ctypes.c_int64, "uint64_t": ctypes.c_uint64,
      "uint8_t": ctypes.c_uint8, "double": ctypes.c_double}


def expected_ctype(t, ret=False):
    if t.base == "void" and t.pointers == 0:
        return None
    if t.base == "char" and t.pointers == 1:
        return ctypes.c_char_p
    if t.base == "lbib_sim":
        base = _capi.lbib_sim
    else:
        base = CT[t.base]
    for _ in range(t.pointers):
        base = ctypes.POINTER(base)
    return base


def test_every_header_function_is_declared_with_matching_types():
    h = lbib_header.parse()
    errors = []
    for f in h.functions:
        if f.name not in _capi.SIGNATURES:
            errors.append(f"{f.name}: not in lbib._capi.SIGNATURES")
            continue
        fn = getattr(lbib.capi, f.name)
        if not isinstance(fn, ctypes._CFuncPtr):
            errors.append(f"{f.name}: missing from the loaded library {lbib.capi.path}")
            continue
        want_ret = expected_ctype(f.ret, ret=True)
        if fn.restype is not want_ret:
            errors.append(f"{f.name}: restype {fn.restype}, expected {want_ret}")
        want = [expected_ctype(p.type) for p in f.params]
        got = list(fn.argtypes or [])
        if len(got) != len(want):
            errors.append(f"{f.name}: {len(got)} argtypes, the header has {len(want)} parameters")
        for i, (g, w) in enumerate(zip(got, want)):
            if g is not w:
                errors.append(f"{f.name}: argument {i + 1} ({f.params[i].name}) is {g}, expected {w}")
    extra = set(_capi.SIGNATURES) - {f.name for f in h.functions}
    errors += [f"{n}: declared in SIGNATURES but not in the header" for n in sorted(extra)]
    assert not lbib.capi.missing, f"symbols missing from {lbib.capi.path}: {lbib.capi.missing}"
    assert not errors, "\n".join(errors)


def test_every_enum_constant_and_version_matches_the_header():
    h = lbib_header.parse()
    errors = []
    for k, v in h.constants.items():
        if getattr(_capi, k, None) != v:
            errors.append(f"{k}: {getattr(_capi, k, 'missing')} in lbib._capi, {v} in the header")
        if getattr(lbib, k, None) != v:
            errors.append(f"{k}: not exported by the lbib package")
    extra = {k for k in vars(_capi) if k.startswith("LBIB_") and k.isupper()} - set(h.constants) - {
        "LBIB_VERSION_NUMBER", "LBIB_ABI_VERSION"}
    errors += [f"{k}: in lbib._capi but not in the header" for k in sorted(extra)]
    m = h.macros
    assert _capi.LBIB_ABI_VERSION == int(m["LBIB_ABI_VERSION"])
    assert _capi.LBIB_VERSION_NUMBER == (int(m["LBIB_VERSION_MAJOR"]) * 10000 + int(m["LBIB_VERSION_MINOR"]) * 100
                                         + int(m["LBIB_VERSION_PATCH"]))
    assert lbib.capi.lbib_version_number() == _capi.LBIB_VERSION_NUMBER
    assert not errors, "\n".join(errors)


def test_every_option_has_its_value_kind():
    """The header documents each option as int:, real: or vec3:; set_option dispatches on it."""
    import re
    with open(lbib_header.DEFAULT_HEADER, encoding="utf-8") as fh:
        text = fh.read()
    kinds = dict(re.findall(r"(LBIB_OPT_\w+)\s*=\s*\d+\s*,?\s*/\*\s*(int|real|vec3)\b", text))
    opts = {k: v for k, v in lbib_header.parse().constants.items() if k.startswith("LBIB_OPT_")}
    assert set(kinds) == set(opts), f"options without an int:/real:/vec3: comment: {set(opts) - set(kinds)}"
    for k, v in opts.items():
        assert _capi.OPTION_KIND.get(v) == kinds[k], f"{k}: OPTION_KIND {_capi.OPTION_KIND.get(v)}, header {kinds[k]}"
    assert set(lbib.OPTIONS.values()) == set(opts.values()), "an option without a name in lbib.OPTIONS"
    consts = lbib_header.parse().constants
    for table, prefix in ((lbib.MESH_KEYS, "LBIB_MESH_"), (lbib.REPORTS, "LBIB_REPORT_")):
        assert set(table.values()) == {v for k, v in consts.items() if k.startswith(prefix)}, prefix


# ---------------------------------------------------------------------------------
# Library lookup
# ---------------------------------------------------------------------------------
def _import_with(env_update):
    env = dict(os.environ)
    env.update(env_update)
    env["PYTHONPATH"] = os.path.join(ROOT, "bindings", "python")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return subprocess.run([sys.executable, "-c", "import lbib; print(lbib.capi.path)"], env=env,
                          capture_output=True, text=True)


def test_library_from_environment_variable():
    r = _import_with({"LBIB_LIBRARY": lbib.capi.path})
    assert r.returncode == 0 and r.stdout.strip() == lbib.capi.path
    r = _import_with({"LBIB_LIBRARY": "/no/such/liblbib.so"})
    assert r.returncode != 0 and "LBIB_LIBRARY='/no/such/liblbib.so' is not a file" in r.stderr
