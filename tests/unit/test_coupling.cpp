// Spreading (eq. 6.5) and interpolation (eq. 6.6) of lib/ibm/coupling.hpp:
// force and torque conservation, adjointness, exactness on constant and linear
// fields, periodic images, walls and solid cells, unsupported nodes, dispatch.
//
// Most checks compare against a brute-force reference that does not use
// Kernel<S>::first or node_stencil: for a node at p, the weight of cell X is
// Π_a w_a(X_a) with w_a(i) = Σ_{j ≡ i (mod n_a)} φ(p_a - j) on a periodic axis and
// φ(p_a - i) for 0 <= i < n_a on a wall axis, zero on solid cells, normalised to
// sum 1 over the cells kept (the unclipped weights already sum to 1 for all four
// stencils, so normalising always equals "renormalise only when something was
// dropped" up to round-off).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <type_traits>
#include <vector>

#include "ibm/coupling.hpp"
#include "ibm/stencil.hpp"

namespace {

using lbib::ibm::Domain;
using lbib::ibm::Kernel;
using lbib::ibm::NodeStencil;
using lbib::ibm::Stencil;

template <Stencil S>
using Tag = std::integral_constant<Stencil, S>;

// Calls f(Tag<S>{}) for each stencil, without going through dispatch (tested apart).
template <class F>
void for_each_stencil(F&& f) {
  f(Tag<Stencil::Phi2>{});
  f(Tag<Stencil::Phi3>{});
  f(Tag<Stencil::Phi4>{});
  f(Tag<Stencil::Phi4c>{});
}

const char* name(Stencil s) {
  switch (s) {
    case Stencil::Phi2: return "phi2";
    case Stencil::Phi3: return "phi3";
    case Stencil::Phi4: return "phi4";
    case Stencil::Phi4c: return "phi4c";
  }
  return "?";
}

constexpr double kRel = 1e-13;  // relative round-off allowance on sums over a box

// ---- boxes --------------------------------------------------------------------

struct Box {
  const char* label = "";
  Domain d;
  std::vector<uint8_t> mask;  // empty: no solid
  int64_t cells() const { return d.n[0] * d.n[1] * d.n[2]; }
  int64_t index(int64_t i, int64_t j, int64_t k) const { return i + d.n[0] * (j + d.n[1] * k); }
  bool solid(int64_t c) const { return !mask.empty() && mask[static_cast<size_t>(c)] != 0; }
  void coords(int64_t c, double X[3]) const {
    X[0] = static_cast<double>(c % d.n[0]);
    X[1] = static_cast<double>((c / d.n[0]) % d.n[1]);
    X[2] = static_cast<double>(c / (d.n[0] * d.n[1]));
  }
  void finish() { d.solid = mask.empty() ? nullptr : mask.data(); }
};

Box make_box(const char* label, int64_t nx, int64_t ny, int64_t nz, bool px, bool py, bool pz) {
  Box b;
  b.label = label;
  b.d.n[0] = nx;
  b.d.n[1] = ny;
  b.d.n[2] = nz;
  b.d.periodic[0] = px;
  b.d.periodic[1] = py;
  b.d.periodic[2] = pz;
  b.finish();
  return b;
}

// Solid block plus a sprinkling of solid cells; periodic in x and y, walls in z.
Box make_solid_box() {
  Box b = make_box("solid", 12, 10, 9, true, true, false);
  b.mask.assign(static_cast<size_t>(b.cells()), 0);
  for (int64_t k = 2; k <= 5; ++k)
    for (int64_t j = 2; j <= 7; ++j)
      for (int64_t i = 3; i <= 6; ++i) b.mask[static_cast<size_t>(b.index(i, j, k))] = 1;
  std::mt19937_64 gen(4242);
  std::bernoulli_distribution coin(0.08);
  for (auto& m : b.mask)
    if (coin(gen)) m = 1;
  b.finish();
  return b;
}

// Boxes in which every generated node is supported (no solid).
std::vector<Box> open_boxes() {
  std::vector<Box> v;
  v.push_back(make_box("periodic", 12, 10, 9, true, true, true));
  v.push_back(make_box("tiny periodic (support wraps onto itself)", 3, 2, 5, true, true, true));
  v.push_back(make_box("walls x,z", 10, 9, 8, false, true, false));
  v.push_back(make_box("walls everywhere", 7, 6, 9, false, false, false));
  return v;
}

// The open boxes and the solid one.
std::vector<Box> all_boxes() {
  std::vector<Box> v = open_boxes();
  v.push_back(make_solid_box());
  return v;
}

// A velocity field of standard normal components, 3 per cell.
std::vector<double> random_field(const Box& b, uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> u(3 * static_cast<size_t>(b.cells()));
  for (double& v : u) v = g(gen);
  return u;
}

// ---- nodes --------------------------------------------------------------------

struct Nodes {
  std::vector<double> x, F;
  int64_t count() const { return static_cast<int64_t>(x.size() / 3); }
  void add(double a, double b, double c, std::mt19937_64& gen) {
    std::normal_distribution<double> g(0.0, 1.0);
    x.insert(x.end(), {a, b, c});
    F.insert(F.end(), {g(gen), g(gen), g(gen)});
  }
};

// Coordinate along axis a: on a periodic axis anywhere, with extra weight on the
// two cells next to each face, slightly negative or beyond n, and far images; on a
// wall axis in [-0.9, n - 0.1], which every stencil still reaches, with extra
// weight near the walls.
double coordinate(const Box& b, int a, std::mt19937_64& gen) {
  const double n = static_cast<double>(b.d.n[a]);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double pick = u01(gen);
  if (b.d.periodic[a]) {
    if (pick < 0.4) return -2.0 + (n + 4.0) * u01(gen);
    if (pick < 0.6) return -2.0 + 4.0 * u01(gen);      // across the low face
    if (pick < 0.8) return n - 2.0 + 4.0 * u01(gen);   // across the high face
    if (pick < 0.9) return u01(gen) * n - 3.0 * n;     // far image below
    return u01(gen) * n + 4.0 * n;                     // far image above
  }
  if (pick < 0.5) return -0.9 + (n - 0.8) * u01(gen);
  if (pick < 0.75) return -0.9 + 2.5 * u01(gen);
  return n - 1.6 + 1.5 * u01(gen);
}

Nodes random_nodes(const Box& b, int count, uint64_t seed) {
  std::mt19937_64 gen(seed);
  Nodes nd;
  for (int i = 0; i < count; ++i) {
    const double p0 = coordinate(b, 0, gen), p1 = coordinate(b, 1, gen), p2 = coordinate(b, 2, gen);
    nd.add(p0, p1, p2, gen);
  }
  // Special positions: exact faces, cell centres, half-way (wall) positions.
  auto special = [&](int a, int k) {
    const double n = static_cast<double>(b.d.n[a]);
    if (b.d.periodic[a]) {
      const double v[] = {0.0, -0.5, n - 0.5, n - 1.0, n, -1e-13, n - 1e-13, -37.3, 3.0 * n + 0.7};
      return v[k % 9];
    }
    const double v[] = {-0.5, n - 0.5, 0.0, n - 1.0, -0.9, n - 0.1, 0.5, -1e-13, n - 1.0 + 1e-13};
    return v[k % 9];
  };
  for (int k = 0; k < 27; ++k) nd.add(special(0, k), special(1, k / 3 + k), special(2, k / 9 + 2 * k), gen);
  return nd;
}

// ---- reference ----------------------------------------------------------------

// Dense reference weights of one node over all cells; all zero if unsupported.
std::vector<double> ref_weights(Stencil s, const Box& b, const double p[3]) {
  std::array<std::vector<double>, 3> w1;
  for (int a = 0; a < 3; ++a) {
    const int64_t n = b.d.n[a];
    w1[a].assign(static_cast<size_t>(n), 0.0);
    const int64_t c = static_cast<int64_t>(std::floor(p[a]));
    for (int64_t j = c - 4; j <= c + 4; ++j) {
      const double w = lbib::ibm::phi(s, p[a] - static_cast<double>(j));
      if (w == 0.0) continue;
      if (b.d.periodic[a]) {
        const int64_t i = ((j % n) + n) % n;
        w1[a][static_cast<size_t>(i)] += w;
      } else if (j >= 0 && j < n) {
        w1[a][static_cast<size_t>(j)] += w;
      }
    }
  }
  std::vector<double> w(static_cast<size_t>(b.cells()), 0.0);
  double sum = 0.0;
  for (int64_t k = 0; k < b.d.n[2]; ++k)
    for (int64_t j = 0; j < b.d.n[1]; ++j)
      for (int64_t i = 0; i < b.d.n[0]; ++i) {
        const int64_t c = b.index(i, j, k);
        if (b.solid(c)) continue;
        const double v = w1[0][static_cast<size_t>(i)] * w1[1][static_cast<size_t>(j)] *
                         w1[2][static_cast<size_t>(k)];
        w[static_cast<size_t>(c)] = v;
        sum += v;
      }
  if (sum > 0.0)
    for (double& v : w) v /= sum;
  return w;
}

bool ref_supported(Stencil s, const Box& b, const double p[3]) {
  for (double v : ref_weights(s, b, p))
    if (v > 0.0) return true;
  return false;
}

// Field with guard zones before and after, to catch writes outside the box.
struct Field {
  static constexpr size_t kGuard = 3 * 64;
  std::vector<double> buf;
  explicit Field(const Box& b) : buf(3 * static_cast<size_t>(b.cells()) + 2 * kGuard, 0.0) {}
  double* data() { return buf.data() + kGuard; }
  const double* data() const { return buf.data() + kGuard; }
  double at(int64_t c, int a) const { return data()[3 * c + a]; }
  bool guards_clean() const {
    for (size_t k = 0; k < kGuard; ++k)
      if (buf[k] != 0.0 || buf[buf.size() - 1 - k] != 0.0) return false;
    return true;
  }
};

template <Stencil S>
Field spread_field(const Box& b, const Nodes& nd) {
  Field f(b);
  lbib::ibm::spread<S>(b.d, nd.x.data(), nd.F.data(), nd.count(), f.data());
  return f;
}

// Keeps only the nodes the reference calls supported; checks the implementation agrees.
template <Stencil S>
Nodes supported_only(const Box& b, const Nodes& all) {
  Nodes out;
  NodeStencil st;
  for (int64_t i = 0; i < all.count(); ++i) {
    const double* p = &all.x[static_cast<size_t>(3 * i)];
    const bool ref = ref_supported(S, b, p);
    EXPECT_EQ(lbib::ibm::node_stencil<S>(b.d, p, st), ref)
        << "node " << i << " at (" << p[0] << ", " << p[1] << ", " << p[2] << ")";
    if (ref) {
      out.x.insert(out.x.end(), p, p + 3);
      out.F.insert(out.F.end(), &all.F[static_cast<size_t>(3 * i)], &all.F[static_cast<size_t>(3 * i + 3)]);
    }
  }
  return out;
}

// First moment of phi4c along one axis (see test_stencil.cpp): Σ_j (r - j) φ(r - j).
double phi4c_m1(double r) {
  const double f = r - std::floor(r);
  return f - 0.5 + 0.5 * (std::cos(M_PI * f / 2.0) - std::sin(M_PI * f / 2.0));
}

double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

// ---- node_stencil -------------------------------------------------------------

TEST(Coupling, NodeStencilInterior) {
  const Box b = make_box("periodic", 12, 10, 9, true, true, true);
  for_each_stencil([&](auto tag) {
    constexpr Stencil S = decltype(tag)::value;
    constexpr int W = Kernel<S>::width;
    SCOPED_TRACE(name(S));
    NodeStencil st;
    const double p[3] = {5.3, 4.71, 3.12};
    ASSERT_TRUE(lbib::ibm::node_stencil<S>(b.d, p, st));
    EXPECT_EQ(st.count, W * W * W);
    double sum = 0.0;
    for (int k = 0; k < st.count; ++k) {
      double X[3];
      b.coords(st.cell[k], X);
      const double w = Kernel<S>::phi(p[0] - X[0]) * Kernel<S>::phi(p[1] - X[1]) * Kernel<S>::phi(p[2] - X[2]);
      EXPECT_NEAR(st.w[k], w, 1e-16);
      EXPECT_GT(st.w[k], 0.0);
      sum += st.w[k];
      for (int m = 0; m < k; ++m) EXPECT_NE(st.cell[m], st.cell[k]);
    }
    EXPECT_NEAR(sum, 1.0, 1e-15);
    // On a grid point, zero weights are left out: 1, 3^3, 3^3, 3^3 cells remain.
    const double q[3] = {5.0, 4.0, 3.0};
    ASSERT_TRUE(lbib::ibm::node_stencil<S>(b.d, q, st));
    EXPECT_EQ(st.count, S == Stencil::Phi2 ? 1 : 27);
  });
}

TEST(Coupling, NodeStencilMatchesReference) {
  for (const Box& b : all_boxes()) {
    SCOPED_TRACE(b.label);
    const Nodes nd = random_nodes(b, 60, 17);
    for_each_stencil([&](auto tag) {
      constexpr Stencil S = decltype(tag)::value;
      SCOPED_TRACE(name(S));
      NodeStencil st;
      for (int64_t i = 0; i < nd.count(); ++i) {
        const double* p = &nd.x[static_cast<size_t>(3 * i)];
        const std::vector<double> ref = ref_weights(S, b, p);
        const bool ok = lbib::ibm::node_stencil<S>(b.d, p, st);
        bool ref_ok = false;
        for (double v : ref) ref_ok = ref_ok || v > 0.0;
        ASSERT_EQ(ok, ref_ok) << "node at (" << p[0] << ", " << p[1] << ", " << p[2] << ")";
        if (!ok) continue;
        std::vector<double> got(ref.size(), 0.0);
        for (int k = 0; k < st.count; ++k) {
          ASSERT_GE(st.cell[k], 0);
          ASSERT_LT(st.cell[k], b.cells());
          EXPECT_FALSE(b.solid(st.cell[k]));
          got[static_cast<size_t>(st.cell[k])] += st.w[k];
        }
        for (size_t c = 0; c < ref.size(); ++c)
          ASSERT_NEAR(got[c], ref[c], 1e-15)
              << "cell " << c << " node at (" << p[0] << ", " << p[1] << ", " << p[2] << ")";
      }
    });
  }
}

// ---- spreading ----------------------------------------------------------------

// Σ_X f(X) = Σ_i F_i for every stencil, in periodic boxes (nodes across faces and
// far images), with walls (nodes up to 0.9 beyond the wall line), and the field
// equals the reference everywhere; nothing is written outside the box.
TEST(Coupling, SpreadConservesForceAndMatchesReference) {
  for (const Box& b : open_boxes()) {
    SCOPED_TRACE(b.label);
    const Nodes nd = random_nodes(b, 150, 23);
    for_each_stencil([&](auto tag) {
      constexpr Stencil S = decltype(tag)::value;
      SCOPED_TRACE(name(S));
      ASSERT_EQ(lbib::ibm::first_unsupported<S>(b.d, nd.x.data(), nd.count()), -1);
      const Field f = spread_field<S>(b, nd);
      EXPECT_TRUE(f.guards_clean());
      double total[3] = {0, 0, 0}, want[3] = {0, 0, 0}, scale = 0.0;
      for (int64_t i = 0; i < nd.count(); ++i) {
        for (int a = 0; a < 3; ++a) want[a] += nd.F[static_cast<size_t>(3 * i + a)];
        scale += norm3(&nd.F[static_cast<size_t>(3 * i)]);
      }
      for (int64_t c = 0; c < b.cells(); ++c)
        for (int a = 0; a < 3; ++a) total[a] += f.at(c, a);
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(total[a], want[a], kRel * scale) << "axis " << a;

      // Cell by cell against the brute-force reference.
      std::vector<double> ref(3 * static_cast<size_t>(b.cells()), 0.0);
      for (int64_t i = 0; i < nd.count(); ++i) {
        const std::vector<double> w = ref_weights(S, b, &nd.x[static_cast<size_t>(3 * i)]);
        for (size_t c = 0; c < w.size(); ++c)
          for (int a = 0; a < 3; ++a) ref[3 * c + a] += w[c] * nd.F[static_cast<size_t>(3 * i + a)];
      }
      double worst = 0.0;
      for (size_t k = 0; k < ref.size(); ++k) worst = std::max(worst, std::fabs(f.data()[k] - ref[k]));
      EXPECT_LT(worst, 1e-13);
    });
  }
}

// With a solid mask: supported nodes' forces are conserved, solid cells get
// exactly zero, nothing lands outside; unsupported nodes are skipped entirely.
TEST(Coupling, SpreadWithSolidMask) {
  const Box b = make_solid_box();
  Nodes all = random_nodes(b, 300, 31);
  {
    // Two nodes deep in the block (x 3..6, y 2..7, z 2..5): unsupported for all.
    std::mt19937_64 gen(32);
    all.add(4.5, 4.5, 3.5, gen);
    all.add(4.5, 4.6, 3.4, gen);
  }
  for_each_stencil([&](auto tag) {
    constexpr Stencil S = decltype(tag)::value;
    SCOPED_TRACE(name(S));
    const Nodes nd = supported_only<S>(b, all);
    ASSERT_GT(nd.count(), all.count() * 3 / 4);  // the test must mostly be about supported nodes
    EXPECT_GE(all.count() - nd.count(), 2);
    // All nodes (unsupported ones included) give the same field as supported ones only.
    const Field f_all = spread_field<S>(b, all);
    const Field f = spread_field<S>(b, nd);
    EXPECT_TRUE(f.guards_clean());
    EXPECT_TRUE(f_all.guards_clean());
    EXPECT_EQ(f_all.buf, f.buf);
    double total[3] = {0, 0, 0}, want[3] = {0, 0, 0}, scale = 0.0;
    for (int64_t i = 0; i < nd.count(); ++i) {
      for (int a = 0; a < 3; ++a) want[a] += nd.F[static_cast<size_t>(3 * i + a)];
      scale += norm3(&nd.F[static_cast<size_t>(3 * i)]);
    }
    int64_t solid_cells = 0, touched_fluid = 0;
    for (int64_t c = 0; c < b.cells(); ++c) {
      for (int a = 0; a < 3; ++a) total[a] += f.at(c, a);
      if (b.solid(c)) {
        ++solid_cells;
        for (int a = 0; a < 3; ++a) EXPECT_EQ(f.at(c, a), 0.0) << "solid cell " << c;
      } else if (f.at(c, 0) != 0.0) {
        ++touched_fluid;
      }
    }
    EXPECT_GT(solid_cells, 100);
    EXPECT_GT(touched_fluid, 100);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(total[a], want[a], kRel * scale) << "axis " << a;
  });
}

// A node and its periodic image (shifted by whole box lengths) spread identically.
TEST(Coupling, PeriodicImagesSpreadIdentically) {
  const Box b = make_box("periodic", 12, 10, 9, true, true, true);
  Nodes a = random_nodes(b, 80, 5);
  Nodes img = a;
  std::mt19937_64 gen(6);
  std::uniform_int_distribution<int> shift(-3, 3);
  for (size_t k = 0; k < img.x.size(); ++k) img.x[k] += shift(gen) * static_cast<double>(b.d.n[k % 3]);
  for_each_stencil([&](auto tag) {
    constexpr Stencil S = decltype(tag)::value;
    SCOPED_TRACE(name(S));
    const Field fa = spread_field<S>(b, a);
    const Field fb = spread_field<S>(b, img);
    double worst = 0.0;
    for (size_t k = 0; k < fa.buf.size(); ++k) worst = std::max(worst, std::fabs(fa.buf[k] - fb.buf[k]));
    EXPECT_LT(worst, 1e-13);
  });
}

// Torque Σ_X X × f(X) = Σ_i x_i × F_i needs Σ_j j φ(r - j) = r, i.e. a vanishing
// first moment: exact for phi2, phi3, phi4 with all supports away from the periodic
// faces (a wrapped support puts force at X - n, which is a different lever arm).
// For phi4c the error of one node is -M(x) × F with M_a = M(x_a) the first moment
// of test_stencil.cpp, |M_a| <= 0.0211.
TEST(Coupling, TorqueConservation) {
  const Box b = make_box("periodic", 16, 16, 16, true, true, true);
  std::mt19937_64 gen(77);
  std::uniform_real_distribution<double> inner(4.0, 11.0);  // supports within cells 3..13
  Nodes nd;
  for (int i = 0; i < 120; ++i) {
    const double p0 = inner(gen), p1 = inner(gen), p2 = inner(gen);
    nd.add(p0, p1, p2, gen);
  }
  auto cross_add = [](const double* r, const double* F, double* out) {
    out[0] += r[1] * F[2] - r[2] * F[1];
    out[1] += r[2] * F[0] - r[0] * F[2];
    out[2] += r[0] * F[1] - r[1] * F[0];
  };
  for_each_stencil([&](auto tag) {
    constexpr Stencil S = decltype(tag)::value;
    SCOPED_TRACE(name(S));
    const Field f = spread_field<S>(b, nd);
    double grid[3] = {0, 0, 0}, lag[3] = {0, 0, 0}, predicted_err[3] = {0, 0, 0}, scale = 0.0;
    for (int64_t c = 0; c < b.cells(); ++c) {
      double X[3];
      b.coords(c, X);
      cross_add(X, f.data() + 3 * c, grid);
    }
    for (int64_t i = 0; i < nd.count(); ++i) {
      const double* x = &nd.x[static_cast<size_t>(3 * i)];
      const double* F = &nd.F[static_cast<size_t>(3 * i)];
      cross_add(x, F, lag);
      const double m[3] = {-phi4c_m1(x[0]), -phi4c_m1(x[1]), -phi4c_m1(x[2])};
      cross_add(m, F, predicted_err);
      scale += (norm3(x) + 2.0) * norm3(F);
    }
    if (S == Stencil::Phi4c) {
      double err = 0.0;
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(grid[a] - lag[a], predicted_err[a], kRel * scale) << "axis " << a;
        err = std::max(err, std::fabs(grid[a] - lag[a]));
      }
      EXPECT_GT(err, 1e-3);  // ~1e10 times the round-off allowance
    } else {
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(grid[a], lag[a], kRel * scale) << "axis " << a;
    }
  });
  // One node, one force: the phi4c error is exactly -M(x) × F.
  Nodes one;
  one.x = {6.23, 7.61, 8.5};
  one.F = {0.3, -1.1, 0.7};
  const Field f = spread_field<Stencil::Phi4c>(b, one);
  double grid[3] = {0, 0, 0}, lag[3] = {0, 0, 0};
  for (int64_t c = 0; c < b.cells(); ++c) {
    double X[3];
    b.coords(c, X);
    cross_add(X, f.data() + 3 * c, grid);
  }
  const double xm[3] = {6.23 - phi4c_m1(6.23), 7.61 - phi4c_m1(7.61), 8.5 - phi4c_m1(8.5)};
  cross_add(xm, one.F.data(), lag);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(grid[a], lag[a], 1e-13);
  EXPECT_GT(std::fabs(phi4c_m1(6.23)), 0.01);
}

// ---- interpolation ------------------------------------------------------------

template <Stencil S>
std::vector<double> interpolate_field(const Box& b, const Nodes& nd, const std::vector<double>& u) {
  std::vector<double> U(nd.x.size(), -999.0);
  lbib::ibm::interpolate<S>(
      b.d, nd.x.data(), nd.count(),
      [&](int64_t cell, double out[3]) {
        EXPECT_GE(cell, 0);
        EXPECT_LT(cell, b.cells());
        EXPECT_FALSE(b.solid(cell));
        for (int a = 0; a < 3; ++a) out[a] = u[static_cast<size_t>(3 * cell + a)];
      },
      U.data());
  return U;
}

// Σ_X u(X)·f(X) = Σ_i U_i·F_i (interpolation is the adjoint of spreading) for a
// random u, every stencil, periodic, wall and solid boxes; and U_i equals the
// reference interpolation node by node.
TEST(Coupling, Adjointness) {
  for (const Box& b : all_boxes()) {
    SCOPED_TRACE(b.label);
    const std::vector<double> u = random_field(b, 91);
    const Nodes all = random_nodes(b, 150, 37);
    for_each_stencil([&](auto tag) {
      constexpr Stencil S = decltype(tag)::value;
      SCOPED_TRACE(name(S));
      const Nodes nd = supported_only<S>(b, all);
      const Field f = spread_field<S>(b, nd);
      const std::vector<double> U = interpolate_field<S>(b, nd, u);
      double lhs = 0.0, rhs = 0.0, scale = 0.0;
      for (int64_t c = 0; c < b.cells(); ++c)
        for (int a = 0; a < 3; ++a) {
          lhs += u[static_cast<size_t>(3 * c + a)] * f.at(c, a);
          scale += std::fabs(u[static_cast<size_t>(3 * c + a)] * f.at(c, a));
        }
      for (size_t k = 0; k < U.size(); ++k) rhs += U[k] * nd.F[k];
      EXPECT_NEAR(lhs, rhs, kRel * scale);
      double worst = 0.0;
      for (int64_t i = 0; i < nd.count(); ++i) {
        const std::vector<double> w = ref_weights(S, b, &nd.x[static_cast<size_t>(3 * i)]);
        for (int a = 0; a < 3; ++a) {
          double r = 0.0;
          for (size_t c = 0; c < w.size(); ++c) r += w[c] * u[3 * c + static_cast<size_t>(a)];
          worst = std::max(worst, std::fabs(U[static_cast<size_t>(3 * i + a)] - r));
        }
      }
      EXPECT_LT(worst, 1e-13);
    });
  }
}

// A constant field is reproduced exactly by every stencil — phi4c included, since
// its weights sum to 1 exactly — in every box: near walls and solid cells too,
// because the kept weights are renormalised.
TEST(Coupling, InterpolateConstantExactly) {
  const double c0[3] = {0.37, -1.25, 2.5};
  for (const Box& b : all_boxes()) {
    SCOPED_TRACE(b.label);
    std::vector<double> u(3 * static_cast<size_t>(b.cells()));
    for (size_t k = 0; k < u.size(); ++k) u[k] = c0[k % 3];
    const Nodes all = random_nodes(b, 150, 41);
    for_each_stencil([&](auto tag) {
      constexpr Stencil S = decltype(tag)::value;
      SCOPED_TRACE(name(S));
      const Nodes nd = supported_only<S>(b, all);
      const std::vector<double> U = interpolate_field<S>(b, nd, u);
      double worst = 0.0;
      for (size_t k = 0; k < U.size(); ++k) worst = std::max(worst, std::fabs(U[k] - c0[k % 3]));
      EXPECT_LT(worst, 1e-14);
    });
  }
}

// A linear field u(X) = A X + b (X the cell coordinates, supports not wrapped) is
// reproduced exactly by phi2, phi3, phi4; phi4c gives A (x - M(x)) + b exactly,
// off by up to 0.0211 |A| per axis.
TEST(Coupling, InterpolateLinear) {
  const Box b = make_box("periodic", 16, 15, 14, true, true, true);
  const double A[3][3] = {{0.3, -0.7, 1.1}, {2.0, 0.5, -0.4}, {-1.3, 0.9, 0.6}};
  const double b0[3] = {0.1, -0.2, 0.3};
  std::vector<double> u(3 * static_cast<size_t>(b.cells()));
  for (int64_t c = 0; c < b.cells(); ++c) {
    double X[3];
    b.coords(c, X);
    for (int a = 0; a < 3; ++a)
      u[static_cast<size_t>(3 * c + a)] = b0[a] + A[a][0] * X[0] + A[a][1] * X[1] + A[a][2] * X[2];
  }
  std::mt19937_64 gen(55);
  std::uniform_real_distribution<double> inner(4.0, 10.0);
  Nodes nd;
  for (int i = 0; i < 200; ++i) {
    const double p0 = inner(gen), p1 = inner(gen), p2 = inner(gen);
    nd.add(p0, p1, p2, gen);
  }
  nd.add(5.0, 6.0, 7.0, gen);
  nd.add(5.5, 6.5, 7.5, gen);
  for_each_stencil([&](auto tag) {
    constexpr Stencil S = decltype(tag)::value;
    SCOPED_TRACE(name(S));
    const std::vector<double> U = interpolate_field<S>(b, nd, u);
    double worst = 0.0, worst_exact = 0.0;
    for (int64_t i = 0; i < nd.count(); ++i) {
      const double* x = &nd.x[static_cast<size_t>(3 * i)];
      const double xm[3] = {x[0] - phi4c_m1(x[0]), x[1] - phi4c_m1(x[1]), x[2] - phi4c_m1(x[2])};
      for (int a = 0; a < 3; ++a) {
        const double lin = b0[a] + A[a][0] * x[0] + A[a][1] * x[1] + A[a][2] * x[2];
        const double c4 = b0[a] + A[a][0] * xm[0] + A[a][1] * xm[1] + A[a][2] * xm[2];
        const double Ui = U[static_cast<size_t>(3 * i + a)];
        worst = std::max(worst, std::fabs(Ui - lin));
        worst_exact = std::max(worst_exact, std::fabs(Ui - (S == Stencil::Phi4c ? c4 : lin)));
      }
    }
    EXPECT_LT(worst_exact, 1e-13);
    if (S == Stencil::Phi4c) {
      EXPECT_GT(worst, 0.01);
      EXPECT_LT(worst, 0.0212 * 2.9);  // max_a Σ_b |A_ab| = 2.9
    }
  });
}

// ---- unsupported nodes ----------------------------------------------------------

TEST(Coupling, UnsupportedNodes) {
  // A solid block of 8^3 cells (2..9) in a periodic 12^3 box: a node at its centre
  // reaches only cells 4..7 along each axis, whatever the stencil.
  Box blk = make_box("solid block", 12, 12, 12, true, true, true);
  blk.mask.assign(static_cast<size_t>(blk.cells()), 0);
  for (int64_t k = 2; k <= 9; ++k)
    for (int64_t j = 2; j <= 9; ++j)
      for (int64_t i = 2; i <= 9; ++i) blk.mask[static_cast<size_t>(blk.index(i, j, k))] = 1;
  blk.finish();
  // Walls in z (fluid cells 0..7); periodic in x, y.
  const Box wall = make_box("wall z", 6, 6, 8, true, true, false);

  for_each_stencil([&](auto tag) {
    constexpr Stencil S = decltype(tag)::value;
    constexpr double h = 0.5 * Kernel<S>::width;  // support half-width
    SCOPED_TRACE(name(S));
    NodeStencil st;
    {
      const std::vector<double> x = {0.5, 0.5, 0.5,  11.0, 0.2, 5.0,  5.5, 5.5, 5.5,
                                     5.5, 5.5, 10.9, 6.0,  6.1, 5.9};
      const double centre[3] = {5.5, 5.5, 5.5};
      EXPECT_FALSE(lbib::ibm::node_stencil<S>(blk.d, centre, st));
      EXPECT_EQ(st.count, 0);
      EXPECT_EQ(lbib::ibm::first_unsupported<S>(blk.d, x.data(), 5), 2);
      EXPECT_EQ(lbib::ibm::first_unsupported<S>(blk.d, x.data(), 2), -1);
      // Node 3 touches the block face: supported, only fluid cells, weights sum to 1.
      ASSERT_TRUE(lbib::ibm::node_stencil<S>(blk.d, &x[9], st));
      double sum = 0.0;
      for (int k = 0; k < st.count; ++k) {
        EXPECT_FALSE(blk.solid(st.cell[k]));
        sum += st.w[k];
      }
      EXPECT_NEAR(sum, 1.0, 1e-15);
      // Spreading skips the unsupported node; interpolation gives it zero.
      Nodes nd;
      std::mt19937_64 gen(1);
      nd.add(5.5, 5.5, 5.5, gen);
      const Field f = spread_field<S>(blk, nd);
      for (double v : f.buf) EXPECT_EQ(v, 0.0);
      std::vector<double> u(3 * static_cast<size_t>(blk.cells()), 1.0);
      const std::vector<double> U = interpolate_field<S>(blk, nd, u);
      for (double v : U) EXPECT_EQ(v, 0.0);
    }
    {
      // Beyond the wall: at z = -h (and n - 1 + h) the nearest fluid cell is at
      // distance exactly h, weight 0: unsupported. Slightly closer: supported,
      // and then all of the force goes to that one layer.
      const double n = static_cast<double>(wall.d.n[2]);
      const std::vector<double> x = {2.3, 2.3, -h + 0.01, 2.3, 2.3, 3.0,  2.3, 2.3, n - 1.0 + h - 0.01,
                                     2.3, 2.3, -h,        2.3, 2.3, -3.5, 2.3, 2.3, n - 1.0 + h};
      EXPECT_EQ(lbib::ibm::first_unsupported<S>(wall.d, x.data(), 6), 3);
      EXPECT_EQ(lbib::ibm::first_unsupported<S>(wall.d, x.data(), 3), -1);
      EXPECT_EQ(lbib::ibm::first_unsupported<S>(wall.d, x.data() + 12, 2), 0);
      EXPECT_EQ(lbib::ibm::first_unsupported<S>(wall.d, x.data() + 15, 1), 0);
      EXPECT_EQ(lbib::ibm::first_unsupported<S>(wall.d, x.data(), 0), -1);
      for (int node : {0, 2}) {
        ASSERT_TRUE(lbib::ibm::node_stencil<S>(wall.d, &x[static_cast<size_t>(3 * node)], st));
        const int64_t layer = node == 0 ? 0 : wall.d.n[2] - 1;
        double sum = 0.0;
        for (int k = 0; k < st.count; ++k) {
          EXPECT_EQ(st.cell[k] / (wall.d.n[0] * wall.d.n[1]), layer);
          sum += st.w[k];
        }
        EXPECT_NEAR(sum, 1.0, 1e-15);
      }
    }
  });
}

// ---- dispatch -----------------------------------------------------------------

TEST(Coupling, DispatchPicksStencil) {
  const Box b = make_box("walls x,z", 10, 9, 8, false, true, false);
  const Nodes nd = random_nodes(b, 40, 3);
  for (Stencil s : {Stencil::Phi2, Stencil::Phi3, Stencil::Phi4, Stencil::Phi4c}) {
    SCOPED_TRACE(name(s));
    const Stencil got = lbib::ibm::dispatch(s, [](auto tag) { return decltype(tag)::value; });
    EXPECT_EQ(got, s);
    const int w = lbib::ibm::dispatch(s, [](auto tag) { return Kernel<decltype(tag)::value>::width; });
    EXPECT_EQ(w, lbib::ibm::width(s));
    // Spreading through dispatch equals the direct call of the named stencil.
    Field via(b);
    lbib::ibm::dispatch(s, [&](auto tag) {
      constexpr Stencil S = decltype(tag)::value;
      lbib::ibm::spread<S>(b.d, nd.x.data(), nd.F.data(), nd.count(), via.data());
    });
    Field direct(b);
    for_each_stencil([&](auto tag) {
      constexpr Stencil S = decltype(tag)::value;
      if (S == s) lbib::ibm::spread<S>(b.d, nd.x.data(), nd.F.data(), nd.count(), direct.data());
    });
    EXPECT_EQ(via.buf, direct.buf);
  }
  // Widths 2, 3, 4, 4; the four stencils give four different fields.
  EXPECT_EQ(lbib::ibm::dispatch(Stencil::Phi2, [](auto tag) { return Kernel<decltype(tag)::value>::width; }), 2);
  EXPECT_EQ(lbib::ibm::dispatch(Stencil::Phi3, [](auto tag) { return Kernel<decltype(tag)::value>::width; }), 3);
  EXPECT_EQ(lbib::ibm::dispatch(Stencil::Phi4, [](auto tag) { return Kernel<decltype(tag)::value>::width; }), 4);
  EXPECT_EQ(lbib::ibm::dispatch(Stencil::Phi4c, [](auto tag) { return Kernel<decltype(tag)::value>::width; }), 4);
  EXPECT_NE(spread_field<Stencil::Phi4>(b, nd).buf, spread_field<Stencil::Phi4c>(b, nd).buf);
  // An out-of-range value falls back to phi2 (documented default branch).
  EXPECT_EQ(lbib::ibm::dispatch(static_cast<Stencil>(99), [](auto tag) { return decltype(tag)::value; }),
            Stencil::Phi2);
}

}  // namespace

namespace {

// The parallel spreading of the simulation (spread_planes): each thread owns a
// range of z planes and writes only their cells. Whatever the ranges and the order
// they run in, every cell receives its terms in node order, so the field equals the
// serial spread (eq. 6.5) bit for bit; every row written is marked.
TEST(Coupling, SpreadByPlaneRangesIsTheSerialSpreadBitwise) {
  for (const Box& b : all_boxes()) {
    SCOPED_TRACE(b.label);
    for_each_stencil([&](auto tag) {
      constexpr Stencil S = decltype(tag)::value;
      SCOPED_TRACE(name(S));
      if (b.d.n[2] < Kernel<S>::width) return;  // the simulation spreads serially there
      const Nodes nd = supported_only<S>(b, random_nodes(b, 200, 57));
      const Field ref = spread_field<S>(b, nd);
      const int64_t nz = b.d.n[2], rows = b.d.n[1] * nz, n = b.cells();
      const std::vector<std::vector<int64_t>> splits = {{0, nz}, {0, nz / 2, nz}, {0, 1, nz / 3 + 1, nz - 1, nz}};
      for (const auto& cut : splits) {
        std::vector<double> f(static_cast<size_t>(3 * n), 0.0);
        std::vector<uint64_t> marks(static_cast<size_t>(rows), 0);
        std::vector<uint64_t> bits(static_cast<size_t>(rows), ~uint64_t(0));  // stale masks are cleared
        const int shift = lbib::ibm::block_shift(b.d.n[0]);
        const lbib::ibm::Marks mk{marks.data(), bits.data(), 7, shift};
        for (size_t r = cut.size() - 1; r-- > 0;)  // ranges in reverse order
          lbib::ibm::spread_planes<S>(b.d, nd.x.data(), nd.F.data(), nd.count(), nullptr, f.data(), cut[r],
                                      cut[r + 1], mk);
        int differ = 0, unmarked = 0;
        for (int64_t c = 0; c < n; ++c)
          for (int a = 0; a < 3; ++a) {
            differ += f[static_cast<size_t>(3 * c + a)] != ref.at(c, a);
            const size_t row = static_cast<size_t>(c / b.d.n[0]);
            const bool marked = marks[row] == 7 && ((bits[row] >> ((c % b.d.n[0]) >> shift)) & 1) != 0;
            unmarked += f[static_cast<size_t>(3 * c + a)] != 0.0 && !marked;
          }
        // Every cell interpolation will read is marked, the zero-weight cells of a
        // separable support included.
        for (int64_t i = 0; i < nd.count(); ++i) {
          const double* p = &nd.x[static_cast<size_t>(3 * i)];
          std::vector<int64_t> cells;
          lbib::ibm::Separable<S> sep;
          NodeStencil st;
          if (lbib::ibm::separable_stencil<S>(b.d, p, sep)) {
            for (int kz = 0; kz < Kernel<S>::width; ++kz)
              for (int ky = 0; ky < Kernel<S>::width; ++ky)
                for (int kx = 0; kx < Kernel<S>::width; ++kx)
                  cells.push_back(b.index(sep.i[0][kx], sep.i[1][ky], sep.i[2][kz]));
          } else if (lbib::ibm::node_stencil<S>(b.d, p, st)) {
            for (int k = 0; k < st.count; ++k) cells.push_back(st.cell[k]);
          }
          for (int64_t c : cells) {
            const size_t row = static_cast<size_t>(c / b.d.n[0]);
            unmarked += marks[row] != 7 || ((bits[row] >> ((c % b.d.n[0]) >> shift)) & 1) == 0;
          }
        }
        EXPECT_EQ(differ, 0) << cut.size() - 1 << " ranges";
        EXPECT_EQ(unmarked, 0);
      }
      // A visiting order changes only the order of the terms in a cell: round-off.
      std::vector<int32_t> order(static_cast<size_t>(nd.count()));
      for (size_t i = 0; i < order.size(); ++i) order[i] = int32_t(i);
      std::mt19937 gen(5);
      std::shuffle(order.begin(), order.end(), gen);
      std::vector<double> f(static_cast<size_t>(3 * n), 0.0);
      std::vector<uint64_t> marks(static_cast<size_t>(rows), 0);
      std::vector<uint64_t> bits(static_cast<size_t>(rows), 0);
      lbib::ibm::spread_planes<S>(b.d, nd.x.data(), nd.F.data(), nd.count(), order.data(), f.data(), 0, 0,
                                  lbib::ibm::Marks{marks.data(), bits.data(), 1, 3});
      double worst = 0.0, scale = 0.0;
      for (int64_t c = 0; c < n; ++c)
        for (int a = 0; a < 3; ++a) {
          worst = std::max(worst, std::fabs(f[static_cast<size_t>(3 * c + a)] - ref.at(c, a)));
          scale = std::max(scale, std::fabs(ref.at(c, a)));
        }
      EXPECT_LE(worst, 1e-14 * scale);
    });
  }
}

// Interpolation from a velocity array (the simulation's path) equals the callback
// interpolation to round-off, and bit for bit in any visiting order. (Its vector
// path sums a node's W³ terms by x column first: each sum of n = W³ terms is within
// γ_n Σ|w u| of the exact one, γ_n = n ε / (1 − n ε), so the two differ by at most
// twice that.)
TEST(Coupling, InterpolateFromFieldEqualsCallback) {
  for (const Box& b : all_boxes()) {
    SCOPED_TRACE(b.label);
    const std::vector<double> u = random_field(b, 91);
    for_each_stencil([&](auto tag) {
      constexpr Stencil S = decltype(tag)::value;
      SCOPED_TRACE(name(S));
      const Nodes nd = supported_only<S>(b, random_nodes(b, 200, 58));
      const std::vector<double> want = interpolate_field<S>(b, nd, u);
      constexpr int terms = Kernel<S>::width * Kernel<S>::width * Kernel<S>::width;
      const double eps = std::numeric_limits<double>::epsilon() / 2, gamma = terms * eps / (1 - terms * eps);
      std::vector<int32_t> order(static_cast<size_t>(nd.count()));
      for (size_t i = 0; i < order.size(); ++i) order[i] = int32_t(order.size() - 1 - i);
      std::vector<std::vector<double>> got;
      for (const int32_t* ord : {static_cast<const int32_t*>(nullptr), static_cast<const int32_t*>(order.data())}) {
        std::vector<double> U(nd.x.size(), -999.0);
        lbib::ibm::interpolate_field<S>(b.d, nd.x.data(), nd.count(), ord, u.data(), U.data());
        got.push_back(U);
      }
      EXPECT_EQ(got[0], got[1]);  // the visiting order changes nothing
#if !(defined(__AVX512F__) && defined(__FMA__))
      EXPECT_EQ(got[0], want);  // without the vector path: the reference's loop and order
#endif
      int off = 0;
      for (int64_t i = 0; i < nd.count(); ++i) {
        NodeStencil st;
        ASSERT_TRUE(lbib::ibm::node_stencil<S>(b.d, &nd.x[static_cast<size_t>(3 * i)], st));
        for (int a = 0; a < 3; ++a) {
          double mag = 0.0;  // Σ |w u| of this component
          for (int k = 0; k < st.count; ++k) mag += std::fabs(st.w[k] * u[static_cast<size_t>(3 * st.cell[k] + a)]);
          const size_t j = static_cast<size_t>(3 * i + a);
          off += std::fabs(got[0][j] - want[j]) > 2 * gamma * mag;
        }
      }
      EXPECT_EQ(off, 0);
    });
  }
}

}  // namespace
