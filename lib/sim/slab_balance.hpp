// The split of the z planes into one slab per thread for the coupled fluid step
// (lib/sim/coupling.cpp), moved towards equal thread times by the planes' measured
// costs of the steps before (LBIB_OPT_SLAB_BALANCE).
//
// Why: the coupled step gives each thread one slab and waits for all of them at a
// barrier halfway. An even split waits for whichever thread has more meshes in its
// slab or runs on the busier core (on the 2-core test VM one thread waited 0.3–1.1 ms
// of a 4.3 ms fused step, 200-step averages, depending on which core it ran on). The
// results do not depend on the split (every cell receives its spreading terms in an
// order of the geometry alone, tests/validation/test_suspension_coupling.cpp), so
// the split may follow the timing.
//
// Rule: each thread times each plane it steps (PlaneHook::timed: the rows, the
// spreading of the meshes that begin there and, from the slab's third plane on, the
// velocities and gathers of the plane below) and, apart, its begin() (the spreading of
// the meshes that reach into the slab from below: a cost of the slab's lower boundary,
// which does not move with a plane). Each cost is smoothed over the steps (exponential
// average, weight kWeight of the newest; a sample is first clamped to kClamp times the
// estimate, so that a thread preempted during one plane does not move the boundary). A
// boundary between threads t and t + 1 moves by one plane per step when that lowers
// the larger of the two slabs' estimated times (planes plus begin()) by more than
// kHysteresis of the two slabs' mean plane cost. The costs are per plane, not per
// thread, so a plane far heavier than the others (a mesh's spreading is timed on its
// first plane) is weighed as it is: the boundary rests on the better side of it
// instead of flipping. A plane moved to a faster (or slower) thread is timed there
// from the next step on, so a difference in speed between the cores is followed too.
// No move takes a slab below kMinPlanes planes; with fewer than kMinPlanes planes per
// thread the even split stays. A change of the thread count or of nz, and enable() or
// fix(), start from the even (or the fixed) split again.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "fluid/fluid.hpp"

namespace lbib::sim {

class SlabBalance {
 public:
  static constexpr double kWeight = 0.125;
  static constexpr double kHysteresis = 0.5;
  static constexpr double kClamp = 4.0;
  static constexpr int64_t kMinPlanes = 2;

  // Off: the even split every step (LBIB_OPT_SLAB_BALANCE = 0).
  void enable(bool on) {
    if (on == enabled_) return;
    enabled_ = on;
    n_ = -1;  // re-initialise at the next prepare()
  }
  bool enabled() const { return enabled_; }

  // Before a step with n threads over nz planes (outside the parallel region).
  void prepare(int n, int64_t nz) {
    resize(n, nz);
    std::fill(served_.begin(), served_.end(), 0);
    std::fill(sample_.begin(), sample_.end(), -1.0);
    std::fill(begin_sample_.begin(), begin_sample_.end(), 0.0);
  }

  // The slab [z0, z1) of thread t of n over nz planes (any thread, during the step):
  // the prepared split, or the even one if the team is not the prepared size.
  void slab(int t, int n, int64_t nz, int64_t& z0, int64_t& z1) const {
    if (n == n_ && nz == nz_) {
      z0 = cut_[size_t(t)];
      z1 = cut_[size_t(t) + 1];
      served_[size_t(t)] = 1;  // (each thread its own element)
    } else {
      z0 = fluid::even_cut(t, n, nz);
      z1 = fluid::even_cut(t + 1, n, nz);
    }
  }

  // Thread t of n took `seconds` for plane z in the step being taken (during the
  // step, by the thread that steps z: each plane its own element); update() after.
  void record(int t, int n, int64_t z, double seconds) {
    if (n != n_ || t < 0 || t >= n || z < 0 || z >= nz_) return;
    sample_[size_t(z)] = seconds;
  }

  // Thread t of n spent `seconds` in begin() (during the step, its own element).
  void record_begin(int t, int n, double seconds) {
    if (n != n_ || t < 0 || t >= n) return;
    begin_sample_[size_t(t)] = seconds;
  }

  // After a step in which every plane was timed: the costs, then the boundaries.
  void update() {
    if (n_ < 1) return;
    for (int64_t z = 0; z < nz_; ++z)
      if (!(sample_[size_t(z)] >= 0.0)) return;  // a plane was not timed: leave the split
    bool served = true;
    for (int t = 0; t < n_; ++t) served = served && served_[size_t(t)] != 0;
    if (served) ++steps_;
    auto smooth = [](double& c, double s) {
      if (c < 0.0) {
        c = s;
      } else {
        if (c > 0.0) s = std::min(s, kClamp * c);
        c = (1.0 - kWeight) * c + kWeight * s;
      }
    };
    for (int64_t z = 0; z < nz_; ++z) smooth(cost_[size_t(z)], sample_[size_t(z)]);
    for (int t = 0; t < n_; ++t) smooth(begin_cost_[size_t(t)], std::max(0.0, begin_sample_[size_t(t)]));
    if (n_ < 2 || !enabled_ || !fixed_.empty() || nz_ < kMinPlanes * n_) return;
    for (int t = 0; t + 1 < n_; ++t) {
      const int64_t lo = cut_[size_t(t)], mid = cut_[size_t(t) + 1], hi = cut_[size_t(t) + 2];
      const double pa = sum(lo, mid), pb = sum(mid, hi);
      const double a = pa + begin_cost_[size_t(t)], b = pb + begin_cost_[size_t(t) + 1], now = std::max(a, b);
      const double margin = kHysteresis * 0.5 * (pa / double(mid - lo) + pb / double(hi - mid));
      // t gives its top plane to t + 1, or t + 1 its bottom plane to t.
      const double down = cost_[size_t(mid - 1)], up = cost_[size_t(mid)];
      const bool can_down = mid - lo > kMinPlanes, can_up = hi - mid > kMinPlanes;
      const double if_down = can_down ? std::max(a - down, b + down) : now;
      const double if_up = can_up ? std::max(a + up, b - up) : now;
      if (if_down < now - margin && if_down <= if_up)
        --cut_[size_t(t) + 1];
      else if (if_up < now - margin)
        ++cut_[size_t(t) + 1];
    }
  }

  // Steps that ran on the prepared split with every plane timed (the hook forwarded
  // both calls; for tests).
  int64_t steps() const { return steps_; }

  // A fixed split (n + 1 increasing cuts from 0 to nz) for every step with n threads
  // over nz planes, instead of the balanced one (for another team size or box: the
  // even split; no balancing while a fixed split is set); empty: balanced again. For
  // tests and benchmarks (any split gives the same results).
  void fix(std::vector<int64_t> cuts) {
    fixed_ = std::move(cuts);
    n_ = -1;  // re-initialise at the next prepare()
  }

  const std::vector<int64_t>& cuts() const { return cut_; }

 private:
  double sum(int64_t z0, int64_t z1) const {
    double s = 0.0;
    for (int64_t z = z0; z < z1; ++z) s += cost_[size_t(z)];
    return s;
  }

  void resize(int n, int64_t nz) {
    if (n == n_ && nz == nz_) return;
    n_ = n;
    nz_ = nz;
    const bool use_fixed = fixed_.size() == size_t(n) + 1 && fixed_.front() == 0 && fixed_.back() == nz &&
                           std::is_sorted(fixed_.begin(), fixed_.end());
    cut_.assign(size_t(n) + 1, 0);
    for (int t = 0; t <= n; ++t) cut_[size_t(t)] = use_fixed ? fixed_[size_t(t)] : fluid::even_cut(t, n, nz);
    cost_.assign(size_t(nz), -1.0);
    sample_.assign(size_t(nz), -1.0);
    begin_cost_.assign(size_t(n), -1.0);
    begin_sample_.assign(size_t(n), 0.0);
    served_.assign(size_t(n), 0);
  }

  bool enabled_ = true;
  int n_ = -1;
  int64_t nz_ = -1;
  std::vector<int64_t> cut_, fixed_;
  std::vector<double> cost_, sample_;           // per plane: smoothed cost, this step's time
  std::vector<double> begin_cost_, begin_sample_;  // per thread: the same for begin()
  mutable std::vector<unsigned char> served_;  // per thread: slab() gave it the prepared split
  int64_t steps_ = 0;
};

}  // namespace lbib::sim
