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
#include <cmath>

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

double Simulation::interpolate_meshes(const ibm::Domain& dom, const MeshList& list, int nthreads,
                                      const double* F) {
  const int64_t rows = grid_.ny * grid_.nz, nx = grid_.nx, nm = int64_t(list.size());
  const uint64_t stamp = stamp_;
  double speed2 = 0.0;
  (void)nthreads;
  with_fluid([&](const auto& fl) {
#pragma omp parallel num_threads(nthreads) reduction(max : speed2)
    {
      // u(t+1) with the half-force shift on every cell spread into this step.
#pragma omp for schedule(dynamic, 16)
      for (int64_t row = 0; row < rows; ++row) {
        if (row_mark_[size_t(row)] != stamp) continue;
        for_each_block(row_bits_[size_t(row)], block_shift_, nx, [&](int64_t x0, int64_t x1) {
          fl.row_moments(row % grid_.ny, row / grid_.ny, F + 3 * row * nx, body_.data(), nullptr,
                         &ucache_[size_t(3 * row * nx)], x0, x1);
        });
      }
      // Nodes gather it; each mesh writes only its own nodes.
#pragma omp for schedule(dynamic)
      for (int64_t k = 0; k < nm; ++k) {
        Mesh& m = *list[size_t(k)].second;
        std::swap(m.force, m.scratch);
        m.v.resize(m.x.size());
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
    }
  });
  return speed2;
}

}  // namespace lbib::sim
