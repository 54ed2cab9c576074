// The immersed boundary coupling of a time step: spreading (eq. 6.5) of the node
// forces of every mesh, the fluid velocity on the cells that spreading touched, and
// interpolation (eq. 6.6) with the node update (eq. 6.12).
//
// Cost model. A step of a dense suspension moves ~0.25 nodes per lattice cell; the
// fluid step costs ~2·19 memory transfers per cell, so the coupling can afford a
// few dozen operations per node and no pass over the whole lattice:
// - spreading runs in parallel over ranges of z planes, one per thread: each thread
//   visits the meshes whose z extent reaches its planes and writes only the cells
//   of its planes (no atomics, no private copies of the field), and every cell
//   receives its terms in mesh and node order whatever the ranges, so the force
//   field does not depend on the number of threads;
// - the force field is not rebuilt every step: the row blocks (a cache line of
//   cells or more) the last step spread into are marked, and only they are reset
//   to the static field (body force + host field) before the next spreading (a
//   full rebuild follows any outside change);
// - interpolation needs u on the support cells only: u is computed once per step on
//   the marked blocks (vectorised along the row: cheaper than picking the cells
//   one by one), and the nodes gather it.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <type_traits>

#include "fluid/memory.hpp"
#include "fluid/parallel.hpp"
#include "sim/simulation.hpp"

namespace lbib::sim {

namespace {

// Does the z extent [zlo, zhi] of a mesh, widened by any stencil's reach, touch a
// plane of [a, e) (wrapped on a periodic z axis)?
bool reaches(double zlo, double zhi, int64_t a, int64_t e, int64_t nz, bool periodic) {
  int64_t f0 = int64_t(std::floor(zlo)) - 1, f1 = int64_t(std::floor(zhi)) + 2;  // planes of φ2…φ4c
  if (!periodic) {
    f0 = std::max<int64_t>(f0, 0);
    f1 = std::min<int64_t>(f1, nz - 1);
    return f0 < e && f1 >= a;
  }
  if (f1 - f0 + 1 >= nz) return true;
  const int64_t s = ((f0 % nz) + nz) % nz, t = s + (f1 - f0);
  if (t < nz) return s < e && t >= a;
  return (s < e && nz - 1 >= a) || (0 < e && t - nz >= a);
}

// Calls fn(x0, x1) for each maximal run of set bits of a block mask (block b: cells
// [b << shift, (b + 1) << shift), clipped to nx).
template <class Fn>
void for_each_block(uint64_t bits, int shift, int64_t nx, Fn&& fn) {
  while (bits) {
    const int b0 = __builtin_ctzll(bits);
    const uint64_t from = bits >> b0;
    const int len = ~from ? __builtin_ctzll(~from) : 64 - b0;
    fn(int64_t(b0) << shift, std::min(nx, int64_t(b0 + len) << shift));
    bits = b0 + len >= 64 ? 0 : bits & ~((((uint64_t(1) << len) - 1)) << b0);
  }
}

}  // namespace

// Nodes sorted by the lattice cell they were added in (z, then y, then x): the
// generators number vertices by refinement level, so consecutive nodes lie far
// apart and every node would touch new cache lines of the force and velocity
// fields; in this order consecutive nodes share them. The order only changes which
// node's term a cell receives first.
std::vector<int32_t> spatial_order(const std::vector<double>& x) {
  const int64_t n = int64_t(x.size() / 3);
  std::vector<int32_t> order(static_cast<size_t>(n));
  std::vector<std::array<double, 4>> key(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    order[size_t(i)] = int32_t(i);
    key[size_t(i)] = {std::floor(x[size_t(3 * i + 2)]), std::floor(x[size_t(3 * i + 1)]), x[size_t(3 * i)], double(i)};
  }
  std::sort(order.begin(), order.end(), [&](int32_t a, int32_t b) { return key[size_t(a)] < key[size_t(b)]; });
  return order;
}

void Simulation::spread_meshes(const ibm::Domain& dom, const MeshList& list, int nthreads) {
  const int64_t n = grid_.cells(), rows = grid_.ny * grid_.nz, nx = grid_.nx, nz = grid_.nz;
  if (int64_t(row_mark_.size()) != rows) {
    row_mark_.assign(size_t(rows), 0);
    row_bits_.assign(size_t(rows), 0);
    block_shift_ = ibm::block_shift(nx);
    // The nodes read and write these two fields at scattered rows: on 4 KiB pages
    // nearly every node's access misses the TLB (fluid/memory.hpp).
    std::vector<double>().swap(ucache_);
    ucache_.reserve(size_t(3 * n));
    fluid::advise_huge_pages(ucache_.data(), size_t(3 * n) * sizeof(double));
    ucache_.assign(size_t(3 * n), 0.0);
    if (!force_.empty()) {
      std::vector<double> moved;
      moved.reserve(force_.size());
      fluid::advise_huge_pages(moved.data(), force_.size() * sizeof(double));
      moved.assign(force_.begin(), force_.end());
      force_.swap(moved);
    }
    stamp_ = 0;
    force_incremental_ = false;
  }
  // Either force_ is the static field plus the last spreading on rows marked stamp_
  // (reset those), or it is rebuilt.
  const bool incremental = force_incremental_;
  if (!incremental) refresh_static_force();
  // (A 32-bit stamp wrapped after 2^32 steps and then skipped the reset; 64 bits
  // do not wrap.)
  const uint64_t old = stamp_++;
  const ibm::Marks mk{row_mark_.data(), row_bits_.data(), stamp_, block_shift_};
  // Plane ranges: one per thread while every stencil fits (a node's support then
  // holds each wrapped plane once).
  const int64_t ranges = nz >= 4 ? std::min<int64_t>(nthreads, nz) : 1;
#pragma omp parallel for schedule(static, 1) num_threads(int(ranges)) if (ranges > 1)
  for (int64_t r = 0; r < ranges; ++r) {
    const int64_t z0 = ranges > 1 ? r * nz / ranges : 0, z1 = ranges > 1 ? (r + 1) * nz / ranges : 0;
    // Reset the rows of these planes that the last step spread into.
    if (incremental) {
      const int64_t r0 = ranges > 1 ? z0 * grid_.ny : 0, r1 = ranges > 1 ? z1 * grid_.ny : rows;
      for (int64_t row = r0; row < r1; ++row) {
        if (row_mark_[size_t(row)] != old) continue;
        for_each_block(row_bits_[size_t(row)], block_shift_, nx,
                       [&](int64_t x0, int64_t x1) { write_static_force(row * nx + x0, row * nx + x1); });
      }
    }
    for (const auto& [id, m] : list) {
      (void)id;
      if (ranges > 1 && !reaches(m->zlo, m->zhi, z0, z1, nz, dom.periodic[2])) continue;
      ibm::dispatch(stencil_, [&](auto tag) {
        ibm::spread_planes<decltype(tag)::value>(dom, m->x.data(), m->scratch.data(), m->nodes(), m->order.data(),
                                                 force_.data(), z0, z1, mk);
      });
    }
  }
  force_incremental_ = true;
}

namespace {

// The coupling's part of a fluid step (fluid::PlaneHook): on each plane as it
// becomes final, u(t+1) with the half-force shift on the row blocks spreading
// marked, and then the gather at the nodes of every mesh whose support planes all
// lie strictly inside the calling thread's slab and end at this plane (their u was
// computed by this thread a few planes ago: it is still in the caches). The other
// meshes (across a slab boundary or the periodic seam) are left for after the step.
template <class FluidT, ibm::Stencil S>
struct PlaneGather final : fluid::PlaneHook {
  using K = ibm::Kernel<S>;
  const FluidT& fl;
  const ibm::Domain& dom;
  const std::vector<std::pair<int32_t, Mesh*>>& list;
  const double* F;
  const double* body;
  const uint64_t* mark;
  const uint64_t* bits;
  uint64_t stamp;
  int shift;
  double* u;
  uint8_t* gathered;
  // Meshes by the last support plane: by_top[first[z] .. first[z + 1]) end at plane z
  // with their first support plane in bottom[]; meshes that wrap are not listed.
  std::vector<int32_t> by_top, first;
  std::vector<int64_t> bottom;
  // Seconds in plane() per thread (a cache line each).
  struct alignas(64) Clock {
    double s = 0.0;
  };
  std::vector<Clock> clock;
  int team = 1;  // threads of the step

  PlaneGather(const FluidT& fl_, const ibm::Domain& d, const std::vector<std::pair<int32_t, Mesh*>>& l,
              const double* F_, const double* body_, const uint64_t* mark_, const uint64_t* bits_, uint64_t stamp_,
              int shift_, double* u_, uint8_t* gathered_, int nthreads)
      : fl(fl_), dom(d), list(l), F(F_), body(body_), mark(mark_), bits(bits_), stamp(stamp_), shift(shift_), u(u_),
        gathered(gathered_), clock(size_t(nthreads)) {
    const int64_t nz = dom.n[2], nm = int64_t(list.size());
    std::vector<int64_t> top(size_t(nm), -1);
    bottom.assign(size_t(nm), -1);
    first.assign(size_t(nz + 1), 0);
    for (int64_t k = 0; k < nm; ++k) {
      const Mesh& m = *list[size_t(k)].second;
      // Kernel::first is monotone: every node's support lies in these planes.
      int64_t b = K::first(m.zlo), t = K::first(m.zhi) + K::width - 1;
      if (dom.periodic[2]) {
        const int64_t w = ((b % nz) + nz) % nz;
        t += w - b;
        b = w;
      }
      if (b < 0 || t >= nz) continue;
      bottom[size_t(k)] = b;
      top[size_t(k)] = t;
      ++first[size_t(t + 1)];
    }
    for (int64_t z = 0; z < nz; ++z) first[size_t(z + 1)] += first[size_t(z)];
    by_top.assign(size_t(first[size_t(nz)]), 0);
    std::vector<int32_t> fill(first.begin(), first.end() - 1);
    for (int64_t k = 0; k < nm; ++k)
      if (top[size_t(k)] >= 0) by_top[size_t(fill[size_t(top[size_t(k)])]++)] = int32_t(k);
  }

  void plane(int64_t z, int64_t z0, int64_t z1) override {
    const auto t0 = std::chrono::steady_clock::now();
    const int64_t nx = dom.n[0], ny = dom.n[1];
    for (int64_t y = 0; y < ny; ++y) {
      const int64_t row = y + ny * z;
      if (mark[row] != stamp) continue;
      for_each_block(bits[row], shift, nx, [&](int64_t x0, int64_t x1) {
        fl.new_row_moments(y, z, F + 3 * row * nx, body, nullptr, u + 3 * row * nx, x0, x1);
      });
    }
    for (int32_t j = first[size_t(z)]; j < first[size_t(z + 1)]; ++j) {
      const int32_t k = by_top[size_t(j)];
      if (bottom[size_t(k)] <= z0 || z >= z1 - 1) continue;
      Mesh& m = *list[size_t(k)].second;
      ibm::interpolate_field<S>(dom, m.x.data(), m.nodes(), m.order.data(), u, m.v.data());
      gathered[k] = 1;
    }
    int t = 0;
#ifdef _OPENMP
    t = omp_get_thread_num();
    if (t == 0) team = omp_get_num_threads();
#endif
    clock[size_t(t)].s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
};

}  // namespace

int64_t Simulation::fluid_step_coupled(const ibm::Domain& dom, const MeshList& list, int nthreads, const double* F,
                                       double& coupling_seconds) {
  gathered_.assign(list.size(), 0);
  for (const auto& [id, m] : list) {
    (void)id;
    m->v.resize(m->x.size());
  }
  return with_fluid([&](auto& fl) {
    return ibm::dispatch(stencil_, [&](auto tag) {
      PlaneGather<std::decay_t<decltype(fl)>, decltype(tag)::value> hook(
          fl, dom, list, F, body_.data(), row_mark_.data(), row_bits_.data(), stamp_, block_shift_, ucache_.data(),
          gathered_.data(), nthreads);
      const int64_t bad = fl.step(relax_, F, body_.data(), threads_, &hook);
      double sum = 0.0;
      for (const auto& c : hook.clock) sum += c.s;
      coupling_seconds = sum / double(hook.team);
      return bad;
    });
  });
}

double Simulation::interpolate_meshes(const ibm::Domain& dom, const MeshList& list, int nthreads) {
  const int64_t nm = int64_t(list.size());
  double speed2 = 0.0;
  (void)nthreads;
#pragma omp parallel for schedule(dynamic) num_threads(nthreads) reduction(max : speed2)
  for (int64_t k = 0; k < nm; ++k) {
    Mesh& m = *list[size_t(k)].second;
    std::swap(m.force, m.scratch);
    if (!gathered_[size_t(k)])
      ibm::dispatch(stencil_, [&](auto tag) {
        ibm::interpolate_field<decltype(tag)::value>(dom, m.x.data(), m.nodes(), m.order.data(), ucache_.data(),
                                                    m.v.data());
      });
    for (size_t i = 0; i < m.x.size(); ++i) m.x[i] += m.v[i];
    for (int64_t i = 0; i < m.nodes(); ++i) {
      const double* v = &m.v[size_t(3 * i)];
      speed2 = std::max(speed2, v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    }
  }
  return speed2;
}

}  // namespace lbib::sim
