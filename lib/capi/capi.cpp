// The C ABI: argument checks, the registry of live handles, and translation of
// every C++ exception into a status code and a thread-local message. Nothing else
// crosses into the host.
#include <cmath>
#include <cstring>
#include <mutex>
#include <new>
#include <string>
#include <unordered_set>

#include "capi/handle.hpp"
#include "error.hpp"
#include "lbib/lbib.h"

using lbib::Error;
using lbib::fail;
using lbib::capi::guarded;
using lbib::capi::live;
using lbib::capi::live_mut;

extern "C" {

const char* lbib_version_string(void) { return LBIB_VERSION_STRING_VALUE; }

int32_t lbib_version_number(void) { return LBIB_VERSION_NUMBER; }

int32_t lbib_abi_version(void) { return LBIB_ABI_VERSION_NUMBER; }

const char* lbib_status_string(int32_t status) {
  switch (status) {
    case LBIB_OK: return "LBIB_OK: success";
    case LBIB_EINVAL: return "LBIB_EINVAL: invalid argument";
    case LBIB_ENOMEM: return "LBIB_ENOMEM: out of memory or size overflow";
    case LBIB_ESTATE: return "LBIB_ESTATE: not allowed in the current state";
    case LBIB_EIO: return "LBIB_EIO: input/output error";
    case LBIB_EUNSTABLE: return "LBIB_EUNSTABLE: the simulation is unstable";
    case LBIB_ENOTSUP: return "LBIB_ENOTSUP: not supported";
    case LBIB_EFORMAT: return "LBIB_EFORMAT: malformed or incompatible file";
    case LBIB_EINTERNAL: return "LBIB_EINTERNAL: internal error";
    default: return "unknown status";
  }
}

const char* lbib_last_error(void) { return lbib::capi::last_error().c_str(); }

int32_t lbib_sim_create(lbib_sim** out, int64_t nx, int64_t ny, int64_t nz) {
  return guarded("lbib_sim_create", [&] {
    if (!out) fail(LBIB_EINVAL, "out is NULL");
    *out = nullptr;
    *out = lbib::capi::create_handle(nx, ny, nz);
  });
}

void lbib_sim_destroy(lbib_sim* sim) { lbib::capi::destroy_handle(sim); }

int32_t lbib_sim_set_int(lbib_sim* sim, int32_t key, int64_t value) {
  return guarded("lbib_sim_set_int", [&] {
    auto& s = live_mut(sim);
    switch (key) {
      case LBIB_OPT_COLLISION:
        if (value < 0 || value > 2)
          fail(LBIB_EINVAL, "LBIB_OPT_COLLISION must be BGK (0), TRT (1) or MRT (2), got ", value);
        s.set_collision(static_cast<lbib::fluid::Collision>(value));
        break;
      case LBIB_OPT_STENCIL:
        if (value < 2 || value > 5)
          fail(LBIB_EINVAL, "LBIB_OPT_STENCIL must be PHI2 (2), PHI3 (3), PHI4 (4) or PHI4C (5), got ", value);
        s.set_stencil(static_cast<lbib::ibm::Stencil>(value));
        break;
      case LBIB_OPT_NUM_THREADS: s.set_threads(value); break;
      case LBIB_OPT_SEED: s.set_seed(value); break;
      case LBIB_OPT_PRECISION: s.set_precision(value); break;
      case LBIB_OPT_MEMBRANE_INTERVAL: s.set_membrane_interval(value); break;
      case LBIB_OPT_SLAB_BALANCE:
        if (value != 0 && value != 1) fail(LBIB_EINVAL, "LBIB_OPT_SLAB_BALANCE takes 0 or 1, got ", value);
        s.set_slab_balance(value == 1);
        break;
      case LBIB_OPT_GUARD_INTERVAL:
      case LBIB_OPT_GUARD_ROLLBACK: s.set_guard_int(key, value); break;
      case LBIB_OPT_VTK_FLOAT64:
      case LBIB_OPT_VTK_COMPRESS:
        if (value != 0 && value != 1) fail(LBIB_EINVAL, "key ", key, " takes 0 or 1, got ", value);
        if (key == LBIB_OPT_VTK_FLOAT64)
          s.set_vtk_float64(value == 1);
        else
          s.set_vtk_compress(value == 1);
        break;
      default: fail(LBIB_EINVAL, "key ", key, " is not an integer option");
    }
  });
}

int32_t lbib_sim_set_real(lbib_sim* sim, int32_t key, double value) {
  return guarded("lbib_sim_set_real", [&] {
    auto& s = live_mut(sim);
    switch (key) {
      case LBIB_OPT_TAU: s.set_tau(value); break;
      case LBIB_OPT_TRT_MAGIC: s.set_magic(value); break;
      case LBIB_OPT_TEMPERATURE: s.set_temperature(value); break;
      case LBIB_OPT_GUARD_MAX_MACH:
      case LBIB_OPT_GUARD_DENSITY_MIN:
      case LBIB_OPT_GUARD_DENSITY_MAX:
      case LBIB_OPT_GUARD_MAX_NODE_SPEED:
      case LBIB_OPT_GUARD_MAX_STRETCH: s.set_guard_real(key, value); break;
      default: fail(LBIB_EINVAL, "key ", key, " is not a real option");
    }
  });
}

int32_t lbib_sim_set_vec3(lbib_sim* sim, int32_t key, const double v[3]) {
  return guarded("lbib_sim_set_vec3", [&] {
    auto& s = live_mut(sim);
    if (!v) fail(LBIB_EINVAL, "v is NULL");
    switch (key) {
      case LBIB_OPT_BODY_FORCE: s.set_body_force({v[0], v[1], v[2]}); break;
      default: fail(LBIB_EINVAL, "key ", key, " is not a vector option");
    }
  });
}

int32_t lbib_sim_get_int(const lbib_sim* sim, int32_t key, int64_t* out) {
  return guarded("lbib_sim_get_int", [&] {
    const auto& s = live(sim);
    if (!out) fail(LBIB_EINVAL, "out is NULL");
    switch (key) {
      case LBIB_OPT_COLLISION: *out = static_cast<int64_t>(s.relaxation().collision); break;
      case LBIB_OPT_STENCIL: *out = static_cast<int64_t>(s.stencil()); break;
      case LBIB_OPT_NUM_THREADS: *out = s.threads(); break;
      case LBIB_OPT_SEED: *out = int64_t(s.relaxation().seed); break;
      case LBIB_OPT_PRECISION: *out = s.single_precision() ? LBIB_PRECISION_FLOAT : LBIB_PRECISION_DOUBLE; break;
      case LBIB_OPT_VTK_FLOAT64: *out = s.vtk_float64() ? 1 : 0; break;
      case LBIB_OPT_VTK_COMPRESS: *out = s.vtk_compress() ? 1 : 0; break;
      case LBIB_OPT_GUARD_INTERVAL: *out = s.guard().interval; break;
      case LBIB_OPT_GUARD_ROLLBACK: *out = s.guard().rollback ? 1 : 0; break;
      case LBIB_OPT_MEMBRANE_INTERVAL: *out = s.membrane_interval(); break;
      case LBIB_OPT_SLAB_BALANCE: *out = s.slab_balance() ? 1 : 0; break;
      default: fail(LBIB_EINVAL, "key ", key, " is not an integer option");
    }
  });
}

int32_t lbib_sim_get_real(const lbib_sim* sim, int32_t key, double* out) {
  return guarded("lbib_sim_get_real", [&] {
    const auto& s = live(sim);
    if (!out) fail(LBIB_EINVAL, "out is NULL");
    switch (key) {
      case LBIB_OPT_TAU: *out = s.relaxation().tau; break;
      case LBIB_OPT_TRT_MAGIC: *out = s.relaxation().magic; break;
      case LBIB_OPT_TEMPERATURE: *out = s.relaxation().kT; break;
      case LBIB_OPT_GUARD_MAX_MACH: *out = s.guard().max_mach; break;
      case LBIB_OPT_GUARD_DENSITY_MIN: *out = s.guard().density_min; break;
      case LBIB_OPT_GUARD_DENSITY_MAX: *out = s.guard().density_max; break;
      case LBIB_OPT_GUARD_MAX_NODE_SPEED: *out = s.guard().max_node_speed; break;
      case LBIB_OPT_GUARD_MAX_STRETCH: *out = s.guard().max_stretch; break;
      default: *out = s.report(key); break;
    }
  });
}

int32_t lbib_sim_get_vec3(const lbib_sim* sim, int32_t key, double out[3]) {
  return guarded("lbib_sim_get_vec3", [&] {
    const auto& s = live(sim);
    if (!out) fail(LBIB_EINVAL, "out is NULL");
    switch (key) {
      case LBIB_OPT_BODY_FORCE:
        for (int a = 0; a < 3; ++a) out[a] = s.body_force()[size_t(a)];
        break;
      default: fail(LBIB_EINVAL, "key ", key, " is not a vector option");
    }
  });
}

int32_t lbib_sim_get_boundary(const lbib_sim* sim, int32_t face, int32_t* kind, double velocity[3]) {
  return guarded("lbib_sim_get_boundary", [&] {
    const auto& s = live(sim);
    if (!kind) fail(LBIB_EINVAL, "kind is NULL");
    if (face < 0 || face > 5) fail(LBIB_EINVAL, "face must be in [0, 5] (LBIB_FACE_XMIN..ZMAX), got ", face);
    const auto& f = s.faces()[size_t(face)];
    *kind = static_cast<int32_t>(f.kind);
    if (velocity)
      for (int a = 0; a < 3; ++a) velocity[a] = f.u[size_t(a)];
  });
}

int32_t lbib_sim_set_boundary(lbib_sim* sim, int32_t face, int32_t kind, const double velocity[3]) {
  return guarded("lbib_sim_set_boundary", [&] {
    auto& s = live_mut(sim);
    if (kind < 0 || kind > 2)
      fail(LBIB_EINVAL, "kind must be PERIODIC (0), WALL (1) or MOVING_WALL (2), got ", kind);
    s.set_boundary(face, static_cast<lbib::fluid::BcKind>(kind), velocity);
  });
}

int32_t lbib_sim_set_solid(lbib_sim* sim, const uint8_t* mask, int64_t len) {
  return guarded("lbib_sim_set_solid", [&] { live_mut(sim).set_solid(mask, len); });
}

int32_t lbib_sim_step(lbib_sim* sim, int64_t nsteps) {
  return guarded("lbib_sim_step", [&] { live_mut(sim).step(nsteps); });
}

int32_t lbib_sim_get_step(const lbib_sim* sim, int64_t* out) {
  return guarded("lbib_sim_get_step", [&] {
    const auto& s = live(sim);
    if (!out) fail(LBIB_EINVAL, "out is NULL");
    *out = s.step_count();
  });
}

int32_t lbib_sim_get_size(const lbib_sim* sim, int64_t* nx, int64_t* ny, int64_t* nz) {
  return guarded("lbib_sim_get_size", [&] {
    const auto& g = live(sim).grid();
    if (nx) *nx = g.nx;
    if (ny) *ny = g.ny;
    if (nz) *nz = g.nz;
  });
}

int32_t lbib_sim_copy_field(const lbib_sim* sim, int32_t field, double* dst, int64_t len) {
  return guarded("lbib_sim_copy_field", [&] { live(sim).copy_field(field, dst, len); });
}

int32_t lbib_sim_set_field(lbib_sim* sim, int32_t field, const double* src, int64_t len) {
  return guarded("lbib_sim_set_field", [&] { live_mut(sim).set_field(field, src, len); });
}

int32_t lbib_sim_view_field(lbib_sim* sim, int32_t field, const double** out, int64_t* len,
                            uint64_t* generation) {
  return guarded("lbib_sim_view_field", [&] {
    auto& s = live_mut(sim);
    if (!out) fail(LBIB_EINVAL, "out is NULL");
    if (!len) fail(LBIB_EINVAL, "len is NULL");
    lbib::sim::Simulation::components(field);
    *out = s.view_field(field, len);
    if (generation) *generation = s.generation();
  });
}

int32_t lbib_sim_get_generation(const lbib_sim* sim, uint64_t* out) {
  return guarded("lbib_sim_get_generation", [&] {
    const auto& s = live(sim);
    if (!out) fail(LBIB_EINVAL, "out is NULL");
    *out = s.generation();
  });
}

}  // extern "C"

extern "C" {

int32_t lbib_write_vtk(const lbib_sim* sim, const char* path_prefix) {
  return guarded("lbib_write_vtk", [&] {
    const auto& s = live(sim);
    if (!path_prefix) fail(LBIB_EINVAL, "path_prefix is NULL");
    s.write_vtk(path_prefix);
  });
}

int32_t lbib_checkpoint_save(const lbib_sim* sim, const char* path) {
  return guarded("lbib_checkpoint_save", [&] {
    const auto& s = live(sim);
    if (!path) fail(LBIB_EINVAL, "path is NULL");
    s.save_checkpoint(path);
  });
}

int32_t lbib_checkpoint_load(lbib_sim** out, const char* path) {
  return guarded("lbib_checkpoint_load", [&] {
    if (!out) fail(LBIB_EINVAL, "out is NULL");
    *out = nullptr;
    if (!path) fail(LBIB_EINVAL, "path is NULL");
    auto loaded = lbib::sim::Simulation::load_checkpoint(path);
    *out = lbib::capi::adopt_handle(std::move(loaded));
  });
}

}  // extern "C"
