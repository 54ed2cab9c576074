// The optimised fluid step (fluid.cpp: AA pattern, rows vectorised along x) against
// the reference kernel (reference.cpp: two sets, push, one cell at a time). The
// optimised collision regroups the arithmetic (pair sums and differences, folded
// TRT coefficients, fused multiply-adds; MRT as TRT plus rank-one corrections
// against the reference's full moment matrix), so they agree to round-off: a few
// units in the last place of the O(w) populations, after several steps. Every
// boundary kind, solids, force fields, both precisions, odd and even step counts
// (both AA parities), one and two threads.
#include <gtest/gtest.h>
#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "fluid/d3q19.hpp"
#include "fluid/fluid.hpp"
#include "fluid/memory.hpp"
#include "fluid/reference.hpp"

namespace {

using namespace lbib::fluid;

struct Scene {
  Grid grid;
  std::array<FaceBc, 6> faces{};
  double solid_fraction = 0.0;
  bool field = false;  // force field instead of a uniform body force
  std::string name;
};

FaceBc wall() { return {BcKind::Wall, {0, 0, 0}}; }
FaceBc moving(double a, double b, double c) { return {BcKind::MovingWall, {a, b, c}}; }

std::vector<Scene> scenes() {
  std::vector<Scene> s;
  s.push_back({{7, 6, 5}, {}, 0.0, false, "periodic"});
  s.push_back({{7, 6, 5}, {}, 0.0, true, "periodic-field"});
  {
    Scene c{{9, 6, 4}, {}, 0.0, false, "y-walls-moving"};
    c.faces[2] = wall();
    c.faces[3] = moving(0.05, 0, -0.02);
    s.push_back(c);
  }
  {
    Scene c{{6, 5, 7}, {}, 0.0, true, "x-moving-z-wall"};
    c.faces[0] = moving(0, 0.03, 0.01);
    c.faces[1] = wall();
    c.faces[4] = wall();
    c.faces[5] = moving(0.02, -0.04, 0);
    s.push_back(c);
  }
  {
    Scene c{{8, 7, 6}, {}, 0.2, true, "solids-walls"};
    c.faces[2] = wall();
    c.faces[3] = moving(0.04, 0, 0.02);
    c.faces[4] = wall();
    c.faces[5] = wall();
    s.push_back(c);
  }
  s.push_back({{8, 7, 6}, {}, 0.3, false, "solids-periodic"});
  // Thin periodic axes: the row's end cells are each other's neighbours, or their own.
  s.push_back({{1, 5, 3}, {}, 0.0, false, "nx1"});
  s.push_back({{2, 3, 4}, {}, 0.1, true, "nx2"});
  {
    Scene c{{2, 6, 1}, {}, 0.0, false, "channel-nz1"};
    c.faces[2] = wall();
    c.faces[3] = moving(0.05, 0, 0);
    s.push_back(c);
  }
  // x walls on thin rows (the rows away from the y and z faces take the step's
  // table of the x walls' links): one cell between two moving x faces, and two cells
  // with solids (some rows wholly solid, some end cells solid).
  {
    Scene c{{1, 4, 4}, {}, 0.0, true, "x-moving-nx1"};
    c.faces[0] = moving(0, 0.02, 0);
    c.faces[1] = moving(0, 0, -0.03);
    s.push_back(c);
  }
  {
    Scene c{{2, 5, 5}, {}, 0.2, true, "x-walls-nx2"};
    c.faces[0] = moving(0, 0.03, 0.01);
    c.faces[1] = wall();
    s.push_back(c);
  }
  {
    Scene c{{1, 4, 3}, {}, 0.0, false, "all-walls-nx1"};
    for (int f = 0; f < 6; ++f) c.faces[size_t(f)] = f == 3 ? moving(0.03, 0, 0.01) : wall();
    c.faces[1] = wall();
    s.push_back(c);
  }
  // Big enough for the parallel path (>= 16384 cells).
  {
    Scene c{{32, 24, 24}, {}, 0.05, true, "parallel"};
    c.faces[4] = wall();
    c.faces[5] = moving(0.03, 0.01, 0);
    s.push_back(c);
  }
  // Walls normal to x, whose links keep their values apart between steps, with
  // solids next to them, on the parallel path.
  {
    Scene c{{32, 24, 24}, {}, 0.05, true, "parallel-x-walls"};
    c.faces[0] = wall();
    c.faces[1] = moving(0, 0.02, -0.01);
    s.push_back(c);
  }
  // A closed box on the parallel path: the x walls' links at the box's edges and
  // corners (where they meet y and z walls, one of them moving too).
  {
    Scene c{{32, 24, 24}, {}, 0.05, true, "parallel-closed-box"};
    for (int f = 0; f < 6; ++f) c.faces[size_t(f)] = wall();
    c.faces[0] = moving(0, 0.02, -0.01);
    c.faces[5] = moving(0.03, 0, 0);
    s.push_back(c);
  }
  return s;
}

Relaxation relaxation(Collision c, double tau) {
  Relaxation r;
  r.collision = c;
  r.tau = tau;
  r.magic = 0.21;
  if (c == Collision::MRT) r.mrt.s_q = 1.1;  // differ from every TRT rate
  return r;
}

template <class Real>
struct Pair {
  Fluid<Real> opt;
  ReferenceFluid<Real> ref;
  std::vector<double> force;
  double body[3] = {2e-4, -1e-4, 3e-5};

  explicit Pair(const Scene& s, unsigned seed) : opt(s.grid), ref(s.grid) {
    opt.set_faces(s.faces);
    ref.set_faces(s.faces);
    const int64_t n = s.grid.cells();
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    std::vector<uint8_t> mask(static_cast<size_t>(n), 0);
    for (auto& m : mask) m = uni(rng) < s.solid_fraction ? 1 : 0;
    opt.set_solid(mask);
    ref.set_solid(mask);
    std::vector<double> rho(static_cast<size_t>(n)), u(static_cast<size_t>(3 * n));
    for (auto& v : rho) v = 0.97 + 0.06 * uni(rng);
    for (auto& v : u) v = 0.08 * (uni(rng) - 0.5);
    opt.init_equilibrium(rho.data(), u.data(), nullptr);
    // Off-equilibrium parts, so that every moment relaxes; at parity 0 both kernels
    // keep populations at the same places.
    auto& f = opt.populations();
    const int64_t G = s.grid.ghost_cells();
    for (int64_t c = 0; c < n; ++c) {
      if (mask[size_t(c)]) continue;
      const int64_t z = c / (s.grid.nx * s.grid.ny), y = (c / s.grid.nx) % s.grid.ny, x = c % s.grid.nx;
      for (int q = 0; q < d3q19::Q; ++q)
        f[size_t(q * G + s.grid.gcell(x, y, z))] += Real(2e-3 * d3q19::w[q] * (uni(rng) - 0.5));
    }
    ref.populations() = f;
    if (s.field) {
      force.resize(size_t(3 * n));
      for (auto& v : force) v = 4e-4 * (uni(rng) - 0.5);
    }
  }

  void step(const Relaxation& r, int threads) {
    const double* F = force.empty() ? nullptr : force.data();
    ASSERT_EQ(opt.step(r, F, body, threads), -1);
    ASSERT_EQ(ref.step(r, F, body), -1);
  }

  // Largest |difference| of the populations of the fluid cells.
  double max_diff(bool& exact) const {
    double d = 0;
    exact = true;
    for (int64_t c = 0; c < opt.grid().cells(); ++c) {
      if (!opt.is_fluid(c)) continue;
      for (int q = 0; q < d3q19::Q; ++q) {
        const Real a = opt.population(c, q), b = ref.population(c, q);
        if (!(a == b)) exact = false;
        d = std::max(d, std::fabs(double(a) - double(b)));
      }
    }
    return d;
  }
};

template <class Real>
void compare(Collision c, double tol) {
  for (const Scene& s : scenes()) {
    for (int steps : {1, 2, 7}) {
      for (int threads : {1, 2}) {
        if (threads == 2 && s.grid.cells() < 16384) continue;
        Pair<Real> p(s, 1234u + unsigned(steps));
        const Relaxation r = relaxation(c, 0.62);
        for (int k = 0; k < steps; ++k) {
          p.step(r, threads);
          if (::testing::Test::HasFatalFailure()) return;
        }
        bool exact = false;
        const double d = p.max_diff(exact);
        const std::string what = s.name + ", " + std::to_string(steps) + " steps, " + std::to_string(threads) + " threads";
        EXPECT_LE(d, tol) << what;
        // Density and velocity (half-force shift) of every fluid cell against the
        // reference's: the sums run in other orders (a tree against a chain, and one
        // division against three), so the bound is the summation error of 19 terms
        // each way, 2 γ_18 Σ|f|, plus what the populations differ by (d each), over ρ,
        // plus the roundings of the quotient.
        {
          const double eps = std::numeric_limits<double>::epsilon(), g18 = 18 * eps / (1 - 18 * eps);
          double worst = 0;
          for (int64_t c = 0; c < p.opt.grid().cells(); ++c) {
            if (!p.opt.is_fluid(c)) continue;
            const double* F = p.force.empty() ? p.body : &p.force[size_t(3 * c)];
            double r1, u1[3], r2, u2[3], fa = 0;
            p.opt.moments(c, F, r1, u1);
            p.ref.moments(c, F, r2, u2);
            for (int q = 0; q < d3q19::Q; ++q) fa += std::fabs(double(p.ref.population(c, q)));
            const double dm = 2 * g18 * fa + d3q19::Q * d;
            worst = std::max(worst, std::fabs(r1 - r2) / dm);
            for (int a = 0; a < 3; ++a)
              worst = std::max(worst, std::fabs(u1[a] - u2[a]) / (dm / r2 + 4 * eps * std::fabs(u2[a])));
          }
          EXPECT_LE(worst, 1.0) << what << ": moments beyond their round-off bound";
        }
        EXPECT_EQ(p.opt.parity(), steps & 1);
        double m1, p1[3], m2, p2[3];
        p.opt.totals(m1, p1);
        p.ref.totals(m2, p2);
        EXPECT_NEAR(m1, m2, (sizeof(Real) == 4 ? 1e-7 : 1e-12) * m2) << what;
      }
    }
  }
}

// Double: the populations are O(w) ≤ 1/3, ε w ~ 1e-16 (the reference's MRT also
// rebuilds the equilibrium unshifted, w ρ (1 + ...) − w). Float: ε w ~ 3e-8; the
// reference's MRT runs in double.
TEST(FluidKernels, BgkDoubleMatchesTheReference) { compare<double>(Collision::BGK, 1e-15); }
TEST(FluidKernels, TrtDoubleMatchesTheReference) { compare<double>(Collision::TRT, 1e-15); }
TEST(FluidKernels, TrtFloatMatchesTheReference) { compare<float>(Collision::TRT, 2.5e-7); }
TEST(FluidKernels, BgkFloatMatchesTheReference) { compare<float>(Collision::BGK, 2.5e-7); }
TEST(FluidKernels, MrtDoubleMatchesTheMomentMatrix) { compare<double>(Collision::MRT, 1e-15); }
TEST(FluidKernels, MrtFloatMatchesTheMomentMatrix) { compare<float>(Collision::MRT, 2.5e-7); }

// A state whose density is bad is refused before anything is written, as the
// reference does, and reports the same cell; a good state after it steps normally.
template <class Real>
void refusal() {
  Scene s{{9, 5, 4}, {}, 0.0, false, "refusal"};
  s.faces[2] = wall();
  s.faces[3] = wall();
  Pair<Real> p(s, 7u);
  const Relaxation r = relaxation(Collision::TRT, 0.8);
  p.step(r, 1);  // parity 1
  const int64_t bad = 3 + 9 * (2 + 5 * 1);
  // A density that collapses: the reference sees it only when it reads it.
  auto& f = p.opt.populations();
  auto& g = p.ref.populations();
  // Both keep population 0 (rest) of a cell in slot (0, x) at any parity.
  const int64_t G = s.grid.ghost_cells();
  const size_t rest = size_t(0 * G + s.grid.gcell(3, 2, 1));
  f[rest] = Real(-1.5);
  g[rest] = Real(-1.5);
  const std::vector<Real> before = f;
  EXPECT_EQ(p.ref.step(r, nullptr, p.body), bad);
  EXPECT_EQ(p.opt.step(r, nullptr, p.body, 1), bad);
  EXPECT_EQ(p.opt.parity(), 1) << "a refused step does not turn the parity";
  EXPECT_TRUE(p.opt.populations() == before) << "a refused step writes nothing";
  // NaN likewise.
  f[rest] = std::numeric_limits<Real>::quiet_NaN();
  EXPECT_EQ(p.opt.step(r, nullptr, p.body, 1), bad);
}

TEST(FluidKernels, BadDensityIsRefusedBeforeWriting) {
  refusal<double>();
  refusal<float>();
}

// A step whose own result has a collapsed density: the step itself completes (its
// input was fine), the next one is refused and leaves that result in place, and
// the reference refuses the same step at the same cell. Periodic, and in a closed
// box at a cell next to its moving x wall, in a row away from the y and z faces
// (whose x-wall links keep their values apart between steps, copied by the step's
// table of them: the refused step leaves those too, and the state it keeps is the
// reference's).
// With solids (the rows then run in blocks of 32, their links after the block's
// kernels), the kick goes to the first fluid cell from c on.
void collapse(const Scene& s, int64_t c) {
  for (int threads : {1, 2}) {
    Pair<double> p(s, 99u);
    while (!p.opt.is_fluid(c)) ++c;
    for (int a = 0; a < 3; ++a) p.force[size_t(3 * c + a)] = 0.0;
    p.force[size_t(3 * c)] = 40.0;  // a wild kick: outgoing populations go strongly negative
    const Relaxation r = relaxation(Collision::TRT, 0.9);
    int64_t a = -1, b = -1;
    int k = 0;
    std::vector<double> before;
    int parity = 0;
    for (; k < 20 && a < 0; ++k) {
      before = p.opt.populations();
      parity = p.opt.parity();
      b = p.ref.step(r, p.force.data(), p.body);
      a = p.opt.step(r, p.force.data(), p.body, threads);
      ASSERT_EQ(a, b) << "step " << k;
    }
    ASSERT_GE(a, 0) << "the kick should break the density";
    EXPECT_TRUE(std::as_const(p.opt).populations() == before) << "the refused step writes nothing";
    EXPECT_EQ(p.opt.parity(), parity);
    bool exact = false;
    EXPECT_LT(p.max_diff(exact), 1e-12) << "both keep the last good state";
  }
}

TEST(FluidKernels, CollapseIsCaughtAtTheNextStep) {
  collapse(Scene{{8, 6, 5}, {}, 0.0, true, "collapse"}, 4 + 8 * (3 + 6 * 2));
  Scene box{{8, 6, 5}, {}, 0.0, true, "collapse-closed-box"};
  for (int f = 0; f < 6; ++f) box.faces[size_t(f)] = wall();
  box.faces[0] = moving(0, 0.03, 0.01);
  collapse(box, 0 + 8 * (2 + 6 * 2));
  // and at an edge (a row at the y min face: the x walls' per-link copies; the
  // collapse reaches the corner cell, which is reported)
  collapse(box, 0 + 8 * (0 + 6 * 1));
  // 48 rows: one block of 32 and one of 16; the kick in row 41, in the second
  collapse(Scene{{8, 6, 8}, {}, 0.15, true, "collapse-solids"}, 3 + 8 * (5 + 6 * 6));
}

// The step's own check of its input densities, the backstop behind the scan that a
// state written from outside gets first: with that scan skipped, a bad input
// density is still reported, at the cell the reference names, on 1 and 2 threads,
// in a periodic box and with solids (rows in blocks of 32; the bad cell in row 41,
// not the first row of its block, so every row's own flag counts).
TEST(FluidKernels, KernelBackstopNamesABadInputDensity) {
  const Scene scenes_[2] = {Scene{{8, 6, 5}, {}, 0.0, false, "backstop"},
                            Scene{{8, 6, 8}, {}, 0.15, false, "backstop-solids"}};
  const int64_t cells[2] = {4 + 8 * (3 + 6 * 2), 3 + 8 * (5 + 6 * 6)};
  for (int k = 0; k < 2; ++k)
    for (int threads : {1, 2}) {
      Pair<double> p(scenes_[k], 11u);
      const Relaxation r = relaxation(Collision::TRT, 0.8);
      p.step(r, threads);  // parity 1
      int64_t c = cells[k];
      while (!p.opt.is_fluid(c)) ++c;
      const Grid& g = scenes_[k].grid;
      const size_t rest =
          size_t(0 * g.ghost_cells() + g.gcell(c % g.nx, (c / g.nx) % g.ny, c / (g.nx * g.ny)));
      p.opt.populations()[rest] = -1.5;
      p.ref.populations()[rest] = -1.5;
      p.opt.trust_state_for_test();
      EXPECT_EQ(p.ref.step(r, nullptr, p.body), c);
      EXPECT_EQ(p.opt.step(r, nullptr, p.body, threads), c)
          << scenes_[k].name << ", " << threads << " threads";
    }
}

}  // namespace

namespace {

// Along a periodic x, the populations that cross the x seam sit in slots of the
// other end of a neighbour row. A population written there from outside between
// two steps (a checkpoint, a rollback, a host's new state) must be the one the
// next step reads: the step must give the bits of a fresh fluid holding the same
// state. (A kernel that kept copies of the seam's slots from its last step, as one
// tried here did, must drop them on any such write.)
TEST(FluidKernels, PopulationsWrittenFromOutsideCrossThePeriodicSeam) {
  const Grid g{9, 4, 3};
  Relaxation r;
  r.tau = 0.7;
  const double body[3] = {2e-5, -1e-5, 0};
  const int64_t G = g.ghost_cells();
  std::vector<double> u(static_cast<size_t>(3 * g.cells())), u2(u.size());
  for (size_t i = 0; i < u.size(); ++i) {
    u[i] = 0.02 * std::sin(0.9 * double(i));
    u2[i] = 0.03 * std::cos(0.4 * double(i));
  }
  for (int how = 0; how < 2; ++how) {
    Fluid<double> a(g);
    const Fluid<double>& ca = a;  // (reads through the non-const populations() count as writes)
    a.init_equilibrium(nullptr, u.data(), nullptr);
    ASSERT_EQ(a.step(r, nullptr, body, 1), -1);  // (parity 0)
    ASSERT_EQ(a.parity(), 1);
    if (how == 0) {
      // as a checkpoint load or a rollback does: the whole buffer, of which only
      // populations crossing the seam differ. Population q (c_x = +1) of the end
      // cell x = 0 of row (y, z) lies in slot (opp q, nx − 1) of row
      // (y − c_y, z − c_z), across the seam.
      std::vector<double> state(ca.populations());
      for (int q = 1; q < d3q19::Q; ++q) {
        if (d3q19::cx[q] != 1) continue;
        const int64_t y = 2, z = 1;
        state[size_t(d3q19::opposite(q) * G + g.gcell(g.nx - 1, y - d3q19::cy[q], z - d3q19::cz[q]))] += 1e-3 * q;
      }
      a.populations() = state;
    } else {
      a.init_equilibrium(nullptr, u2.data(), nullptr);  // a host sets a new state
    }
    Fluid<double> b(g);  // a fresh fluid holding the same state
    const Fluid<double>& cb = b;
    b.populations() = ca.populations();
    b.set_parity(a.parity());
    const std::vector<double> before(cb.populations());
    for (int s = 0; s < 3; ++s) {
      ASSERT_EQ(a.step(r, nullptr, body, 1), -1);
      ASSERT_EQ(b.step(r, nullptr, body, 1), -1);
    }
    EXPECT_TRUE(ca.populations() == cb.populations()) << "case " << how;
    EXPECT_FALSE(before == cb.populations());
    if (how == 0) {
      // The edited slots are read: the same steps without the edit differ.
      Fluid<double> c(g);
      c.init_equilibrium(nullptr, u.data(), nullptr);
      for (int s = 0; s < 4; ++s) ASSERT_EQ(c.step(r, nullptr, body, 1), -1);
      const Fluid<double>& cc = c;
      EXPECT_FALSE(cc.populations() == cb.populations());
    }
  }
}

// The raw populations and the parity are the whole lattice state: a copy of both
// into a fresh fluid (what a checkpoint does) continues bit for bit, at either
// parity; and there is one population set (memory per cell below two sets' worth).
TEST(FluidKernels, PopulationsAndParityAreTheState) {
  const Grid g{10, 7, 6};
  std::array<FaceBc, 6> faces{};
  faces[4] = {BcKind::Wall, {0, 0, 0}};
  faces[5] = {BcKind::MovingWall, {0.02, 0.01, 0}};
  for (int first : {4, 5}) {
    Fluid<double> a(g), b(g);
    a.set_faces(faces);
    b.set_faces(faces);
    std::vector<double> u(static_cast<size_t>(3 * g.cells()));
    for (size_t i = 0; i < u.size(); ++i) u[i] = 0.03 * std::sin(0.7 * double(i));
    a.init_equilibrium(nullptr, u.data(), nullptr);
    Relaxation r;
    r.collision = Collision::MRT;
    r.tau = 0.7;
    const double body[3] = {1e-5, 0, 0};
    for (int s = 0; s < first; ++s) ASSERT_EQ(a.step(r, nullptr, body, 1), -1);
    b.populations() = std::vector<double>(a.populations());  // a new buffer, as a checkpoint load gives
    b.set_parity(a.parity());
    for (int s = 0; s < 6; ++s) {
      ASSERT_EQ(a.step(r, nullptr, body, 1), -1);
      ASSERT_EQ(b.step(r, nullptr, body, 1), -1);
    }
    EXPECT_EQ(a.parity(), b.parity());
    EXPECT_TRUE(a.populations() == b.populations()) << "after " << first << " steps";
  }
  // One set of 19 values per cell plus the ghost layer and a few bytes of flags.
  const Fluid<double> big(Grid{64, 64, 64});
  EXPECT_LT(big.bytes_per_cell(), 1.15 * 19 * sizeof(double));
  EXPECT_LT(Fluid<float>(Grid{64, 64, 64}).bytes_per_cell(), 1.15 * 19 * sizeof(float) + 3);
}

// At walls normal to x the step keeps the values of the links into the wall apart
// from the populations between steps (fluid.hpp). The raw populations must still be
// the whole state in the natural layout: read (const) after any step they hold those
// values where the parity says, and written, those are what the next step reads.
TEST(FluidKernels, RawPopulationsHoldTheXWallValues) {
  const Grid g{9, 4, 3};
  std::array<FaceBc, 6> faces{};
  faces[0] = {BcKind::MovingWall, {0, 0.03, 0.01}};
  faces[1] = {BcKind::Wall, {0, 0, 0}};
  Relaxation r;
  r.tau = 0.7;
  const double body[3] = {2e-5, -1e-5, 1e-5};
  const int64_t G = g.ghost_cells();
  std::vector<double> u(static_cast<size_t>(3 * g.cells()));
  for (size_t i = 0; i < u.size(); ++i) u[i] = 0.02 * std::sin(0.9 * double(i));
  using d3q19::cx, d3q19::cy, d3q19::cz, d3q19::opposite;
  // The natural slots of the populations from the wall of end cell (x, y, z):
  // (q, x) at parity 0, the wall side (opp q, x − c_q) at parity 1.
  auto wall_slots = [&](int parity, int64_t x, int64_t y, int64_t z) {
    std::vector<size_t> at;
    for (int q = 1; q < d3q19::Q; ++q) {
      if (cx[q] != (x == 0 ? 1 : -1)) continue;
      const int o = opposite(q);
      at.push_back(size_t(parity == 0 ? q * G + g.gcell(x, y, z)
                                      : o * G + g.gcell(x + cx[o], y + cy[o], z + cz[o])));
    }
    return at;
  };
  for (int first : {1, 2}) {
    // a: edited as a whole, e: edited in place, h: faces, solids and parity set
    // again (to the same); c: none of that; b, d: fresh copies.
    Fluid<double> a(g), b(g), c(g), d(g), e(g), h(g);
    const Fluid<double>&ca = a, &cb = b, &cc = c, &cd = d, &ce = e, &ch = h;
    for (Fluid<double>* f : {&a, &b, &c, &d, &e, &h}) f->set_faces(faces);
    for (Fluid<double>* f : {&a, &c, &e, &h}) {
      f->init_equilibrium(nullptr, u.data(), nullptr);
      for (int k = 0; k < first; ++k) ASSERT_EQ(f->step(r, nullptr, body, 1), -1);
    }
    const int par = a.parity();
    // Read: a copy of the raw state continues bit for bit in a fresh fluid.
    b.populations() = std::vector<double>(ca.populations());
    b.set_parity(par);
    // Written: the populations from the wall of an end cell at each wall.
    std::vector<double> state(ca.populations());
    std::vector<size_t> edited = wall_slots(par, 0, 2, 1), other = wall_slots(par, g.nx - 1, 1, 2);
    edited.insert(edited.end(), other.begin(), other.end());
    for (size_t k = 0; k < edited.size(); ++k) state[edited[k]] += 1e-3 * double(k + 1);
    a.populations() = state;
    d.populations() = state;  // the edited state, fresh
    d.set_parity(par);
    {
      std::vector<double>& fe = e.populations();  // only those values, in place
      for (size_t k = 0; k < edited.size(); ++k) fe[edited[k]] += 1e-3 * double(k + 1);
    }
    h.set_faces(faces);
    h.set_solid(std::vector<uint8_t>(size_t(g.cells()), 0));
    h.set_parity(par);
    for (int k = 0; k < 3; ++k)
      for (Fluid<double>* f : {&a, &b, &c, &d, &e, &h}) ASSERT_EQ(f->step(r, nullptr, body, 1), -1);
    const std::string after = "after " + std::to_string(first) + " steps: ";
    EXPECT_TRUE(cb.populations() == cc.populations()) << after << "the copy continues";
    EXPECT_TRUE(ca.populations() == cd.populations()) << after << "the edit is the state";
    EXPECT_TRUE(ce.populations() == cd.populations()) << after << "the edit in place too";
    EXPECT_TRUE(ch.populations() == cc.populations())
        << after << "setting the same changes nothing";
    EXPECT_FALSE(ca.populations() == cc.populations()) << after << "the edit is read";
  }
}

}  // namespace

namespace {

// row_moments / macroscopic (the IBM's and the guards' vectorised moments) give
// exactly moments(): same arithmetic, same order, whatever the parity, walls,
// solids and the periodic row ends.
template <class Real>
void row_moments_match() {
  for (const Scene& s : scenes()) {
    for (int steps : {1, 2, 3}) {
      Pair<Real> p(s, 77u + unsigned(steps));
      const Relaxation r = relaxation(Collision::TRT, 0.7);
      for (int k = 0; k < steps; ++k) {
        p.step(r, 1);
        if (::testing::Test::HasFatalFailure()) return;
      }
      const Grid& g = s.grid;
      const int64_t n = g.cells();
      const double* F = p.force.empty() ? nullptr : p.force.data();
      std::vector<double> rho(static_cast<size_t>(n), -1.0), u(static_cast<size_t>(3 * n), -1.0);
      p.opt.macroscopic(F, p.body, rho.data(), u.data(), 2);
      std::vector<double> ur(static_cast<size_t>(3 * n), -1.0);
      for (int64_t z = 0; z < g.nz; ++z)
        for (int64_t y = 0; y < g.ny; ++y) {
          const int64_t row = y + g.ny * z;
          p.opt.row_moments(y, z, F ? F + 3 * g.nx * row : nullptr, p.body, nullptr, &ur[size_t(3 * g.nx * row)]);
        }
      // A part of each row only: those cells, and nothing else, written.
      std::vector<double> up(static_cast<size_t>(3 * n), -7.0);
      const int64_t lo = g.nx / 3, hi = g.nx - g.nx / 4;
      for (int64_t z = 0; z < g.nz; ++z)
        for (int64_t y = 0; y < g.ny; ++y) {
          const int64_t row = y + g.ny * z;
          p.opt.row_moments(y, z, F ? F + 3 * g.nx * row : nullptr, p.body, nullptr, &up[size_t(3 * g.nx * row)], lo,
                            hi);
        }
      int mismatches = 0;
      for (int64_t c = 0; c < n; ++c) {
        const int64_t x = c % g.nx;
        for (int a = 0; a < 3; ++a) {
          const double want = x >= lo && x < hi && p.opt.is_fluid(c) ? ur[size_t(3 * c + a)] : -7.0;
          mismatches += up[size_t(3 * c + a)] != want;
        }
      }
      for (int64_t c = 0; c < n; ++c) {
        double r0, u0[3];
        p.opt.moments(c, F ? F + 3 * c : p.body, r0, u0);
        if (!p.opt.is_fluid(c)) {
          mismatches += rho[size_t(c)] != 0.0;  // macroscopic: solid cells are 0
          continue;
        }
        mismatches += rho[size_t(c)] != r0;
        for (int a = 0; a < 3; ++a) mismatches += (u[size_t(3 * c + a)] != u0[a]) + (ur[size_t(3 * c + a)] != u0[a]);
      }
      EXPECT_EQ(mismatches, 0) << s.name << ", " << steps << " steps";
    }
  }
}

TEST(FluidKernels, RowMomentsEqualCellMomentsDouble) { row_moments_match<double>(); }
TEST(FluidKernels, RowMomentsEqualCellMomentsFloat) { row_moments_match<float>(); }

}  // namespace

namespace {

// A step with a PlaneHook is the step without one (bitwise), calls the hook once per
// plane, on slabs that tile the z axis, the planes inside a slab in increasing
// order; and what new_row_moments() (and new_row_moments_blocks() on its blocks)
// reads in the hook is row_moments() of the state after the step, for any number of
// threads (also more threads than planes).
struct RecordingHook final : PlaneHook {
  const Fluid<double>* fl = nullptr;
  const double* F = nullptr;
  const double* body = nullptr;
  std::vector<std::atomic<int>> calls;
  std::vector<int64_t> slab0, slab1, prev;  // per plane: the slab, and the plane called before on that slab
  std::vector<double> u, ublocks;  // new_row_moments() of every row; new_row_moments_blocks() of blocks(row)
  explicit RecordingHook(const Grid& g)
      : calls(size_t(g.nz)), slab0(size_t(g.nz), -1), slab1(size_t(g.nz), -1), prev(size_t(g.nz), -2),
        u(size_t(3 * g.cells()), -9.0), ublocks(size_t(3 * g.cells()), -9.0) {}
  // Blocks of 8 cells asked of new_row_moments_blocks: the first and the last block
  // of the row (its periodic end cells), and one or two runs in between by row.
  static uint64_t blocks(const Grid& g, int64_t row) {
    const int last = std::min(63, int((g.nx - 1) >> 3));  // (a mask holds 64 blocks)
    uint64_t b = 1u | (uint64_t(1) << last);
    if (row % 3 != 0) b |= uint64_t(0x6) << (row % 4);
    return b & ((last >= 63 ? ~uint64_t(0) : (uint64_t(1) << (last + 1)) - 1));
  }
  std::vector<int64_t> last_inside = std::vector<int64_t>(64, -1);  // per slab start
  // Event order: a counter stamped on every call.
  std::atomic<int> seq{0};
  std::atomic<int> teams{0};
  int team_seq = -1, team_n = 0;
  std::vector<int> begin_seq = std::vector<int>(64, -1), before_seq = std::vector<int>(64, -1),
                   plane_seq = std::vector<int>(64, -1);
  std::vector<std::atomic<int>> befores = std::vector<std::atomic<int>>(64);
  void team(int n) override {
    ++teams;
    team_seq = seq++;
    team_n = n;
  }
  // An uneven split of the planes (n + 1 cuts) for a team of n = cuts.size() − 1;
  // empty: the default even split.
  std::vector<int64_t> cuts;
  void slab(int t, int n, int64_t nz, int64_t& z0, int64_t& z1) override {
    if (cuts.size() == size_t(n) + 1) {
      z0 = cuts[size_t(t)];
      z1 = cuts[size_t(t) + 1];
    } else {
      PlaneHook::slab(t, n, nz, z0, z1);
    }
  }
  // timed(): per plane, how often and by which thread, after its before(); times >= 0.
  std::vector<std::atomic<int>> timeds = std::vector<std::atomic<int>>(64);
  std::vector<int> timed_by = std::vector<int>(64, -1), timed_seq = std::vector<int>(64, -1);
  std::atomic<int> bad_seconds{0};
  // began(): per thread, how often, and its sequence number.
  std::vector<std::atomic<int>> begans = std::vector<std::atomic<int>>(8);
  std::vector<int> began_seq = std::vector<int>(8, -1);
  void began(int t, int, double seconds) override {
    ++begans[size_t(t)];
    began_seq[size_t(t)] = seq++;
    if (!(seconds >= 0.0)) ++bad_seconds;
  }
  void timed(int t, int, int64_t z, double seconds) override {
    ++timeds[size_t(z)];
    timed_by[size_t(z)] = t;
    timed_seq[size_t(z)] = seq++;
    if (!(seconds >= 0.0)) ++bad_seconds;
  }
  void begin(int64_t z0, int64_t) override { begin_seq[size_t(z0)] = seq++; }
  // before(z) writes the force rows of plane z into `late` (from F): the step
  // reads them when it steps plane z, so the hooked step equals the plain one only
  // if before(z) comes first.
  double* late = nullptr;
  void before(int64_t z, int64_t, int64_t) override {
    ++befores[size_t(z)];
    before_seq[size_t(z)] = seq++;
    if (late) {
      const Grid& g = fl->grid();
      const int64_t n = 3 * g.nx * g.ny;
      std::copy(F + n * z, F + n * (z + 1), late + n * z);
    }
  }
  void plane(int64_t z, int64_t z0, int64_t z1) override {
    const Grid& g = fl->grid();
    plane_seq[size_t(z)] = seq++;
    ++calls[size_t(z)];
    slab0[size_t(z)] = z0;
    slab1[size_t(z)] = z1;
    if (z > z0 && z < z1 - 1) {
      prev[size_t(z)] = last_inside[size_t(z0)];
      last_inside[size_t(z0)] = z;
    }
    for (int64_t y = 0; y < g.ny; ++y) {
      const int64_t row = y + g.ny * z;
      fl->new_row_moments(y, z, F ? F + 3 * g.nx * row : nullptr, body, nullptr, &u[size_t(3 * g.nx * row)]);
      fl->new_row_moments_blocks(y, z, F ? F + 3 * g.nx * row : nullptr, body, &ublocks[size_t(3 * g.nx * row)],
                                 blocks(g, row), 3);
    }
  }
};

TEST(FluidKernels, PlaneHookSeesEachFinalPlaneOnce) {
  std::vector<Scene> all = scenes();
  // Parallel with slabs of one or two planes (periodic, and walled in z).
  all.push_back({{80, 64, 4}, {}, 0.0, true, "parallel-thin-periodic"});
  {
    Scene c{{64, 64, 5}, {}, 0.02, true, "parallel-thin-walls"};
    c.faces[4] = wall();
    c.faces[5] = moving(0.02, 0, 0);
    all.push_back(c);
  }
  int uneven_runs = 0;  // steps that ran with the uneven split (a team of the size asked)
  for (const Scene& s : all) {
    for (int threads : {1, 2, 3, 4})
     for (bool uneven : {false, true}) {
      if (uneven && threads == 1) continue;
      Pair<double> p(s, 91u + unsigned(threads));
      const Relaxation r = relaxation(Collision::TRT, 0.8);
      const double* F = p.force.empty() ? nullptr : p.force.data();
      const Grid& g = s.grid;
      for (int k = 0; k < 2; ++k) {  // both parities
        Fluid<double> plain = p.opt;
        RecordingHook h(g);
        if (uneven) {
          // Slabs growing with the thread, the first of one plane (some empty in the
          // thin boxes); at the second step the same mirrored, largest first.
          const int64_t n = threads, nz = g.nz;
          std::vector<int64_t> c(size_t(n) + 1);
          for (int64_t t = 0; t <= n; ++t) c[size_t(t)] = t * t * nz / (n * n);
          c[1] = std::max<int64_t>(c[1], 1);
          for (int64_t t = 1; t <= n; ++t) c[size_t(t)] = std::min(nz, std::max(c[size_t(t)], c[size_t(t - 1)]));
          h.cuts = c;
          if (k == 1)
            for (int64_t t = 0; t <= n; ++t) h.cuts[size_t(t)] = nz - c[size_t(n - t)];
        }
        h.fl = &p.opt;
        h.F = F;
        h.body = p.body;
        std::vector<double> late(p.force.size(), 0.0);
        if (F) h.late = late.data();
        ASSERT_EQ(p.opt.step(r, F ? late.data() : nullptr, p.body, threads, &h), -1);
        ASSERT_EQ(plain.step(r, F, p.body, threads), -1);
        ASSERT_EQ(p.opt.populations(), plain.populations()) << s.name << ", threads " << threads;
        int bad = 0;
        for (int64_t z = 0; z < g.nz; ++z) {
          bad += h.calls[size_t(z)] != 1;
          // The slabs tile [0, nz): a plane's slab holds it; consecutive slabs meet.
          bad += !(h.slab0[size_t(z)] <= z && z < h.slab1[size_t(z)]);
          if (z > 0) bad += h.slab0[size_t(z)] != h.slab0[size_t(z - 1)] && h.slab0[size_t(z)] != h.slab1[size_t(z - 1)];
          // Inside a slab: in order, each right after the one below.
          if (z > h.slab0[size_t(z)] && z < h.slab1[size_t(z)] - 1)
            bad += h.prev[size_t(z)] != (z - 1 > h.slab0[size_t(z)] ? z - 1 : -1);
        }
        EXPECT_EQ(bad, 0) << s.name << ", threads " << threads;
        // team() once; begin() of a slab before its first before(); each
        // plane's before() once, in order within the slab, and before the plane
        // below it is told final (which needs this plane stepped).
        int order = 0;
        order += h.teams != 1 || h.team_seq < 0 || h.team_n < 1 || h.team_n > threads;
        for (int64_t z = 0; z < g.nz; ++z) {
          const int64_t z0 = h.slab0[size_t(z)];
          order += h.befores[size_t(z)] != 1;
          order += !(h.begin_seq[size_t(z0)] >= 0 && h.begin_seq[size_t(z0)] < h.before_seq[size_t(z)]);
          if (z > z0) order += !(h.before_seq[size_t(z - 1)] < h.before_seq[size_t(z)]);
          if (z > z0 + 1 && z < h.slab1[size_t(z)]) order += !(h.before_seq[size_t(z)] < h.plane_seq[size_t(z - 1)]);
          order += !(h.before_seq[size_t(z)] < h.plane_seq[size_t(z)]);
        }
        EXPECT_EQ(order, 0) << s.name << ", threads " << threads;
        // timed() once per plane, after its before(), by the thread whose slab holds
        // it, in plane order within a slab; began() once by each thread with planes,
        // before its first plane; times >= 0.
        int timed = 0;
        std::vector<int64_t> owner_cut(size_t(h.team_n) + 1);
        for (int t = 0; t <= h.team_n; ++t)
          owner_cut[size_t(t)] = h.cuts.size() == size_t(h.team_n) + 1 ? h.cuts[size_t(t)] : int64_t(t) * g.nz / h.team_n;
        for (int t = 0; t < h.team_n; ++t) {
          const bool has = owner_cut[size_t(t) + 1] > owner_cut[size_t(t)];
          timed += h.begans[size_t(t)] != (has ? 1 : 0);
          for (int64_t z = owner_cut[size_t(t)]; z < owner_cut[size_t(t) + 1]; ++z) {
            timed += h.timed_by[size_t(z)] != t;
            if (z == owner_cut[size_t(t)]) timed += !(h.began_seq[size_t(t)] < h.before_seq[size_t(z)]);
          }
        }
        for (int64_t z = 0; z < g.nz; ++z) {
          timed += h.timeds[size_t(z)] != 1;
          timed += !(h.before_seq[size_t(z)] < h.timed_seq[size_t(z)]);
          if (z > h.slab0[size_t(z)]) timed += !(h.timed_seq[size_t(z - 1)] < h.before_seq[size_t(z)]);
        }
        EXPECT_EQ(timed + h.bad_seconds, 0) << s.name << ", threads " << threads;
        if (uneven && h.team_n == threads) {
          // Each plane was stepped in the slab asked for.
          ++uneven_runs;
          int moved = 0;
          for (int t = 0; t < threads; ++t)
            for (int64_t z = h.cuts[size_t(t)]; z < h.cuts[size_t(t) + 1]; ++z)
              moved += h.slab0[size_t(z)] != h.cuts[size_t(t)] || h.slab1[size_t(z)] != h.cuts[size_t(t) + 1];
          EXPECT_EQ(moved, 0) << s.name << ", threads " << threads;
        }
        int mismatches = 0;
        std::vector<double> after(size_t(3 * g.nx), 0.0);
        for (int64_t z = 0; z < g.nz; ++z)
          for (int64_t y = 0; y < g.ny; ++y) {
            const int64_t row = y + g.ny * z;
            std::fill(after.begin(), after.end(), -9.0);
            p.opt.row_moments(y, z, F ? F + 3 * g.nx * row : nullptr, p.body, nullptr, after.data());
            for (int64_t i = 0; i < 3 * g.nx; ++i) mismatches += h.u[size_t(3 * g.nx * row + i)] != after[size_t(i)];
            // new_row_moments_blocks: the same values on the cells of its blocks
            // (end cells included), nothing elsewhere.
            const uint64_t b = RecordingHook::blocks(g, row);
            for (int64_t x = 0; x < g.nx; ++x)
              for (int a = 0; a < 3; ++a) {
                const double got = h.ublocks[size_t(3 * (g.nx * row + x) + a)];
                mismatches += ((b >> (x >> 3)) & 1) ? got != after[size_t(3 * x + a)] : got != -9.0;
              }
          }
        EXPECT_EQ(mismatches, 0) << s.name << ", threads " << threads << ", step " << k;
      }
    }
  }
  // The uneven splits did run (in the boxes large enough for a parallel step).
#ifdef _OPENMP
  EXPECT_GT(uneven_runs, 0);
#endif
}

}  // namespace

#if defined(__linux__) && defined(MADV_HUGEPAGE)
namespace {

// advise_huge_pages releases the pages of the 2 MiB-aligned part of its range
// before advising it (memory a host's allocator recycles keeps its small pages
// otherwise, docs/performance.md): those pages are no longer resident afterwards
// and read as zero, while the pages around that part keep what they held. Checked
// with mincore(), whatever the machine's huge-page mode.
TEST(FluidMemory, AdviceReleasesTheAlignedPartFirst) {
  const size_t huge = size_t(2) << 20, page = size_t(sysconf(_SC_PAGESIZE));
  const size_t len = 4 * huge;
  void* map = mmap(nullptr, len, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(map, MAP_FAILED);
  char* base = static_cast<char*>(map);
  std::memset(base, 7, len);  // every page resident and written
  // A block starting just past a 2 MiB boundary: its aligned part is the whole
  // 2 MiB pages inside it.
  char* lo = reinterpret_cast<char*>((reinterpret_cast<uintptr_t>(base) + huge - 1) & ~(uintptr_t(huge) - 1));
  char* p = lo + 3 * page;  // not aligned: the aligned part begins at lo + huge
  const size_t bytes = 2 * huge;
  lbib::fluid::advise_huge_pages(p, bytes);
  char* a0 = lo + huge;                     // first 2 MiB boundary inside [p, p + bytes)
  char* a1 = lo + 2 * huge;                 // last boundary at or below p + bytes
  std::vector<unsigned char> in((len + page - 1) / page);
  ASSERT_EQ(mincore(base, len, in.data()), 0);
  int resident_inside = 0, released_outside = 0;
  for (size_t k = 0; k < in.size(); ++k) {
    const char* q = base + k * page;
    const bool inside = q >= a0 && q < a1;
    if (inside) resident_inside += in[k] & 1;
    else released_outside += !(in[k] & 1);
  }
  EXPECT_EQ(resident_inside, 0);
  EXPECT_EQ(released_outside, 0);
  EXPECT_EQ(a0[0], 0);       // released: a fresh zero page
  EXPECT_EQ(a1[-1], 0);
  EXPECT_EQ(a0[-1], 7);      // the part before the aligned range keeps its bytes
  EXPECT_EQ(p[0], 7);
  EXPECT_EQ(a1[0], 7);       // and the part after it
  munmap(map, len);
}

}  // namespace
#endif
