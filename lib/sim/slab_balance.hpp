// The split of the z planes into one slab per thread for the coupled fluid step
// (lib/sim/coupling.cpp), moved towards equal times from the threads' measured
// times of the steps before.
//
// Why: the coupled step gives each thread one slab and waits for all of them at a
// barrier halfway. An even split waits for whichever thread has more meshes in its
// slab or runs on the busier core (on the 2-core test VM one thread waited 0.3–1.1 ms
// of a 4.3 ms fused step, 200-step averages, depending on which core it ran on). The
// results do not depend on the split (every cell receives its spreading terms in an
// order of the geometry alone, tests/validation/test_suspension_coupling.cpp), so
// the split may follow the timing.
//
// Rule: each thread's time per step is smoothed (exponential average, weight
// kWeight of the newest step); a boundary between threads t and t + 1 moves by one
// plane per step, the slower thread giving a plane to the other, while the smoothed
// difference is more than kHysteresis times what moving one plane changes it by
// (the two threads' mean times per plane, summed). A move corrects the smoothed
// times by that plane at once, so the split goes straight to the balance without
// overshooting; noise of single steps rarely moves it (SlabBalance tests: ±10 %
// per step moves it in under 5 % of the steps, by at most 2 planes). Every slab
// keeps at least kMinPlanes planes. A change of the thread count or of nz, and
// enable() or fix(), start from the even (or the fixed) split again.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

namespace lbib::sim {

class SlabBalance {
 public:
  static constexpr double kWeight = 0.125;
  static constexpr double kHysteresis = 1.0;
  static constexpr int64_t kMinPlanes = 2;

  // Off: the even split every step (LBIB_OPT_SLAB_BALANCE = 0).
  void enable(bool on) {
    if (on == enabled_) return;
    enabled_ = on;
    n_ = -1;  // re-initialise at the next prepare()
  }
  bool enabled() const { return enabled_; }

  // Before a step with n threads over nz planes (outside the parallel region).
  void prepare(int n, int64_t nz) { resize(n, nz); }

  // The slab [z0, z1) of thread t of n over nz planes (any thread, during the step):
  // the prepared split, or the even one if the team is not the prepared size.
  void slab(int t, int n, int64_t nz, int64_t& z0, int64_t& z1) const {
    if (n == n_ && nz == nz_) {
      z0 = cut_[size_t(t)];
      z1 = cut_[size_t(t) + 1];
    } else {
      z0 = int64_t(t) * nz / n;
      z1 = int64_t(t + 1) * nz / n;
    }
  }

  // Thread t of n took `seconds` for its slab (up to the barrier) in the step just
  // taken with the prepared split (each thread its own t, during the step); then
  // update() after the step.
  void record(int t, int n, double seconds) {
    if (n != n_ || t < 0 || t >= n) return;
    last_[size_t(t)] = seconds;
  }

  // Moves the boundaries after a step in which every thread recorded its time.
  void update() {
    // (With fewer than kMinPlanes planes per thread the even split stays: no slab
    // could give one away, and an empty slab has no time per plane.)
    if (n_ < 2 || !enabled_ || !fixed_.empty() || nz_ < kMinPlanes * n_) return;
    for (int t = 0; t < n_; ++t)
      if (!(last_[size_t(t)] >= 0.0)) return;  // a thread did not record: leave the split
    for (int t = 0; t < n_; ++t) {
      double& e = avg_[size_t(t)];
      e = e < 0.0 ? last_[size_t(t)] : (1.0 - kWeight) * e + kWeight * last_[size_t(t)];
      last_[size_t(t)] = -1.0;
    }
    for (int t = 0; t + 1 < n_; ++t) {
      const int64_t na = planes(t), nb = planes(t + 1);
      const double ra = avg_[size_t(t)] / double(na), rb = avg_[size_t(t) + 1] / double(nb);
      const double d = avg_[size_t(t)] - avg_[size_t(t) + 1], one = ra + rb;
      if (d > kHysteresis * one && na > kMinPlanes) {
        --cut_[size_t(t) + 1];  // t gives its top plane to t + 1
        avg_[size_t(t)] -= ra;
        avg_[size_t(t) + 1] += rb;
      } else if (-d > kHysteresis * one && nb > kMinPlanes) {
        ++cut_[size_t(t) + 1];  // t + 1 gives its bottom plane to t
        avg_[size_t(t)] += ra;
        avg_[size_t(t) + 1] -= rb;
      }
    }
  }

  // A fixed split (n + 1 increasing cuts from 0 to nz) for every step with n threads
  // over nz planes, instead of the balanced one; empty: balanced again. For tests and
  // benchmarks (any split gives the same results).
  void fix(std::vector<int64_t> cuts) {
    fixed_ = std::move(cuts);
    n_ = -1;  // re-initialise at the next slab()
  }

  const std::vector<int64_t>& cuts() const { return cut_; }

 private:
  int64_t planes(int t) const { return cut_[size_t(t) + 1] - cut_[size_t(t)]; }

  void resize(int n, int64_t nz) {
    if (n == n_ && nz == nz_) return;
    n_ = n;
    nz_ = nz;
    const bool use_fixed = fixed_.size() == size_t(n) + 1 && fixed_.front() == 0 && fixed_.back() == nz &&
                           std::is_sorted(fixed_.begin(), fixed_.end());
    cut_.assign(size_t(n) + 1, 0);
    for (int t = 0; t <= n; ++t) cut_[size_t(t)] = use_fixed ? fixed_[size_t(t)] : int64_t(t) * nz / n;
    avg_.assign(size_t(n), -1.0);
    last_.assign(size_t(n), -1.0);
  }

  bool enabled_ = true;
  int n_ = -1;
  int64_t nz_ = -1;
  std::vector<int64_t> cut_, fixed_;
  std::vector<double> avg_, last_;
};

}  // namespace lbib::sim
