// The split of the planes between the threads of a coupled step
// (lib/sim/slab_balance.hpp), driven by modelled plane times: plane z stepped by
// thread t takes cost[z] / speed[t].
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "sim/slab_balance.hpp"

namespace {

using lbib::sim::SlabBalance;

// Runs `steps` steps of n threads over the planes with costs cost[z] (seconds of a
// thread of speed 1), thread t running at speed[t], each plane's time scaled by
// (1 + noise·ξ) with ξ uniform in [−1, 1] and, with probability spike_p, multiplied
// by spike (the thread preempted during that plane); thread t > 0 spends
// begin_cost[t] in begin() (meshes reaching into its slab from below). Returns the
// cuts after every step.
struct Extra {
  std::vector<double> begin_cost;
  double spike_p = 0.0, spike = 1.0;
};
std::vector<std::vector<int64_t>> run(SlabBalance& b, int n, const std::vector<double>& cost,
                                      const std::vector<double>& speed, int steps, double noise = 0.0,
                                      unsigned seed = 1, const Extra& extra = Extra{}) {
  const int64_t nz = int64_t(cost.size());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xi(-1.0, 1.0);
  std::vector<std::vector<int64_t>> history;
  for (int s = 0; s < steps; ++s) {
    b.prepare(n, nz);
    for (int t = 0; t < n; ++t) {
      int64_t z0 = 0, z1 = 0;
      b.slab(t, n, nz, z0, z1);
      if (size_t(t) < extra.begin_cost.size()) b.record_begin(t, n, extra.begin_cost[size_t(t)] / speed[size_t(t)]);
      for (int64_t z = z0; z < z1; ++z) {
        double sec = cost[size_t(z)] / speed[size_t(t)] * (1.0 + noise * xi(rng));
        if (extra.spike_p > 0.0 && 0.5 * (1.0 + xi(rng)) < extra.spike_p) sec *= extra.spike;
        b.record(t, n, z, sec);
      }
    }
    b.update();
    history.push_back(b.cuts());
  }
  return history;
}

double slab_time(const std::vector<double>& cost, int64_t z0, int64_t z1, double speed) {
  double s = 0.0;
  for (int64_t z = z0; z < z1; ++z) s += cost[size_t(z)];
  return s / speed;
}

TEST(SlabBalance, StartsEvenAndStaysEvenForEqualThreads) {
  SlabBalance b;
  const std::vector<double> cost(64, 1e-4);
  const auto h = run(b, 2, cost, {1.0, 1.0}, 50);
  for (const auto& c : h) EXPECT_EQ(c, (std::vector<int64_t>{0, 32, 64}));
  // Three threads over 64 planes: t·64/3.
  SlabBalance b3;
  const auto h3 = run(b3, 3, cost, {1.0, 1.0, 1.0}, 20);
  EXPECT_EQ(h3.back(), (std::vector<int64_t>{0, 21, 42, 64}));
}

// A thread 1.5× slower (a busier core) gets fewer planes, until the times differ by
// less than what one plane moved would change; then the split stays.
TEST(SlabBalance, SlowerThreadGetsFewerPlanesAndTheSplitSettles) {
  SlabBalance b;
  const std::vector<double> cost(64, 1e-4);
  const auto h = run(b, 2, cost, {1.0 / 1.5, 1.0}, 200);
  // Equal times at 1.5 c = 64 − c: c = 25.6.
  const int64_t c = h.back()[1];
  EXPECT_GE(c, 25);
  EXPECT_LE(c, 26);
  for (size_t s = 100; s < h.size(); ++s) EXPECT_EQ(h[s], h.back()) << "step " << s;
  // One plane per step at most, and no overshoot past the balance (a plane moved to
  // the faster thread is still estimated at its cost on the slower one for a few
  // steps, which can only hold the boundary back).
  for (size_t s = 1; s < h.size(); ++s) {
    EXPECT_LE(std::abs(h[s][1] - h[s - 1][1]), 1);
    EXPECT_LE(h[s][1], h[s - 1][1]);
    EXPECT_GE(h[s][1], 25);
  }
  const double t0 = slab_time(cost, 0, c, 1.0 / 1.5), t1 = slab_time(cost, c, 64, 1.0);
  EXPECT_LT(std::abs(t0 - t1), 1.5e-4 + 1e-4);  // within one plane of each thread
  // Every step recorded on the prepared split.
  EXPECT_EQ(b.steps(), 200);
}

// Meshes only in the lower half of the box: planes there cost 5×. The split moves
// to equal work (not equal planes).
TEST(SlabBalance, FollowsUnevenWorkAlongZ) {
  SlabBalance b;
  std::vector<double> cost(64, 1e-4);
  for (int z = 0; z < 32; ++z) cost[size_t(z)] = 5e-4;
  const auto h = run(b, 2, cost, {1.0, 1.0}, 300);
  const int64_t c = h.back()[1];
  // 5 c = 5·32 + (c − 32)... equal times: 5c = (32 − c)·5 + 32 → c = 19.2 .
  EXPECT_GE(c, 18);
  EXPECT_LE(c, 20);
  const double even = std::max(slab_time(cost, 0, 32, 1.0), slab_time(cost, 32, 64, 1.0));
  const double now = std::max(slab_time(cost, 0, c, 1.0), slab_time(cost, c, 64, 1.0));
  EXPECT_LT(now, 0.65 * even);  // 0.6 at the optimum
}

// One plane far heavier than the rest (a mesh's spreading is charged to its first
// plane): no split balances the threads. With the boundary beside it, either side
// leaves a difference above the hysteresis; the boundary must rest on the better
// side (the heavy plane with the lighter thread) instead of flipping every step.
TEST(SlabBalance, RestsBesideAHeavyPlane) {
  SlabBalance b;
  std::vector<double> cost(64, 1e-4);
  cost[20] += 3e-3;  // 30 planes' worth
  const auto h = run(b, 2, cost, {1.0, 1.0}, 400);
  // c = 21: times 51 and 43 (in 1e-4 s); c = 20: 20 and 74. Equal times would need
  // c = 17 (the heavy plane with thread 0) or c = 47 (with thread 1): neither side.
  EXPECT_EQ(h.back()[1], 21);
  int turns = 0, last = 0;
  for (size_t s = 1; s < h.size(); ++s) {
    const int d = int(h[s][1] - h[s - 1][1]);
    if (d != 0) {
      turns += last != 0 && d != last;
      last = d;
    }
  }
  EXPECT_LE(turns, 2) << "the boundary flips beside the heavy plane";
  for (size_t s = 200; s < h.size(); ++s) EXPECT_EQ(h[s][1], 21) << "step " << s;
}

// Noise of ±60 % per plane and step (uniform) on equal threads. A slab's estimated
// time (32 planes, each smoothed with weight 1/8) scatters by
// 0.6/√3 · √(w/(2 − w)) / √32 = 1.6 % of itself, the difference of two by 2.2 %; a
// move needs the two estimates a plane and a half apart (4.7 % of a slab: a gain of
// half a plane, the hysteresis, after the plane it moves), 2.1 standard deviations:
// moves in fewer than 5 % of the steps (without the hysteresis a plane apart would
// do, 1.4 standard deviations, about 11 %), and stays within two planes of even
// (excursions of 3.1 % of a slab per plane: 2 planes ≈ 3 standard deviations).
TEST(SlabBalance, NoiseAloneMovesLittle) {
  SlabBalance b;
  const std::vector<double> cost(64, 1e-4);
  const auto h = run(b, 2, cost, {1.0, 1.0}, 2000, 0.60, 7u);
  int moves = 0;
  for (size_t s = 0; s < h.size(); ++s) {
    EXPECT_GE(h[s][1], 30);
    EXPECT_LE(h[s][1], 34);
    moves += s > 0 && h[s][1] != h[s - 1][1];
  }
  EXPECT_LT(moves, 100);
}

// A thread preempted during single planes (probability 0.002 per plane and step, 50
// times the plane's time: ~7 such planes in 50 steps, each worth 50 planes): the
// clamp to 4× the estimate keeps one such sample from raising a slab's estimate by
// more than 0.375 of a plane, below what a move needs (a plane and a half apart), so
// the split stays within a plane of even and rarely moves.
TEST(SlabBalance, PreemptedPlanesDoNotMoveTheSplit) {
  SlabBalance b;
  const std::vector<double> cost(64, 1e-4);
  Extra ex;
  ex.spike_p = 0.002;
  ex.spike = 50.0;
  const auto h = run(b, 2, cost, {1.0, 1.0}, 2500, 0.05, 3u, ex);
  int moves = 0;
  for (size_t s = 0; s < h.size(); ++s) {
    EXPECT_GE(h[s][1], 31);
    EXPECT_LE(h[s][1], 33);
    moves += s > 0 && h[s][1] != h[s - 1][1];
  }
  EXPECT_LT(moves, 25);  // 1 %
}

// The spreading of meshes that reach into a slab from below is timed apart (begin())
// and counts for that slab without moving with its planes: thread 1 with 10 planes'
// worth of it balances at 64 − c + 10 = c, c = 37.
TEST(SlabBalance, BeginCostStaysWithItsSlab) {
  SlabBalance b;
  const std::vector<double> cost(64, 1e-4);
  Extra ex;
  ex.begin_cost = {0.0, 10e-4};
  const auto h = run(b, 2, cost, {1.0, 1.0}, 200, 0.0, 1u, ex);
  EXPECT_EQ(h.back()[1], 37);
  for (size_t s = 50; s < h.size(); ++s) EXPECT_EQ(h[s][1], 37) << "step " << s;
}

// A very slow thread keeps kMinPlanes planes; three threads with a slow middle one:
// both of its boundaries move in.
TEST(SlabBalance, KeepsTheMinimumSlabAndBalancesEveryBoundary) {
  SlabBalance b;
  const std::vector<double> cost(64, 1e-4);
  const auto h = run(b, 2, cost, {1.0, 0.01}, 200);
  EXPECT_EQ(h.back()[1], 64 - SlabBalance::kMinPlanes);
  SlabBalance b3;
  const auto h3 = run(b3, 3, cost, {1.0, 0.5, 1.0}, 300);
  // Equal times with the middle at half speed: 25.6, 12.8, 25.6 planes.
  EXPECT_GE(h3.back()[1], 25);
  EXPECT_LE(h3.back()[1], 26);
  EXPECT_GE(h3.back()[2], 38);
  EXPECT_LE(h3.back()[2], 39);
  // A slab that loses planes at both ends in the same updates stops at the minimum.
  for (const auto& speeds : {std::vector<double>{1.0, 0.01, 1.0}, std::vector<double>{1.0, 0.01, 0.01, 1.0}}) {
    SlabBalance bm;
    const int n = int(speeds.size());
    const auto hm = run(bm, n, cost, speeds, 400);
    for (const auto& c : hm)
      for (int t = 0; t < n; ++t) EXPECT_GE(c[size_t(t) + 1] - c[size_t(t)], SlabBalance::kMinPlanes);
    for (int t = 1; t + 1 < n; ++t) EXPECT_EQ(hm.back()[size_t(t) + 1] - hm.back()[size_t(t)], SlabBalance::kMinPlanes);
    // the fast outer threads share the rest evenly (within one plane each)
    const int64_t first = hm.back()[1], last = 64 - hm.back()[size_t(n) - 1];
    EXPECT_LE(std::abs(first - last), 1);
  }
}

// Fewer planes than kMinPlanes per thread (thin boxes, slabs of 0 or 1 plane): the
// even split stays, whatever the times. (No slab of the even split has more than
// kMinPlanes planes there, so none could give one away anyway; the check in
// update() also keeps the time per plane of an empty slab out of the arithmetic.)
TEST(SlabBalance, ThinBoxesKeepTheEvenSplit) {
  SlabBalance b;
  const std::vector<double> cost(3, 1e-4);
  for (const auto& c : run(b, 4, cost, {0.1, 1.0, 1.0, 0.1}, 50)) EXPECT_EQ(c, (std::vector<int64_t>{0, 0, 1, 2, 3}));
  SlabBalance b2;
  const std::vector<double> cost7(7, 1e-4);
  for (const auto& c : run(b2, 4, cost7, {0.1, 1.0, 1.0, 1.0}, 50)) EXPECT_EQ(c, (std::vector<int64_t>{0, 1, 3, 5, 7}));
}

// Off: the even split, whatever the times; a fixed split is used as given (and only
// for the team and box it was made for); a new team size starts even again.
TEST(SlabBalance, OffFixedAndNewTeams) {
  const std::vector<double> cost(64, 1e-4);
  SlabBalance off;
  off.enable(false);
  EXPECT_FALSE(off.enabled());
  for (const auto& c : run(off, 2, cost, {0.5, 1.0}, 50)) EXPECT_EQ(c, (std::vector<int64_t>{0, 32, 64}));

  SlabBalance fixed;
  fixed.fix({0, 5, 64});
  for (const auto& c : run(fixed, 2, cost, {0.5, 1.0}, 20)) EXPECT_EQ(c, (std::vector<int64_t>{0, 5, 64}));
  // For 3 threads the fixed cuts do not fit: even.
  EXPECT_EQ(run(fixed, 3, cost, {1.0, 1.0, 1.0}, 1).back(), (std::vector<int64_t>{0, 21, 42, 64}));
  fixed.fix({});
  EXPECT_EQ(run(fixed, 2, cost, {1.0, 1.0}, 1).back(), (std::vector<int64_t>{0, 32, 64}));

  // Balanced with 2 threads, then 3: the 3-thread split starts from the even one.
  SlabBalance b;
  run(b, 2, cost, {0.5, 1.0}, 100);
  EXPECT_NE(b.cuts()[1], 32);
  b.prepare(3, 64);
  EXPECT_EQ(b.cuts(), (std::vector<int64_t>{0, 21, 42, 64}));
  // Planes timed without slab() having served the prepared split (a hook that does
  // not forward it) move costs but do not count as balanced steps.
  const int64_t before = b.steps();
  b.prepare(3, 64);
  for (int64_t z = 0; z < 64; ++z) b.record(int(z * 3 / 64), 3, z, 1e-4);
  b.update();
  EXPECT_EQ(b.steps(), before);
  // A team of another size than prepared gets the even split and records nothing.
  int64_t z0 = -1, z1 = -1;
  b.slab(1, 4, 64, z0, z1);
  EXPECT_EQ(z0, 16);
  EXPECT_EQ(z1, 32);
  b.record(0, 4, 0, 1.0);
  b.update();  // no plane timed by the prepared team: nothing moves
  EXPECT_EQ(b.cuts(), (std::vector<int64_t>{0, 21, 42, 64}));
}

}  // namespace
