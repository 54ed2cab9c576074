// The split of the planes between the threads of a coupled step
// (lib/sim/slab_balance.hpp), driven by modelled thread times: each thread's time
// is the sum of the costs of its planes divided by its speed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "sim/slab_balance.hpp"

namespace {

using lbib::sim::SlabBalance;

// Runs `steps` steps of n threads over the planes with costs cost[z] (seconds of a
// thread of speed 1), thread t running at speed[t], times scaled by (1 + noise·ξ)
// with ξ uniform in [−1, 1]; returns the cuts after every step.
std::vector<std::vector<int64_t>> run(SlabBalance& b, int n, const std::vector<double>& cost,
                                      const std::vector<double>& speed, int steps, double noise = 0.0,
                                      unsigned seed = 1) {
  const int64_t nz = int64_t(cost.size());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xi(-1.0, 1.0);
  std::vector<std::vector<int64_t>> history;
  for (int s = 0; s < steps; ++s) {
    b.prepare(n, nz);
    for (int t = 0; t < n; ++t) {
      int64_t z0 = 0, z1 = 0;
      b.slab(t, n, nz, z0, z1);
      double sec = 0.0;
      for (int64_t z = z0; z < z1; ++z) sec += cost[size_t(z)];
      b.record(t, n, sec / speed[size_t(t)] * (1.0 + noise * xi(rng)));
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
  // One plane per step at most, and straight there: no overshoot past the balance
  // (each move corrects the smoothed times by the plane it moved).
  for (size_t s = 1; s < h.size(); ++s) {
    EXPECT_LE(std::abs(h[s][1] - h[s - 1][1]), 1);
    EXPECT_LE(h[s][1], h[s - 1][1]);
    EXPECT_GE(h[s][1], 25);
  }
  const double t0 = slab_time(cost, 0, c, 1.0 / 1.5), t1 = slab_time(cost, c, 64, 1.0);
  EXPECT_LT(std::abs(t0 - t1), 1.5e-4 + 1e-4);  // within one plane of each thread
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

// Noise of ±10 % per step (uniform) on equal threads. The smoothed times (weight 1/8)
// scatter by 0.1/√3 · √(w/(2 − w)) = 1.5 % of a slab's time each, 2.1 % their
// difference, while a move needs a difference of one plane of each thread (6.25 %
// of a slab of 32 planes): moves are rare, and pulled back. The split stays within
// two planes of even, and moves in fewer than 5 % of the steps.
TEST(SlabBalance, NoiseAloneMovesLittle) {
  SlabBalance b;
  const std::vector<double> cost(64, 1e-4);
  const auto h = run(b, 2, cost, {1.0, 1.0}, 2000, 0.10, 7u);
  int moves = 0;
  for (size_t s = 0; s < h.size(); ++s) {
    EXPECT_GE(h[s][1], 30);
    EXPECT_LE(h[s][1], 34);
    moves += s > 0 && h[s][1] != h[s - 1][1];
  }
  EXPECT_LT(moves, 100);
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
}

// Fewer planes than kMinPlanes per thread (thin boxes, slabs of 0 or 1 plane): the
// even split stays, whatever the times.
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
  // A team of another size than prepared gets the even split and records nothing.
  int64_t z0 = -1, z1 = -1;
  b.slab(1, 4, 64, z0, z1);
  EXPECT_EQ(z0, 16);
  EXPECT_EQ(z1, 32);
  b.record(0, 4, 1.0);
  b.update();  // no thread of the prepared team recorded: nothing moves
  EXPECT_EQ(b.cuts(), (std::vector<int64_t>{0, 21, 42, 64}));
}

}  // namespace
