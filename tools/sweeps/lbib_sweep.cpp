// lbib_sweep: accuracy against speed, and stability where methods fail.
//
// Runs parameter sweeps through the public C ABI only (it is a host like any
// other) and writes one CSV per sweep into OUTDIR:
//
//   taylor_green.csv      decay rate of the 2D Taylor-Green vortex vs 2νk²
//                         (resolution × collision × τ; fluid only)
//   poiseuille.csv        force-driven channel between walls vs the parabola
//                         (resolution × collision × τ)
//   sphere_drag.csv       tethered icosphere in a body-force-driven periodic box vs
//                         Hasimoto's periodic-array Stokes drag (resolution × stencil)
//   capsule_shear.csv     neo-Hookean capsule between moving walls at small Ca vs
//                         small-deformation theory D = 25/12 Ca, Ca = μγ̇a/Gs
//                         (resolution × stencil)
//   stability_map.csv     doubly periodic shear layer in the (τ, U) plane, guards on:
//                         did LBIB_EUNSTABLE trip, and when (per collision)
//   membrane_stiffness.csv a slightly deformed Skalak capsule at rest over (κS, τ):
//                         stable or unstable, and when
//   membrane_interval.csv the capsule in shear (φ2) with the model forces held for
//                         N steps (LBIB_OPT_MEMBRANE_INTERVAL): error and cost per N
//
// Every row carries the wall time per step and the MLUPS of that same run.
// Configurations the library refuses with LBIB_ENOTSUP (the MRT collision until it
// lands) are recorded as status=unavailable, never as a failure.
//
//   lbib_sweep --reduced OUTDIR   tiny sizes, same code paths (the ctest; < 1 min)
//   lbib_sweep --medium  OUTDIR   a few minutes on 2 cores
//   lbib_sweep --full    OUTDIR   useful sizes (about 3 minutes, 1 thread)
//   options: --threads N (OpenMP threads per simulation, default 1: timings of
//            small grids are then comparable), --only a,b (sweep names)
// Exit status: 0 when every run ended as expected (ok, stable/unstable,
// unavailable), 1 when any call failed otherwise, 2 on bad arguments.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <functional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "lbib/lbib.h"

namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------
// Plumbing: status checks, a handle that is destroyed at scope exit, timing.

struct CallFailed : std::runtime_error {
  int32_t status;
  CallFailed(int32_t st, const std::string& what) : std::runtime_error(what), status(st) {}
};

void check(int32_t st, const char* call) {
  if (st != LBIB_OK) throw CallFailed(st, std::string(call) + ": " + lbib_last_error());
}
#define CALL(x) check((x), #x)

class Sim {
 public:
  Sim(int64_t nx, int64_t ny, int64_t nz, int threads) : nx_(nx), ny_(ny), nz_(nz) {
    CALL(lbib_sim_create(&h_, nx, ny, nz));
    CALL(lbib_sim_set_int(h_, LBIB_OPT_NUM_THREADS, threads));
  }
  ~Sim() { lbib_sim_destroy(h_); }
  Sim(const Sim&) = delete;
  Sim& operator=(const Sim&) = delete;
  operator lbib_sim*() const { return h_; }
  int64_t cells() const { return nx_ * ny_ * nz_; }
  std::vector<double> field(int32_t f) const {
    const int64_t n = cells() * (f == LBIB_FIELD_VELOCITY || f == LBIB_FIELD_FORCE ? 3 : 1);
    std::vector<double> v(static_cast<size_t>(n));
    CALL(lbib_sim_copy_field(h_, f, v.data(), n));
    return v;
  }

 private:
  lbib_sim* h_ = nullptr;
  int64_t nx_, ny_, nz_;
};

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Process CPU seconds (all threads): on a shared machine the CPU time of a
// one-thread run is a steadier measure of cost than its wall time.
double cpu_now() { return double(std::clock()) / double(CLOCKS_PER_SEC); }

// Steps n times and accumulates the wall and CPU time of the stepping alone.
struct Stepper {
  double wall = 0.0, cpu = 0.0;
  int64_t steps = 0;
  int32_t step(lbib_sim* s, int64_t n) {
    int64_t before = 0;
    lbib_sim_get_step(s, &before);
    const double t0 = now(), c0 = cpu_now();
    const int32_t st = lbib_sim_step(s, n);
    wall += now() - t0;
    cpu += cpu_now() - c0;
    int64_t after = 0;
    lbib_sim_get_step(s, &after);
    steps += std::max<int64_t>(0, after - before);
    return st;
  }
};

const char* collision_name(int c) {
  switch (c) {
    case LBIB_COLLISION_BGK:
      return "bgk";
    case LBIB_COLLISION_TRT:
      return "trt";
    case LBIB_COLLISION_MRT:
      return "mrt";
  }
  return "?";
}

const char* stencil_name(int s) {
  switch (s) {
    case LBIB_STENCIL_PHI2:
      return "phi2";
    case LBIB_STENCIL_PHI3:
      return "phi3";
    case LBIB_STENCIL_PHI4:
      return "phi4";
    case LBIB_STENCIL_PHI4C:
      return "phi4c";
  }
  return "none";
}

// Sets the collision; false (and nothing changed) when this build refuses it.
bool set_collision(lbib_sim* s, int c) {
  const int32_t st = lbib_sim_set_int(s, LBIB_OPT_COLLISION, c);
  if (st == LBIB_ENOTSUP) return false;
  check(st, "lbib_sim_set_int(LBIB_OPT_COLLISION)");
  return true;
}

// ---------------------------------------------------------------------------
// CSV rows: one schema for every sweep (columns a sweep does not use stay empty).

const char* const kHeader =
    "sweep,observable,stencil,collision,resolution,tau,params,value,reference,error,steps,cells,"
    "wall_s_per_step,cpu_s_per_step,mlups,status,trip_step,detail";

struct Row {
  std::string sweep, observable, stencil = "none", collision;
  double resolution = NAN, tau = NAN;
  std::string params;  // key=value;key=value (no commas)
  double value = NAN, reference = NAN, error = NAN;
  int64_t steps = 0, cells = 0;
  double wall_per_step = NAN, cpu_per_step = NAN, mlups = NAN;
  std::string status;  // ok | unstable | stable | unavailable | failed
  int64_t trip_step = -1;
  std::string detail;

  // The identifying columns of a point; the rest is filled by the run.
  static Row point(std::string sweep, std::string observable, std::string stencil, std::string collision,
                   double resolution, double tau) {
    Row r;
    r.sweep = std::move(sweep);
    r.observable = std::move(observable);
    r.stencil = std::move(stencil);
    r.collision = std::move(collision);
    r.resolution = resolution;
    r.tau = tau;
    return r;
  }

  void timing(const Stepper& t, int64_t ncells) {
    steps = t.steps;
    cells = ncells;
    if (t.steps > 0 && t.wall > 0) {
      wall_per_step = t.wall / double(t.steps);
      cpu_per_step = t.cpu / double(t.steps);
      mlups = double(ncells) * double(t.steps) / t.wall / 1e6;
    }
  }
};

std::string num(double v) {
  if (!std::isfinite(v)) return "";
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

std::string quoted(const std::string& s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"')
      r += "\"\"";
    else if (c == '\n' || c == '\r')
      r += ' ';
    else
      r += c;
  }
  return r + "\"";
}

// Appends key=value to a params string.
struct Params {
  std::ostringstream os;
  Params& operator()(const char* key, double v) {
    if (os.tellp() > 0) os << ';';
    os << key << '=' << num(v);
    return *this;
  }
  Params& operator()(const char* key, const char* v) {
    if (os.tellp() > 0) os << ';';
    os << key << '=' << v;
    return *this;
  }
  std::string str() const { return os.str(); }
};

class Csv {
 public:
  Csv(const std::string& dir, const std::string& name) : path_(dir + "/" + name + ".csv") {
    f_ = std::fopen(path_.c_str(), "w");
    if (!f_) throw std::runtime_error("cannot write " + path_);
    std::fprintf(f_, "%s\n", kHeader);
  }
  ~Csv() {
    if (f_) std::fclose(f_);
  }
  Csv(const Csv&) = delete;
  Csv& operator=(const Csv&) = delete;
  void add(const Row& r) {
    std::fprintf(
        f_, "%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%lld,%lld,%s,%s,%s,%s,%s,%s\n", r.sweep.c_str(),
        r.observable.c_str(), r.stencil.c_str(), r.collision.c_str(), num(r.resolution).c_str(),
        num(r.tau).c_str(), r.params.c_str(), num(r.value).c_str(), num(r.reference).c_str(),
        num(r.error).c_str(), (long long)r.steps, (long long)r.cells, num(r.wall_per_step).c_str(),
        num(r.cpu_per_step).c_str(), num(r.mlups).c_str(), r.status.c_str(),
        r.trip_step >= 0 ? std::to_string(r.trip_step).c_str() : "", quoted(r.detail).c_str());
    std::fflush(f_);
    ++rows_;
    if (r.status == "failed") ++failed_;
    std::printf(
        "  %-18s %-6s %-4s res %-6s tau %-8s %-11s err %-12s %8.3g cpu-s/step %7.2f MLUPS  %s\n",
        r.sweep.c_str(), r.stencil.c_str(), r.collision.c_str(), num(r.resolution).c_str(),
        num(r.tau).c_str(), r.status.c_str(), num(r.error).c_str(),
        std::isfinite(r.cpu_per_step) ? r.cpu_per_step : 0.0,
        std::isfinite(r.mlups) ? r.mlups : 0.0, r.status == "failed" ? r.detail.c_str() : "");
    std::fflush(stdout);
  }
  int failed() const { return failed_; }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  int rows_ = 0, failed_ = 0;
};

// Runs one configuration; an unexpected failure of a call becomes a failed row.
void guarded(Csv& csv, Row base, const std::function<void(Row&)>& body) {
  Row r = base;
  try {
    body(r);
  } catch (const CallFailed& e) {
    r = base;
    r.status = e.status == LBIB_ENOTSUP ? "unavailable" : "failed";
    r.detail = e.what();
  } catch (const std::exception& e) {
    r = base;
    r.status = "failed";
    r.detail = e.what();
  }
  csv.add(r);
}

std::string first_words(const std::string& msg, size_t n = 240) {
  return msg.size() > n ? msg.substr(0, n) : msg;
}

// What tripped, from the library's LBIB_EUNSTABLE message.
std::string trip_reason(const std::string& msg) {
  if (msg.find("not finite or not positive") != std::string::npos) return "non-finite density";
  if (msg.find("Mach number") != std::string::npos) return "density/Mach guard";
  if (msg.find("lattice units in step") != std::string::npos) return "node speed guard";
  if (msg.find("stretched by") != std::string::npos) return "stretch guard";
  if (msg.find("inside out") != std::string::npos) return "inverted triangle";
  if (msg.find("not finite") != std::string::npos) return "non-finite mesh";
  return "other";
}

// The row of a stability run that the guards stopped after t's steps: status, the
// step it tripped at (also the value), what tripped and the library's words.
void mark_tripped(Row& r, const Stepper& t) {
  const std::string msg = lbib_last_error();
  r.status = "unstable";
  r.trip_step = t.steps;
  r.value = double(t.steps);
  r.detail = trip_reason(msg) + ": " + first_words(msg, 160);
}

// ---------------------------------------------------------------------------
// Sizes of one mode.

struct Config {
  std::string mode;
  int threads = 1;
  // Taylor-Green
  std::vector<int64_t> tg_N;
  std::vector<double> tg_tau;
  // Poiseuille
  std::vector<int64_t> pois_H;
  std::vector<double> pois_tau;
  // tethered sphere: radii (box L = 4a)
  std::vector<double> sphere_a;
  double sphere_relax = 2.0;  // steps = sphere_relax · L²/ν
  // capsule: radii (box 5a)
  std::vector<double> capsule_a;
  double capsule_strain = 3.0;
  // multi-rate membranes: intervals (the capsule radii above)
  std::vector<int64_t> hold_N = {1, 2, 4, 8};
  // stability map
  int64_t stab_N = 64, stab_steps = 4000;
  std::vector<double> stab_tau, stab_U;
  // membrane stiffness
  std::vector<double> mem_ks, mem_tau;
  std::vector<std::pair<int, int>> mem_variants;  // (stencil, icosphere subdivisions)
  int64_t mem_steps = 300;
};

Config make_config(const std::string& mode, int threads) {
  Config c;
  c.mode = mode;
  c.threads = threads;
  const double bgk_exact =
      0.5 + std::sqrt(3.0 / 16.0);  // (τ − 1/2)² = 3/16: BGK's wall is exact too
  if (mode == "reduced") {
    c.tg_N = {8, 16, 32};
    c.tg_tau = {1.0};
    c.pois_H = {8, 16};
    c.pois_tau = {0.6, 1.4};
    c.sphere_a = {2.0};
    c.sphere_relax = 1.0;
    c.capsule_a = {3.0};
    c.capsule_strain = 1.5;
    c.hold_N = {1, 4};
    c.stab_N = 32;
    c.stab_steps = 1000;
    c.stab_tau = {0.5005, 0.6};
    c.stab_U = {0.02, 0.1};
    c.mem_ks = {1.0, 10.0};
    c.mem_tau = {1.0, 2.0};
    c.mem_variants = {{LBIB_STENCIL_PHI2, 3}};
    c.mem_steps = 300;
  } else if (mode == "medium") {
    c.tg_N = {8, 16, 32, 64};
    c.tg_tau = {0.6, 1.0};
    c.pois_H = {4, 8, 16, 32};
    c.pois_tau = {0.55, 0.8, bgk_exact, 1.4, 2.0};
    c.sphere_a = {2.0, 3.0, 4.0};
    c.capsule_a = {3.0, 4.0, 5.0};
    c.stab_N = 64;
    c.stab_steps = 2000;
    c.stab_tau = {0.5005, 0.501, 0.502, 0.505, 0.51, 0.55, 0.6};
    c.stab_U = {0.02, 0.05, 0.1, 0.15, 0.2};
    c.mem_ks = {0.3, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0};
    c.mem_tau = {0.52, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0};
    c.mem_variants = {{LBIB_STENCIL_PHI2, 3}, {LBIB_STENCIL_PHI4, 3}};
  } else {  // full
    c.tg_N = {8, 16, 32, 64, 128};
    c.tg_tau = {0.6, 0.8, 1.0};
    c.pois_H = {4, 8, 16, 32, 64};
    c.pois_tau = {0.55, 0.6, 0.8, bgk_exact, 1.0, 1.4, 2.0};
    c.sphere_a = {2.0, 3.0, 4.0, 5.0};
    c.capsule_a = {3.0, 4.0, 5.0, 6.0};
    c.stab_N = 64;
    c.stab_steps = 4000;
    c.stab_tau = {0.5002, 0.5005, 0.501, 0.502, 0.505, 0.51, 0.52, 0.55, 0.6};
    c.stab_U = {0.02, 0.05, 0.1, 0.15, 0.2, 0.25};
    c.mem_ks = {0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0};
    c.mem_tau = {0.51, 0.55, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0};
    c.mem_variants = {{LBIB_STENCIL_PHI2, 3}, {LBIB_STENCIL_PHI4, 3}, {LBIB_STENCIL_PHI2, 4}};
  }
  return c;
}

const int kCollisions[3] = {LBIB_COLLISION_BGK, LBIB_COLLISION_TRT, LBIB_COLLISION_MRT};
const int kStencils[4] = {LBIB_STENCIL_PHI2, LBIB_STENCIL_PHI3, LBIB_STENCIL_PHI4,
                          LBIB_STENCIL_PHI4C};

// Icosphere subdivisions: the fewest that keep the mean edge at or below 0.65
// lattice cells (edge ≈ 1.21 a / 2^k; k = 2 for a = 2, 3 for a = 3-4, 4 for a = 5-8),
// so the IBM does not leak between nodes and no work is spent on surplus nodes.
int subdivisions_for(double a) {
  int k = 0;
  while (k < 6 && 1.21 * a / double(1 << k) > 0.65) ++k;
  return k;
}

// ---------------------------------------------------------------------------
// Taylor-Green vortex (set-up of tests/validation/test_taylor_green.cpp): on an
// N × N × 1 periodic box, u = U0 (sin kx cos ky, −cos kx sin ky) decays as
// exp(−2νk²t) (|k|² = 2k²). Diffusive scaling: U0 ∝ 1/N, time in units of the
// viscous time 1/(νk²). Error: |rate − 2νk²| / 2νk² of the velocity decay rate.

void sweep_taylor_green(const Config& cfg, Csv& csv) {
  for (double tau : cfg.tg_tau)
    for (int coll : kCollisions)
      for (int64_t N : cfg.tg_N) {
        Row base = Row::point("taylor_green", "decay_rate", "none", collision_name(coll), double(N), tau);
        guarded(csv, base, [&](Row& r) {
          Sim s(N, N, 1, cfg.threads);
          r.cells = s.cells();
          if (!set_collision(s, coll)) {
            r.status = "unavailable";
            return;
          }
          CALL(lbib_sim_set_real(s, LBIB_OPT_TAU, tau));
          const double nu = (tau - 0.5) / 3.0, k = 2.0 * kPi / double(N);
          const double U0 = 0.01 * 16.0 / double(N);
          std::vector<double> u(size_t(3 * N * N), 0.0), rho(size_t(N * N));
          for (int64_t y = 0; y < N; ++y)
            for (int64_t x = 0; x < N; ++x) {
              const size_t c = size_t(x + N * y);
              u[3 * c] = U0 * std::sin(k * double(x)) * std::cos(k * double(y));
              u[3 * c + 1] = -U0 * std::cos(k * double(x)) * std::sin(k * double(y));
              rho[c] = 1.0 -
                       0.75 * U0 * U0 * (std::cos(2 * k * double(x)) + std::cos(2 * k * double(y)));
            }
          CALL(lbib_sim_set_field(s, LBIB_FIELD_DENSITY, rho.data(), N * N));
          CALL(lbib_sim_set_field(s, LBIB_FIELD_VELOCITY, u.data(), 3 * N * N));
          const double t_visc = 1.0 / (nu * k * k);
          const int64_t t1 = std::lround(0.1 * t_visc), t2 = std::lround(0.6 * t_visc);
          auto energy = [&]() {
            double e = 0;
            for (double v : s.field(LBIB_FIELD_VELOCITY)) e += v * v;
            return 0.5 * e;
          };
          Stepper t;
          int32_t st = t.step(s, t1);
          const double e1 = st == LBIB_OK ? energy() : NAN;
          if (st == LBIB_OK) st = t.step(s, t2 - t1);
          r.timing(t, s.cells());
          r.params = Params()("nu", nu)("U0", U0)("Ma", U0 * std::sqrt(3.0))("t1", double(t1))(
                         "t2", double(t2))
                         .str();
          if (st == LBIB_EUNSTABLE) {
            r.status = "unstable";
            r.detail = first_words(lbib_last_error());
            return;
          }
          check(st, "lbib_sim_step");
          const double e2 = energy();
          r.value = std::log(e1 / e2) / (2.0 * double(t2 - t1));  // velocity decay rate
          r.reference = 2.0 * nu * k * k;
          r.error = std::fabs(r.value - r.reference) / r.reference;
          r.status = "ok";
        });
      }
}

// ---------------------------------------------------------------------------
// Poiseuille flow (set-up of tests/validation/test_channel_flows.cpp): 2 × H × 1,
// walls at y = −1/2 and H − 1/2, body force g along x; exact profile
// g/(2ν) (y + 1/2)(H − 1/2 − y). Run from rest until the slowest mode, decaying as
// exp(−νπ²t/H²), is below kPoisTol. Error: max |u − exact| / umax (all components).

constexpr double kPoisTol = 1e-13;

void sweep_poiseuille(const Config& cfg, Csv& csv) {
  for (int coll : kCollisions)
    for (double tau : cfg.pois_tau)
      for (int64_t H : cfg.pois_H) {
        Row base = Row::point("poiseuille", "velocity_profile", "none", collision_name(coll), double(H), tau);
        guarded(csv, base, [&](Row& r) {
          Sim s(2, H, 1, cfg.threads);
          r.cells = s.cells();
          if (!set_collision(s, coll)) {
            r.status = "unavailable";
            return;
          }
          CALL(lbib_sim_set_real(s, LBIB_OPT_TAU, tau));
          CALL(lbib_sim_set_boundary(s, LBIB_FACE_YMIN, LBIB_BC_WALL, nullptr));
          CALL(lbib_sim_set_boundary(s, LBIB_FACE_YMAX, LBIB_BC_WALL, nullptr));
          const double nu = (tau - 0.5) / 3.0, umax_target = 0.02;
          const double g = umax_target * 8.0 * nu / double(H * H);
          const double body[3] = {g, 0.0, 0.0};
          CALL(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body));
          const int64_t steps =
              int64_t(std::ceil(std::log(1.0 / kPoisTol) * double(H * H) / (nu * kPi * kPi))) + 10;
          Stepper t;
          const int32_t st = t.step(s, steps);
          r.timing(t, s.cells());
          r.params = Params()("nu", nu)("g", g)("conv_tol", kPoisTol).str();
          if (st == LBIB_EUNSTABLE) {
            r.status = "unstable";
            r.detail = first_words(lbib_last_error());
            return;
          }
          check(st, "lbib_sim_step");
          const auto u = s.field(LBIB_FIELD_VELOCITY);
          double err = 0, umax = 0, umeas = 0;
          for (int64_t y = 0; y < H; ++y) {
            const double exact = g / (2.0 * nu) * (double(y) + 0.5) * (double(H) - 0.5 - double(y));
            umax = std::max(umax, exact);
            for (int64_t x = 0; x < 2; ++x) {
              const size_t c = size_t(x + 2 * y);
              umeas = std::max(umeas, u[3 * c]);
              err = std::max({err, std::fabs(u[3 * c] - exact), std::fabs(u[3 * c + 1]),
                              std::fabs(u[3 * c + 2])});
            }
          }
          r.value = umeas;
          r.reference = umax;
          r.error = err / umax;
          r.status = "ok";
        });
      }
}

// ---------------------------------------------------------------------------
// Tethered sphere (set-up of tests/validation/test_tethered_sphere.cpp): an
// icosphere of marker radius a tied to fixed anchors (LBIB_MODEL_TETHER) in a
// periodic box L = 4a (volume fraction c = π/48 at every resolution) driven by a
// body force g. Hasimoto (1959) for a simple cubic array:
//   F = 6πμ a U / K(c),  K(c) = 1 − 1.7601 c^{1/3} + c − 1.5593 c²,
// U the mean velocity over the box. The observable is the effective hydrodynamic
// radius a_h solving a_h / K(c(a_h)) = F/(6πμU), F the tether forces' sum; error
// |a_h/a − 1| against the marker radius a. The drag itself over Hasimoto's at a
// (drag_over_hasimoto) is much further off, since K(c) is steep in a (c^{1/3}).
// Steps: sphere_relax · L²/ν; the residual |ΣF + gL³|/(gL³) is `balance`.
// Re = U 2a/ν is held at 0.1 (F is odd in U for the cubic array, so the inertial
// correction is O(Re²)).

double hasimoto_K(double c) { return 1.0 - 1.7601 * std::cbrt(c) + c - 1.5593 * c * c; }

void sweep_sphere(const Config& cfg, Csv& csv) {
  for (int sten : kStencils)
    for (double a : cfg.sphere_a) {
      Row base = Row::point("sphere_drag", "hydrodynamic_radius", stencil_name(sten), "trt", a, 1.0);
      guarded(csv, base, [&](Row& r) {
        const int64_t L = std::lround(4.0 * a);
        Sim s(L, L, L, cfg.threads);
        r.cells = s.cells();
        const double tau = 1.0, nu = (tau - 0.5) / 3.0, mu = nu;
        CALL(lbib_sim_set_real(s, LBIB_OPT_TAU, tau));
        CALL(lbib_sim_set_int(s, LBIB_OPT_STENCIL, sten));
        const double centre[3] = {0.5 * double(L) - 0.3, 0.5 * double(L) + 0.1,
                                  0.5 * double(L) + 0.2};
        int32_t id = 0;
        CALL(lbib_mesh_add_sphere(s, centre, a, subdivisions_for(a), &id));
        CALL(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_TETHER));
        CALL(lbib_mesh_set_real(s, id, LBIB_MESH_K_TETHER, 0.05));
        const double L3 = double(L * L * L);
        const double c = 4.0 * kPi * a * a * a / (3.0 * L3);
        const double Re = 0.1, U_aim = Re * nu / (2.0 * a);
        const double g = U_aim * 6.0 * kPi * mu * a / hasimoto_K(c) / L3;
        const double body[3] = {g, 0.0, 0.0};
        CALL(lbib_sim_set_vec3(s, LBIB_OPT_BODY_FORCE, body));
        const int64_t steps = int64_t(cfg.sphere_relax * double(L * L) / nu);
        Stepper t;
        const int32_t st = t.step(s, steps);
        r.timing(t, s.cells());
        double edge = 0;
        CALL(lbib_mesh_get_real(s, id, LBIB_MESH_EDGE_MEAN, &edge));
        if (st == LBIB_EUNSTABLE) {
          r.status = "unstable";
          r.detail = first_words(lbib_last_error());
          return;
        }
        check(st, "lbib_sim_step");
        int64_t nv = 0;
        CALL(lbib_mesh_get_size(s, id, &nv, nullptr));
        std::vector<double> F(size_t(3 * nv));
        CALL(lbib_mesh_copy_forces(s, id, F.data(), 3 * nv));
        double Fx = 0;
        for (int64_t i = 0; i < nv; ++i) Fx += F[size_t(3 * i)];
        const auto u = s.field(LBIB_FIELD_VELOCITY);
        double U = 0;
        for (size_t k = 0; k < u.size(); k += 3) U += u[k];
        U /= L3;
        const double drag = -Fx, input = g * L3;
        const double ref = 6.0 * kPi * mu * a * U / hasimoto_K(c);
        const double target = drag / (6.0 * kPi * mu * U);
        auto lhs = [&](double ah) {
          return ah / hasimoto_K(4.0 * kPi * ah * ah * ah / (3.0 * L3));
        };
        double lo = 0.5 * a, hi = 1.5 * a;
        for (int it = 0; it < 200; ++it) {
          const double mid = 0.5 * (lo + hi);
          (lhs(mid) < target ? lo : hi) = mid;
        }
        const double ah = 0.5 * (lo + hi);
        r.value = ah;
        r.reference = a;
        r.error = std::fabs(ah / a - 1.0);
        r.params = Params()("L", double(L))("nodes", double(nv))("edge", edge)("c", c)("U", U)(
                       "Re", U * 2 * a / nu)("drag_over_hasimoto", drag / ref)("delta", ah - a)(
                       "balance", std::fabs(Fx + input) / input)
                       .str();
        r.status = "ok";
      });
    }
}

// ---------------------------------------------------------------------------
// Capsule in shear: a neo-Hookean icosphere of radius a (κS, no bending, no
// volume term) between moving z walls (±U at z = −1/2 and L − 1/2), box L = 5a,
// periodic in x and y. The fluid starts with the linear shear profile, so only
// the capsule's own disturbance has to develop. Ca = μγ̇a/Gs with the surface
// shear modulus Gs = κS/3 (docs/membrane.md, docs/validation.md); small-deformation
// theory (Barthès-Biesel & Rallison 1981) gives D = (25/12) Ca for the neo-Hookean
// law, any viscosity ratio (= 25/4 μγ̇a/Es with Es = 3Gs = κS, the form of
// Ramanujan & Pozrikidis 1998). Re = γ̇a²/ν is held at 0.2, Ca at 0.03.
// D is measured after `capsule_strain` strain units; the change of D over the last
// half strain unit is reported as `settle` (how far from steady it still is).

// One capsule run into r (interval: LBIB_OPT_MEMBRANE_INTERVAL); returns D, or NaN
// when it tripped.
double capsule_run(const Config& cfg, int sten, double a, int64_t interval, Row& r) {
  const int64_t L = std::lround(5.0 * a);
  Sim s(L, L, L, cfg.threads);
  r.cells = s.cells();
  const double tau = 1.0, nu = (tau - 0.5) / 3.0, mu = nu;
  const double Re = 0.2, Ca = 0.03;  // μγ̇a/Gs
  const double shear = Re * nu / (a * a);
  const double Uw = 0.5 * shear * double(L);
  const double ks = 3.0 * mu * shear * a / Ca;  // κS = 3 Gs
  CALL(lbib_sim_set_real(s, LBIB_OPT_TAU, tau));
  CALL(lbib_sim_set_int(s, LBIB_OPT_STENCIL, sten));
  const double vlo[3] = {-Uw, 0, 0}, vhi[3] = {Uw, 0, 0};
  CALL(lbib_sim_set_boundary(s, LBIB_FACE_ZMIN, LBIB_BC_MOVING_WALL, vlo));
  CALL(lbib_sim_set_boundary(s, LBIB_FACE_ZMAX, LBIB_BC_MOVING_WALL, vhi));
  const double zc = 0.5 * double(L - 1);
  std::vector<double> u(size_t(3 * s.cells()), 0.0);
  for (int64_t z = 0; z < L; ++z)
    for (int64_t y = 0; y < L; ++y)
      for (int64_t x = 0; x < L; ++x)
        u[size_t(3 * (x + L * (y + L * z)))] = shear * (double(z) - zc);
  CALL(lbib_sim_set_field(s, LBIB_FIELD_VELOCITY, u.data(), 3 * s.cells()));
  const double centre[3] = {zc + 0.2, zc - 0.1, zc};
  int32_t id = 0;
  CALL(lbib_mesh_add_sphere(s, centre, a, subdivisions_for(a), &id));
  CALL(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_NEO_HOOKEAN));
  CALL(lbib_mesh_set_real(s, id, LBIB_MESH_KS, ks));
  CALL(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, interval));
  const int64_t total = std::lround(cfg.capsule_strain / shear);
  const int64_t early = std::lround((cfg.capsule_strain - 0.5) / shear);
  Stepper t;
  int32_t st = t.step(s, early);
  double D_early = NAN, D = NAN, incl = NAN, vdrift = NAN, edge = NAN;
  if (st == LBIB_OK) CALL(lbib_mesh_get_real(s, id, LBIB_MESH_TAYLOR_D, &D_early));
  if (st == LBIB_OK) st = t.step(s, total - early);
  r.timing(t, s.cells());
  if (st == LBIB_EUNSTABLE) {
    r.status = "unstable";
    r.detail = first_words(lbib_last_error());
    return NAN;
  }
  check(st, "lbib_sim_step");
  CALL(lbib_mesh_get_real(s, id, LBIB_MESH_TAYLOR_D, &D));
  CALL(lbib_mesh_get_real(s, id, LBIB_MESH_INCLINATION, &incl));
  CALL(lbib_mesh_get_real(s, id, LBIB_MESH_VOLUME_DRIFT, &vdrift));
  CALL(lbib_mesh_get_real(s, id, LBIB_MESH_EDGE_MEAN, &edge));
  r.value = D;
  r.reference = 25.0 / 12.0 * Ca;
  r.error = std::fabs(D / r.reference - 1.0);
  r.params = Params()("L", double(L))("Ca", Ca)("Re", Re)("shear", shear)("ks", ks)(
                 "strain", cfg.capsule_strain)("settle", std::fabs(D - D_early) / D)(
                 "inclination_deg", incl * 180.0 / kPi)("volume_drift", vdrift)("edge", edge)
                 .str();
  r.status = "ok";
  return D;
}

void sweep_capsule(const Config& cfg, Csv& csv) {
  for (int sten : kStencils)
    for (double a : cfg.capsule_a) {
      Row base = Row::point("capsule_shear", "taylor_deformation", stencil_name(sten), "trt", a, 1.0);
      guarded(csv, base, [&](Row& r) { capsule_run(cfg, sten, a, 1, r); });
    }
}

// ---------------------------------------------------------------------------
// Multi-rate membranes: the capsule in shear above (φ2) with its model forces
// evaluated every N steps (LBIB_OPT_MEMBRANE_INTERVAL) — error against theory and
// cost per step for each N, and `hold` = |D(N) / D(1) − 1|, what the hold itself
// adds (N = 1 is the capsule_shear run of the same radius, bit for bit).
void sweep_hold(const Config& cfg, Csv& csv) {
  for (double a : cfg.capsule_a) {
    double D1 = NAN;
    for (int64_t n : cfg.hold_N) {
      Row base = Row::point("membrane_interval", "taylor_deformation", "phi2", "trt", a, 1.0);
      guarded(csv, base, [&](Row& r) {
        const double D = capsule_run(cfg, LBIB_STENCIL_PHI2, a, n, r);
        if (n == 1) D1 = D;
        r.params = Params()("N", double(n))("hold", std::fabs(D / D1 - 1.0)).str() + ";" + r.params;
      });
    }
  }
}

// ---------------------------------------------------------------------------
// Stability map (set-up of tests/validation/test_stability.cpp): the doubly
// periodic shear layer u_x = ±U tanh(80 (y − y0)) with a 5 % transverse
// perturbation on N × N × 1, for each collision over (τ, U). Guards every 10
// steps, no rollback copy; record whether LBIB_EUNSTABLE tripped, at which step
// and what tripped.


void sweep_stability(const Config& cfg, Csv& csv) {
  const int64_t N = cfg.stab_N;
  for (int coll : kCollisions)
    for (double tau : cfg.stab_tau)
      for (double U : cfg.stab_U) {
        Row base = Row::point("stability_map", "shear_layer", "none", collision_name(coll), double(N), tau);
        base.params = Params()("U", U)("Re", U * double(N) / ((tau - 0.5) / 3.0))(
                          "max_steps", double(cfg.stab_steps))
                          .str();
        guarded(csv, base, [&](Row& r) {
          Sim s(N, N, 1, cfg.threads);
          r.cells = s.cells();
          if (!set_collision(s, coll)) {
            r.status = "unavailable";
            return;
          }
          CALL(lbib_sim_set_real(s, LBIB_OPT_TAU, tau));
          CALL(lbib_sim_set_int(s, LBIB_OPT_GUARD_INTERVAL, 10));
          CALL(lbib_sim_set_int(s, LBIB_OPT_GUARD_ROLLBACK, 0));
          std::vector<double> u(size_t(3 * N * N), 0.0);
          for (int64_t y = 0; y < N; ++y)
            for (int64_t x = 0; x < N; ++x) {
              const double Y = double(y) / double(N);
              const size_t c = size_t(x + N * y);
              u[3 * c] = U * (Y < 0.5 ? std::tanh(80 * (Y - 0.25)) : std::tanh(80 * (0.75 - Y)));
              u[3 * c + 1] = 0.05 * U * std::sin(2 * kPi * (double(x) / double(N) + 0.25));
            }
          CALL(lbib_sim_set_field(s, LBIB_FIELD_VELOCITY, u.data(), 3 * N * N));
          Stepper t;
          const int32_t st = t.step(s, cfg.stab_steps);
          r.timing(t, s.cells());
          if (st == LBIB_EUNSTABLE) {
            mark_tripped(r, t);
            return;
          }
          check(st, "lbib_sim_step");
          double mach = 0;
          CALL(lbib_sim_get_real(s, LBIB_REPORT_MAX_MACH, &mach));
          r.value = mach;
          r.detail = "max Mach at the end " + num(mach);
          r.status = "stable";
        });
      }
}

// ---------------------------------------------------------------------------
// Membrane stiffness against the time step (set-up of test_stability's
// MembraneTooStiffForTheTimeStep): a Skalak icosphere (a = 4.4, κα = κS) started
// as the ellipsoid 4.6 × 4.4 × 4.4 in a 20³ periodic box at rest, over (κS, τ) for
// `mem_steps` steps with the default guards, per (stencil, subdivisions) variant.
// Mapping to physical units: at fixed Δx, ρ, ν and κS, the lattice κS is
// κS Δt²/(ρ Δx³) and τ − ½ = 3 ν Δt/Δx², so a smaller Δt moves a point down and
// left along κS ∝ (τ − ½)². Two candidate stability numbers: the viscous one,
// κS Δt/(μ Δx) = κS/ν in lattice units (lines κS ∝ τ − ½), and the inertial one,
// κS Δt²/(ρ Δx³) = the lattice κS itself (horizontal lines). The map says which
// one bounds the explicit node update. v1 = largest node speed after the first
// step (tells a fast-but-stable relaxation from a growing mode).

void sweep_membrane(const Config& cfg, Csv& csv) {
  const double c[3] = {10, 10, 10}, axes[3] = {4.6, 4.4, 4.4};
  for (const auto& [sten, k] : cfg.mem_variants) {
    std::vector<double> x0;
    int64_t nv = 0;
    {
      Sim shape(20, 20, 20, 1);
      int32_t e = 0;
      CALL(lbib_mesh_add_ellipsoid(shape, c, axes, k, &e));
      CALL(lbib_mesh_get_size(shape, e, &nv, nullptr));
      x0.resize(size_t(3 * nv));
      CALL(lbib_mesh_copy_positions(shape, e, x0.data(), 3 * nv));
    }
    for (double tau : cfg.mem_tau)
      for (double ks : cfg.mem_ks) {
        Row base = Row::point("membrane_stiffness", "capsule_at_rest", stencil_name(sten), "trt", 4.4, tau);
        const double nu = (tau - 0.5) / 3.0;
        base.params = Params()("ks", ks)("ks_over_nu", ks / nu)("subdivisions", double(k))(
                          "nodes", double(nv))("max_steps", double(cfg.mem_steps))
                          .str();
        guarded(csv, base, [&](Row& r) {
          Sim s(20, 20, 20, cfg.threads);
          r.cells = s.cells();
          CALL(lbib_sim_set_real(s, LBIB_OPT_TAU, tau));
          CALL(lbib_sim_set_int(s, LBIB_OPT_STENCIL, sten));
          int32_t id = 0;
          CALL(lbib_mesh_add_sphere(s, c, 4.4, k, &id));
          CALL(lbib_mesh_set_positions(s, id, x0.data(), 3 * nv));
          CALL(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_SKALAK));
          CALL(lbib_mesh_set_real(s, id, LBIB_MESH_KS, ks));
          CALL(lbib_mesh_set_real(s, id, LBIB_MESH_KALPHA, ks));
          CALL(lbib_sim_set_int(s, LBIB_OPT_GUARD_ROLLBACK, 0));
          double D0 = 0, edge = 0, v1 = NAN;
          CALL(lbib_mesh_get_real(s, id, LBIB_MESH_TAYLOR_D, &D0));
          CALL(lbib_mesh_get_real(s, id, LBIB_MESH_EDGE_MEAN, &edge));
          Stepper t;
          int32_t st = t.step(s, 1);
          if (st == LBIB_OK) {
            CALL(lbib_sim_get_real(s, LBIB_REPORT_MAX_NODE_SPEED, &v1));
            st = t.step(s, cfg.mem_steps - 1);
          }
          r.timing(t, s.cells());
          r.params = base.params + Params()("edge", edge)("v1", v1).str().insert(0, ";");
          if (st == LBIB_EUNSTABLE) {
            mark_tripped(r, t);
            return;
          }
          check(st, "lbib_sim_step");
          double D = 0;
          CALL(lbib_mesh_get_real(s, id, LBIB_MESH_TAYLOR_D, &D));
          r.value = D / D0;  // how far the deformation relaxed
          r.detail = "D/D0 at the end " + num(D / D0);
          r.status = "stable";
        });
      }
  }
}

// ---------------------------------------------------------------------------

struct Sweep {
  const char* name;
  void (*run)(const Config&, Csv&);
};

const Sweep kSweeps[] = {
    {"taylor_green", sweep_taylor_green}, {"poiseuille", sweep_poiseuille},
    {"sphere_drag", sweep_sphere},        {"capsule_shear", sweep_capsule},
    {"stability_map", sweep_stability},   {"membrane_stiffness", sweep_membrane},
    {"membrane_interval", sweep_hold},
};

int usage(const char* argv0) {
  std::fprintf(stderr,
               "usage: %s (--reduced | --medium | --full) OUTDIR [--threads N] [--only name,name]\n"
               "sweeps: taylor_green poiseuille sphere_drag capsule_shear stability_map "
               "membrane_stiffness membrane_interval\n",
               argv0);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string mode, out;
  int threads = 1;
  std::set<std::string> only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reduced" || a == "--medium" || a == "--full") {
      mode = a.substr(2);
      if (i + 1 >= argc) return usage(argv[0]);
      out = argv[++i];
    } else if (a == "--threads" && i + 1 < argc) {
      // (a count >= 1 in full: "abc" or 0 would silently mean OpenMP's default of all cores)
      char* end = nullptr;
      const long t = std::strtol(argv[++i], &end, 10);
      if (end == argv[i] || *end != '\0' || t < 1 || t > 4096) return usage(argv[0]);
      threads = int(t);
    } else if (a == "--only" && i + 1 < argc) {
      std::stringstream ss(argv[++i]);
      std::string item;
      while (std::getline(ss, item, ',')) only.insert(item);
    } else {
      return usage(argv[0]);
    }
  }
  if (mode.empty() || out.empty()) return usage(argv[0]);
  for (const auto& name : only) {
    bool known = false;
    for (const Sweep& s : kSweeps) known = known || name == s.name;
    if (!known) {
      std::fprintf(stderr, "unknown sweep '%s'\n", name.c_str());
      return usage(argv[0]);
    }
  }
  {
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) {
      std::fprintf(stderr, "cannot create %s: %s\n", out.c_str(), ec.message().c_str());
      return 1;
    }
  }
  const Config cfg = make_config(mode, threads);
  std::printf("lbib_sweep %s (%s), %s mode, %d thread(s) per simulation, output %s\n",
              lbib_version_string(), "C ABI", mode.c_str(), threads, out.c_str());
  int failed = 0;
  const double t0 = now();
  for (const Sweep& sw : kSweeps) {
    if (!only.empty() && !only.count(sw.name)) continue;
    const double ts = now();
    std::printf("== %s\n", sw.name);
    try {
      Csv csv(out, sw.name);
      sw.run(cfg, csv);
      failed += csv.failed();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", sw.name, e.what());
      ++failed;
    }
    std::printf("   %s took %.1f s\n", sw.name, now() - ts);
  }
  std::printf("lbib_sweep: done in %.1f s, %d failed run(s)\n", now() - t0, failed);
  return failed ? 1 : 0;
}
