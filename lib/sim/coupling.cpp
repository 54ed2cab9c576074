// The immersed boundary coupling of a time step: spreading (eq. 6.5) of the node
// forces of every mesh, the fluid velocity on the cells that spreading touched, and
// interpolation (eq. 6.6) with the node update (eq. 6.12).
//
// Cost model. A step of a dense suspension moves ~0.25 nodes per lattice cell; the
// fluid step costs ~2·19 memory transfers per cell, so the coupling can afford a
// few dozen operations per node and no pass over the whole lattice:
// - spreading and interpolation run inside the fluid step, plane by plane on one
//   slab of planes per thread (PlaneCoupling below): each thread writes only the
//   cells of its planes (no atomics, no private copies of the field), and every
//   cell receives its terms ordered by how many planes below it their mesh begins,
//   then by mesh and node, so the force field does not depend on the number of
//   threads (where a mesh spans more planes than the axis has, spreading runs
//   before the step by ranges of planes instead, and a cell receives its terms in
//   mesh and node order);
// - the force field is not rebuilt every step: the row blocks (a cache line of
//   cells or more) the last step spread into are marked, and only they are reset
//   to the static field (body force + host field) before the next spreading (a
//   full rebuild follows any outside change);
// - interpolation needs u on the support cells only: u is computed once per step on
//   the marked blocks of each plane as the plane becomes final (vectorised along
//   the row: cheaper than picking the cells one by one), and the nodes gather it.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <type_traits>

#include "bit_runs.hpp"
#include "fluid/memory.hpp"
#include "fluid/noise.hpp"
#include "fluid/parallel.hpp"
#include "sim/simulation.hpp"

namespace lbib::sim {

namespace {

// Calls fn(x0, x1) for each maximal run of set bits of a block mask (block b: cells
// [b << shift, (b + 1) << shift), clipped to nx).
template <class Fn>
void for_each_block(uint64_t bits, int shift, int64_t nx, Fn&& fn) {
  for_each_bit_run(bits, [&](int b0, int len) { fn(int64_t(b0) << shift, std::min(nx, int64_t(b0 + len) << shift)); });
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

void Simulation::coupling_buffers() {
  const int64_t n = grid_.cells(), rows = grid_.ny * grid_.nz, nx = grid_.nx;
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
}

uint64_t Simulation::prepare_spread() {
  coupling_buffers();
  // Either force_ is the static field plus the last spreading on rows marked stamp_
  // (reset those), or it is rebuilt. Until this step's spreading is complete the
  // field is neither (a step that fails half-way leaves a rebuild to the next).
  if (!force_incremental_) refresh_static_force();
  force_incremental_ = false;
  // (A 32-bit stamp wrapped after 2^32 steps and then skipped the reset; 64 bits
  // do not wrap.)
  return stamp_++;
}

void Simulation::reset_spread_rows(int64_t r0, int64_t r1, uint64_t old) {
  const int64_t nx = grid_.nx;
  for (int64_t row = r0; row < r1; ++row) {
    if (row_mark_[size_t(row)] != old) continue;
    for_each_block(row_bits_[size_t(row)], block_shift_, nx,
                   [&](int64_t x0, int64_t x1) { write_static_force(row * nx + x0, row * nx + x1); });
  }
}

void Simulation::spread_meshes(const ibm::Domain& dom, const MeshList& list, int nthreads) {
  const int64_t rows = grid_.ny * grid_.nz, nz = grid_.nz;
  const bool incremental = force_incremental_;
  const uint64_t old = prepare_spread();
  const ibm::Marks mk{row_mark_.data(), row_bits_.data(), stamp_, block_shift_};
  // Only where a mesh spans more planes than the axis has (thin periodic boxes,
  // fluid_step_coupled): plane ranges, one per thread while every stencil fits (a
  // node's support then holds each wrapped plane once). Every mesh is offered to
  // every range; spread_planes drops the nodes that miss it.
  const int64_t ranges = nz >= 4 ? std::min<int64_t>(nthreads, nz) : 1;
#pragma omp parallel for schedule(static, 1) num_threads(int(ranges)) if (ranges > 1)
  for (int64_t r = 0; r < ranges; ++r) {
    const int64_t z0 = ranges > 1 ? r * nz / ranges : 0, z1 = ranges > 1 ? (r + 1) * nz / ranges : 0;
    // Reset the rows of these planes that the last step spread into.
    if (incremental) reset_spread_rows(ranges > 1 ? z0 * grid_.ny : 0, ranges > 1 ? z1 * grid_.ny : rows, old);
    for (const auto& [id, m] : list) {
      (void)id;
      ibm::dispatch(stencil_, [&](auto tag) {
        ibm::spread_planes<decltype(tag)::value>(dom, m->x.data(), m->scratch.data(), m->nodes(), m->order.data(),
                                                 force_.data(), z0, z1, mk);
      });
    }
  }
  force_incremental_ = true;
}

namespace {

// The coupling's part of a fluid step (fluid::PlaneHook), on each thread's slab
// [z0, z1) of planes:
// - spreading (when `spread`): before the thread steps plane z, the meshes whose
//   first support plane is z spread into the planes z … of the slab (a mesh that
//   reaches into the next slab is spread there by that thread, at the start of its
//   slab, with the meshes that began below it or across the periodic seam); every
//   row block is reset to the static field just before the first term reaches it.
//   A cell therefore receives its terms ordered by how many planes below it their
//   mesh begins (most first), then by mesh: an order of the geometry alone, the same
//   for any number of threads. The force rows are written right before the fluid
//   reads them.
// - interpolation: on each plane as it becomes final, u(t+1) with the half-force
//   shift on the row blocks spreading marked, and then the gather at the nodes of
//   every mesh whose support planes all lie strictly inside the slab and end at this
//   plane (their u was computed by this thread a few planes ago: it is still in the
//   caches). The other meshes (across a slab boundary or the periodic seam) are
//   left for after the step.
template <class FluidT, ibm::Stencil S>
struct PlaneCoupling final : fluid::PlaneHook {
  using K = ibm::Kernel<S>;
  const FluidT& fl;
  const ibm::Domain& dom;
  const std::vector<std::pair<int32_t, Mesh*>>& list;
  double* F = nullptr;
  const double* body = nullptr;
  ibm::Marks mk;
  double* u = nullptr;
  uint8_t* gathered = nullptr;
  // Spreading: on, and the reset of the rows [r0, r1) the last step spread into
  // (empty when the field was rebuilt before the step).
  bool spread = false;
  std::function<void(int64_t, int64_t)> reset;
  // Support planes of each mesh: first b in [0, nz), last t (beyond nz - 1 where the
  // support wraps across a periodic seam); clipped at walls.
  std::vector<int64_t> b, t;
  // Meshes by first plane: by_first[first_at[z] .. first_at[z + 1]), and by last
  // plane (only those that do not wrap): by_last[last_at[z] .. last_at[z + 1]).
  std::vector<int32_t> by_first, first_at, by_last, last_at;
  // Per thread (a cache line each): seconds spreading and interpolating, and the
  // first plane of the slab not yet reset.
  struct alignas(64) Thread {
    double spread_s = 0.0, interp_s = 0.0, wait_s = 0.0;
    int64_t frontier = 0;
    // (first plane, mesh, last plane in the slab) of begin(), sized before the step:
    // nothing inside the parallel region allocates (an exception there is fatal).
    std::vector<std::array<int64_t, 3>> early;
  };
  std::vector<Thread> threads;
  int nteam = 1;  // threads of the step (team())
  SlabBalance* balance = nullptr;  // the split of the planes (prepared before the step)

  // The fields (F, body, mk, u, gathered) are set by the caller before the step.
  PlaneCoupling(const FluidT& fl_, const ibm::Domain& d, const std::vector<std::pair<int32_t, Mesh*>>& l,
                int nthreads)
      : fl(fl_), dom(d), list(l), threads(size_t(nthreads)) {
    const int64_t nz = dom.n[2], nm = int64_t(list.size());
    for (Thread& th : threads) th.early.reserve(size_t(nm));
    b.assign(size_t(nm), 0);
    t.assign(size_t(nm), 0);
    for (int64_t k = 0; k < nm; ++k) {
      const Mesh& m = *list[size_t(k)].second;
      // Kernel::first is monotone: every node's support lies in these planes.
      int64_t lo = K::first(m.zlo), hi = K::first(m.zhi) + K::width - 1;
      if (dom.periodic[2]) {
        const int64_t w = ((lo % nz) + nz) % nz;
        hi += w - lo;
        lo = w;
      } else {
        lo = std::max<int64_t>(lo, 0);
        hi = std::min<int64_t>(hi, nz - 1);
      }
      b[size_t(k)] = lo;
      t[size_t(k)] = hi;
    }
    index(b, by_first, first_at);
    index(t, by_last, last_at);
  }

  // Does every mesh span at most nz planes (so that its planes are distinct)?
  bool spans_fit() const {
    for (size_t k = 0; k < b.size(); ++k)
      if (t[k] - b[k] + 1 > dom.n[2]) return false;
    return true;
  }

  // Mesh indices grouped by plane key[k] (in mesh order within a plane); keys
  // beyond nz - 1 are left out.
  void index(const std::vector<int64_t>& key, std::vector<int32_t>& by, std::vector<int32_t>& at) const {
    const int64_t nz = dom.n[2];
    at.assign(size_t(nz + 1), 0);
    for (int64_t v : key)
      if (v < nz) ++at[size_t(v + 1)];
    for (int64_t z = 0; z < nz; ++z) at[size_t(z + 1)] += at[size_t(z)];
    by.assign(size_t(at[size_t(nz)]), 0);
    std::vector<int32_t> fill(at.begin(), at.end() - 1);
    for (size_t k = 0; k < key.size(); ++k)
      if (key[k] < nz) by[size_t(fill[size_t(key[k])]++)] = int32_t(k);
  }

  Thread& me() {
    int i = 0;
#ifdef _OPENMP
    i = omp_get_thread_num();
#endif
    return threads[size_t(i)];
  }

  void team(int n) override { nteam = n; }
  void slab(int t, int n, int64_t nz, int64_t& z0, int64_t& z1) override { balance->slab(t, n, nz, z0, z1); }
  void began(int t, int n, double seconds) override { balance->record_begin(t, n, seconds); }
  void timed(int t, int n, int64_t z, double seconds) override { balance->record(t, n, z, seconds); }
  void waited(int, int, double seconds) override { me().wait_s += seconds; }

  // Resets the planes [frontier, q] of this thread's slab (q < z1).
  void ensure_reset(Thread& th, int64_t q) {
    if (q < th.frontier) return;
    if (reset) reset(th.frontier * dom.n[1], (q + 1) * dom.n[1]);
    th.frontier = q + 1;
  }

  void spread_mesh(Thread& th, int64_t k, int64_t lo, int64_t hi) {
    ensure_reset(th, hi);
    const Mesh& m = *list[size_t(k)].second;
    // A mesh whose every support plane is in [lo, hi] spreads unrestricted (the
    // same writes, without the per-node test of the range): most meshes.
    const bool whole = b[size_t(k)] >= lo && t[size_t(k)] <= hi;
    ibm::spread_planes<S>(dom, m.x.data(), m.scratch.data(), m.nodes(), m.order.data(), F, whole ? 0 : lo,
                          whole ? 0 : hi + 1, mk);
  }

  void begin(int64_t z0, int64_t z1) override {
    Thread& th = me();
    th.frontier = z0;
    if (!spread) return;
    const auto c0 = std::chrono::steady_clock::now();
    // Meshes that began below the slab or across the seam: by first plane
    // (unwrapped below z0), then by mesh.
    const int64_t nz = dom.n[2];
    std::vector<std::array<int64_t, 3>>& early = th.early;  // (first plane, mesh, last plane in the slab)
    early.clear();
    for (size_t k = 0; k < b.size(); ++k) {
      if (b[k] < z0 && t[k] >= z0)
        early.push_back({b[k], int64_t(k), std::min(t[k], z1 - 1)});
      else if (t[k] >= nz && t[k] - nz >= z0)
        early.push_back({b[k] - nz, int64_t(k), std::min(t[k] - nz, z1 - 1)});
    }
    std::sort(early.begin(), early.end());
    for (const auto& e : early) spread_mesh(th, e[1], z0, e[2]);
    th.spread_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  }

  void before(int64_t z, int64_t, int64_t z1) override {
    if (!spread) return;
    Thread& th = me();
    const auto c0 = std::chrono::steady_clock::now();
    for (int32_t j = first_at[size_t(z)]; j < first_at[size_t(z + 1)]; ++j) {
      const int32_t k = by_first[size_t(j)];
      spread_mesh(th, k, z, std::min(t[size_t(k)], z1 - 1));
    }
    ensure_reset(th, z);
    th.spread_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  }

  void plane(int64_t z, int64_t z0, int64_t z1) override {
    Thread& th = me();
    const auto c0 = std::chrono::steady_clock::now();
    const int64_t nx = dom.n[0], ny = dom.n[1];
    for (int64_t y = 0; y < ny; ++y) {
      const int64_t row = y + ny * z;
      if (mk.row[row] != mk.stamp) continue;
      fl.new_row_moments_blocks(y, z, F + 3 * row * nx, body, u + 3 * row * nx, mk.bits[row], mk.shift);
    }
    for (int32_t j = last_at[size_t(z)]; j < last_at[size_t(z + 1)]; ++j) {
      const int32_t k = by_last[size_t(j)];
      if (b[size_t(k)] <= z0 || z >= z1 - 1) continue;
      Mesh& m = *list[size_t(k)].second;
      ibm::interpolate_field<S>(dom, m.x.data(), m.nodes(), m.order.data(), u, m.vnext.data());
      gathered[k] = 1;
    }
    th.interp_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  }
};

}  // namespace

int64_t Simulation::fluid_step_coupled(const ibm::Domain& dom, const MeshList& list, int nthreads,
                                       double& spread_seconds, double& interp_seconds, double& wait_seconds) {
  gathered_.assign(list.size(), 0);
  for (const auto& [id, m] : list) {
    (void)id;
    m->vnext.resize(m->x.size());
  }
  return with_fluid([&](auto& fl) {
    return ibm::dispatch(stencil_, [&](auto tag) {
      PlaneCoupling<std::decay_t<decltype(fl)>, decltype(tag)::value> hook(fl, dom, list, nthreads);
      // Spreading inside the step needs each mesh's planes distinct (a mesh
      // spanning more than the axis, in a thin periodic box, spreads before).
      const auto c0 = std::chrono::steady_clock::now();
      hook.spread = hook.spans_fit();
      if (hook.spread) {
        const bool incremental = force_incremental_;  // (prepare_spread rebuilds otherwise)
        const uint64_t old = prepare_spread();
        if (incremental) hook.reset = [this, old](int64_t r0, int64_t r1) { reset_spread_rows(r0, r1, old); };
      } else {
        spread_meshes(dom, list, nthreads);
      }
      const double before = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
      // (After the set-up above, which may move the fields.)
      hook.F = force_.data();
      hook.body = body_.data();
      hook.mk = ibm::Marks{row_mark_.data(), row_bits_.data(), stamp_, block_shift_};
      hook.u = ucache_.data();
      hook.gathered = gathered_.data();
      slab_balance_.prepare(nthreads, dom.n[2]);
      hook.balance = &slab_balance_;
      const int64_t bad = fl.step(relax_, hook.F, body_.data(), threads_, &hook);
      slab_balance_.update();
      if (bad < 0) force_incremental_ = true;
      double sp = 0.0, ip = 0.0, wt = 0.0;
      for (const auto& th : hook.threads) {
        sp += th.spread_s;
        ip += th.interp_s;
        wt += th.wait_s;
      }
      spread_seconds = before + sp / double(hook.nteam);
      interp_seconds = ip / double(hook.nteam);
      wait_seconds = wt / double(hook.nteam);
      return bad;
    });
  });
}

// Viscous coupling (seed section 6.4) in place of eq. 6.12's no slip: on entry vnext
// holds u(x(t), t+1) interpolated, force the forces spread this step, F_c − R: the
// model and host forces F_c less the reaction R of the last update (so F_c is
// force + R, to a rounding of the larger of the two). The nodes' momentum obeys
// m dv/dt = F_c + F_f − Γ (v − u) (eq. 6.15; F_f the Langevin force of a temperature,
// variance 2 kT Γ per component and step), integrated with the drag implicit:
//   v(t+1) = (m v(t) + F_c + F_f + Γ u) / (m + Γ) = (u + (F_c + F_f + m v(t)) / Γ) / (1 + m / Γ),
// which is stable for any Γ and m (so also for m → 0, eq. 6.19: v = u + (F_c + F_f)/Γ,
// and Γ → ∞, eq. 6.6: v = u). The fluid received F_c this step; the rest of the
// reaction to drag and noise, −m (v(t+1) − v(t)), is the momentum the nodes took,
// and the next step spreads it (`reaction`): total momentum is conserved, one step
// late (the noise too: eq. 6.16 spreads −(F_d + F_f) = F_c − m dv/dt).
void Simulation::viscous_update(int32_t id, Mesh& m) const {
  const double mu = 1.0 / m.friction, mass = m.node_mass, den = 1.0 + mass * mu;
  const bool inertia = !m.reaction.empty();
  const bool thermal = relax_.kT > 0.0 && mu > 0.0;
  // F_f: the seed's node stream, one sub-stream per mesh, counter (step · nodes + node) · 3 + a.
  const uint64_t start = thermal
                             ? fluid::noise::stream_start(
                                   relax_.seed, fluid::noise::kNodeStream ^ uint64_t(uint32_t(id)))
                             : 0;
  const double amp = thermal ? std::sqrt(2.0 * relax_.kT * m.friction) : 0.0;
  const uint64_t c0 = relax_.noise_step * uint64_t(m.x.size());
  for (size_t i = 0; i < m.x.size(); ++i) {
    double fc = m.force[i] + (inertia ? m.reaction[i] : 0.0);
    if (thermal) fc += amp * fluid::noise::unit(start, c0 + i);
    const double vn = (m.vnext[i] + mu * (fc + mass * m.v[i])) / den;
    if (inertia) m.reaction[i] = mass * (vn - m.v[i]);
    m.vnext[i] = vn;
  }
  // A mass set back to 0: the reaction it owed was spread this step, and none is left.
  if (inertia && mass == 0.0) std::vector<double>().swap(m.reaction);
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
                                                    m.vnext.data());
      });
    if (m.viscous()) viscous_update(list[size_t(k)].first, m);
    // (The step's velocities went to vnext: a step that fails leaves v as it was.)
    std::swap(m.v, m.vnext);
    for (size_t i = 0; i < m.x.size(); ++i) m.x[i] += m.v[i];
    const double* v = m.v.data();
    speed2 = std::max(speed2, node_max(m.nodes(), 0.0, [v](int64_t i) {
                        const double* w = v + 3 * i;
                        return w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
                      }));
  }
  return speed2;
}

}  // namespace lbib::sim
