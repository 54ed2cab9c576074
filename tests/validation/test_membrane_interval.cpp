// Multi-rate membranes (LBIB_OPT_MEMBRANE_INTERVAL): model forces evaluated every N
// steps and held in between. What is held and when it is evaluated, the order of
// the error it adds (first order in N - 1: the forces lag the positions by
// (N - 1)/2 steps on average), the stability limit it lowers (reported, not
// garbage), restarts mid-interval, and bad values.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sim_fixture.hpp"

namespace {

using lbib_test::Sim;

// A spherical Skalak capsule (radius 4, 162 vertices) in a periodic 20^3 box,
// started stretched into a volume-preserving ellipsoid (1.15 along x): it relaxes
// back on the time scale μ a / κS ≈ 130 steps.
int32_t relaxing_capsule(Sim& s, double ks, int64_t interval) {
  const double c[3] = {10.0, 10.0, 10.0};
  int32_t id = 0;
  EXPECT_EQ(lbib_mesh_add_sphere(s, c, 4.0, 2, &id), LBIB_OK) << lbib_last_error();
  EXPECT_EQ(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_SKALAK), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KS, ks), LBIB_OK);
  EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KALPHA, 5.0 * ks), LBIB_OK);
  int64_t nv = 0;
  EXPECT_EQ(lbib_mesh_get_size(s, id, &nv, nullptr), LBIB_OK);
  std::vector<double> x(static_cast<size_t>(3 * nv));
  EXPECT_EQ(lbib_mesh_copy_positions(s, id, x.data(), 3 * nv), LBIB_OK);
  const double stretch[3] = {1.15, 1.0 / std::sqrt(1.15), 1.0 / std::sqrt(1.15)};
  for (int64_t i = 0; i < nv; ++i)
    for (int a = 0; a < 3; ++a) {
      double& v = x[static_cast<size_t>(3 * i + a)];
      v = c[a] + stretch[a] * (v - c[a]);
    }
  EXPECT_EQ(lbib_mesh_set_positions(s, id, x.data(), 3 * nv), LBIB_OK);
  EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, interval), LBIB_OK);
  return id;
}

// A per-node array of a mesh (3 per node) through one of the lbib_mesh_copy_* calls.
std::vector<double> copy_nodes(const lbib_sim* s, int32_t id,
                               int32_t (*copy)(const lbib_sim*, int32_t, double*, int64_t)) {
  int64_t nv = 0;
  EXPECT_EQ(lbib_mesh_get_size(s, id, &nv, nullptr), LBIB_OK);
  std::vector<double> v(static_cast<size_t>(3 * nv));
  EXPECT_EQ(copy(s, id, v.data(), 3 * nv), LBIB_OK);
  return v;
}
std::vector<double> positions(const lbib_sim* s, int32_t id) { return copy_nodes(s, id, lbib_mesh_copy_positions); }
std::vector<double> forces(const lbib_sim* s, int32_t id) { return copy_nodes(s, id, lbib_mesh_copy_forces); }

double max_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0.0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::fabs(a[i] - b[i]));
  return d;
}

// The forces of a step are the model forces evaluated at the positions of the
// steps whose count is a multiple of N (and after a change from outside), plus the
// host forces of that step.
TEST(MembraneInterval, ForcesAreEvaluatedEveryNStepsAndHeld) {
  Sim s(20, 20, 20);
  const int32_t id = relaxing_capsule(s, 5e-3, 3);
  int64_t n = 0;
  ASSERT_EQ(lbib_sim_get_int(s, LBIB_OPT_MEMBRANE_INTERVAL, &n), LBIB_OK);
  EXPECT_EQ(n, 3);
  const size_t len = positions(s, id).size();
  std::vector<double> evaluated(len), host(len);
  for (size_t i = 0; i < len; ++i) host[i] = 1e-6 * std::cos(0.3 * double(i));
  for (int64_t step = 0; step < 12; ++step) {
    // Host forces are set every step (as a coupled host code does) and do not
    // make the model forces evaluate; new positions do, at once, off the beat.
    for (double& h : host) h *= -1.01;
    ASSERT_EQ(lbib_mesh_set_forces(s, id, host.data(), int64_t(len)), LBIB_OK);
    // Setting the interval it already has keeps the hold (a host that re-applies
    // its options every call).
    if (step == 10) {
      ASSERT_EQ(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, 3), LBIB_OK);
    }
    if (step == 7) {
      std::vector<double> x = positions(s, id);
      for (size_t i = 0; i < x.size(); i += 3) x[i] += 0.01;
      ASSERT_EQ(lbib_mesh_set_positions(s, id, x.data(), int64_t(x.size())), LBIB_OK);
    }
    const bool beat = step % 3 == 0 || step == 7;
    if (beat) {
      ASSERT_EQ(lbib_mesh_eval_forces(s, id, evaluated.data(), int64_t(len)), LBIB_OK);
    }
    ASSERT_EQ(lbib_sim_step(s, 1), LBIB_OK) << lbib_last_error();
    const std::vector<double> f = forces(s, id);
    double off = 0.0;
    for (size_t i = 0; i < len; ++i) off = std::max(off, std::fabs(f[i] - (evaluated[i] + host[i])));
    // Held exactly: the sum of the same two terms (round-off of one addition).
    EXPECT_LE(off, 1e-15) << "step " << step;
  }
  // And the held forces are not those of the current positions between beats.
  ASSERT_EQ(lbib_sim_step(s, 1), LBIB_OK);  // step 12: evaluated; 13 holds it
  ASSERT_EQ(lbib_mesh_eval_forces(s, id, evaluated.data(), int64_t(len)), LBIB_OK);
  const std::vector<double> before = evaluated;
  ASSERT_EQ(lbib_sim_step(s, 1), LBIB_OK);
  ASSERT_EQ(lbib_mesh_eval_forces(s, id, evaluated.data(), int64_t(len)), LBIB_OK);
  EXPECT_GT(max_diff(before, evaluated), 1e-9) << "the capsule relaxes: its forces change";
}

// N = 1 is the default step, bit for bit; N > 1 converges to it at first order in
// N - 1: the positions after 180 steps (a multiple of every N below) differ from
// the N = 1 run by e(N) ≈ (N - 1) e(2).
TEST(MembraneInterval, ErrorIsFirstOrderInTheHold) {
  const int steps = 180;
  auto run = [&](int64_t interval, bool set) {
    Sim s(20, 20, 20);
    const int32_t id = relaxing_capsule(s, 5e-3, 1);
    if (set) {
      EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, interval), LBIB_OK);
    }
    EXPECT_EQ(lbib_sim_step(s, steps), LBIB_OK) << lbib_last_error();
    return positions(s, id);
  };
  const std::vector<double> start = [&] {
    Sim s(20, 20, 20);
    return positions(s, relaxing_capsule(s, 5e-3, 1));
  }();
  const std::vector<double> ref = run(1, false);
  EXPECT_EQ(run(1, true), ref) << "N = 1 set explicitly is the default step";
  const double moved = max_diff(start, ref);
  ASSERT_GT(moved, 0.05) << "the capsule must relax visibly";
  const double e2 = max_diff(run(2, true), ref), e3 = max_diff(run(3, true), ref), e5 = max_diff(run(5, true), ref);
  std::printf("relaxation over %d steps moved nodes by %.3f; e(2) = %.3e, e(3) = %.3e, e(5) = %.3e\n", steps, moved,
              e2, e3, e5);
  EXPECT_GT(e2, 0.0);
  EXPECT_LT(e2, 0.02 * moved) << "a hold of one step is a small perturbation";
  // First order: the ratios are N - 1 up to the next order, (N - 1) Δt / τ ≈ 4/130.
  EXPECT_NEAR(e3 / e2, 2.0, 0.2);
  EXPECT_NEAR(e5 / e2, 4.0, 0.4);
}

// Explicit membrane forces are stable up to a stiffness of the order of the
// viscous damping per step; held for N steps they act like a step N times longer,
// so the limit on κS falls like 1/N (measured with this capsule over 300 steps:
// κS N ≲ 0.8 to 1.6). A membrane stable with every step evaluated fails held for
// 16 steps; the step reports it (EUNSTABLE, naming the interval) and, with the
// default rollback, returns to the last good state instead of leaving garbage.
TEST(MembraneInterval, HoldingStiffForcesTooLongIsReported) {
  const double ks = 0.2;
  for (int64_t n : {1, 2}) {
    Sim s(20, 20, 20);
    relaxing_capsule(s, ks, n);
    EXPECT_EQ(lbib_sim_step(s, 300), LBIB_OK) << "stable held for " << n << " steps: " << lbib_last_error();
  }
  Sim s(20, 20, 20);
  const int32_t id = relaxing_capsule(s, ks, 16);
  const int32_t st = lbib_sim_step(s, 300);
  ASSERT_EQ(st, LBIB_EUNSTABLE) << "held for 16 steps the same membrane must fail";
  const std::string msg = lbib_last_error();
  EXPECT_NE(msg.find("LBIB_OPT_MEMBRANE_INTERVAL"), std::string::npos) << msg;
  for (double v : positions(s, id)) ASSERT_TRUE(std::isfinite(v));
  int64_t step = -1;
  ASSERT_EQ(lbib_sim_get_step(s, &step), LBIB_OK);
  EXPECT_LT(step, 300);
}

// A checkpoint taken between two evaluations restarts with the held forces: the
// restarted run evaluates on the same steps and ends bit-identical.
TEST(MembraneInterval, RestartMidIntervalIsBitIdentical) {
  const std::string path = ::testing::TempDir() + "lbib_membrane_interval.lbck";
  std::vector<double> straight;
  {
    Sim s(20, 20, 20);
    const int32_t id = relaxing_capsule(s, 5e-3, 4);
    ASSERT_EQ(lbib_sim_step(s, 6), LBIB_OK);
    ASSERT_EQ(lbib_checkpoint_save(s, path.c_str()), LBIB_OK) << lbib_last_error();
    ASSERT_EQ(lbib_sim_step(s, 9), LBIB_OK);
    straight = positions(s, id);
  }
  lbib_sim* raw = nullptr;
  ASSERT_EQ(lbib_checkpoint_load(&raw, path.c_str()), LBIB_OK) << lbib_last_error();
  int64_t n = 0;
  EXPECT_EQ(lbib_sim_get_int(raw, LBIB_OPT_MEMBRANE_INTERVAL, &n), LBIB_OK);
  EXPECT_EQ(n, 4);
  ASSERT_EQ(lbib_sim_step(raw, 9), LBIB_OK);
  int32_t id = 0;
  ASSERT_EQ(lbib_mesh_get_ids(raw, &id, 1), LBIB_OK);
  int64_t nv = 0;
  ASSERT_EQ(lbib_mesh_get_size(raw, id, &nv, nullptr), LBIB_OK);
  std::vector<double> restarted(static_cast<size_t>(3 * nv));
  ASSERT_EQ(lbib_mesh_copy_positions(raw, id, restarted.data(), 3 * nv), LBIB_OK);
  lbib_sim_destroy(raw);
  std::remove(path.c_str());
  EXPECT_EQ(restarted, straight);
}

TEST(MembraneInterval, BadValuesAreRefusedAndChangeNothing) {
  Sim s(8, 8, 8);
  ASSERT_EQ(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, 5), LBIB_OK);
  uint64_t g0 = 0, g1 = 0;
  ASSERT_EQ(lbib_sim_get_generation(s, &g0), LBIB_OK);
  for (int64_t bad : {int64_t(0), int64_t(-3), INT64_MIN}) {
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_MEMBRANE_INTERVAL, bad), LBIB_EINVAL);
    EXPECT_NE(std::string(lbib_last_error()).find("LBIB_OPT_MEMBRANE_INTERVAL"), std::string::npos);
  }
  int64_t n = 0;
  ASSERT_EQ(lbib_sim_get_int(s, LBIB_OPT_MEMBRANE_INTERVAL, &n), LBIB_OK);
  EXPECT_EQ(n, 5);
  ASSERT_EQ(lbib_sim_get_generation(s, &g1), LBIB_OK);
  EXPECT_EQ(g0, g1);
  EXPECT_EQ(lbib_sim_set_int(nullptr, LBIB_OPT_MEMBRANE_INTERVAL, 2), LBIB_EINVAL);
}

}  // namespace

namespace {

// Whatever changes the model forces at given positions, set from outside, ends the
// hold at the next step: the forces of that step are the new model's at the current
// positions. (Host forces do not end it: ForcesAreEvaluatedEveryNStepsAndHeld.)
TEST(MembraneInterval, ModelChangesEndTheHold) {
  struct Change {
    const char* name;
    void (*apply)(lbib_sim*, int32_t);
  };
  const Change changes[] = {
      {"modulus", [](lbib_sim* s, int32_t id) { EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_KS, 7e-3), LBIB_OK); }},
      {"model",
       [](lbib_sim* s, int32_t id) {
         EXPECT_EQ(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_NEO_HOOKEAN), LBIB_OK);
       }},
      {"reference",
       [](lbib_sim* s, int32_t id) {
         std::vector<double> x = positions(s, id);
         for (size_t i = 0; i < x.size(); i += 3) x[i] *= 1.01;
         EXPECT_EQ(lbib_mesh_set_reference(s, id, x.data(), int64_t(x.size())), LBIB_OK) << lbib_last_error();
       }},
      {"anchors",
       [](lbib_sim* s, int32_t id) {
         EXPECT_EQ(lbib_mesh_set_int(s, id, LBIB_MESH_MODEL, LBIB_MODEL_TETHER), LBIB_OK);
         EXPECT_EQ(lbib_mesh_set_real(s, id, LBIB_MESH_K_TETHER, 1e-2), LBIB_OK);
         EXPECT_EQ(lbib_sim_step(s, 1), LBIB_OK);  // a tether force is held now (step 2)
         std::vector<double> a = positions(s, id);
         for (double& v : a) v += 0.05;
         EXPECT_EQ(lbib_mesh_set_anchors(s, id, a.data(), int64_t(a.size())), LBIB_OK);
       }},
  };
  for (const Change& c : changes) {
    SCOPED_TRACE(c.name);
    Sim s(20, 20, 20);
    const int32_t id = relaxing_capsule(s, 5e-3, 8);
    ASSERT_EQ(lbib_sim_step(s, 1), LBIB_OK);  // step 0: evaluated, held until step 8
    c.apply(s, id);
    std::vector<double> want(positions(s, id).size());
    ASSERT_EQ(lbib_mesh_eval_forces(s, id, want.data(), int64_t(want.size())), LBIB_OK);
    ASSERT_EQ(lbib_sim_step(s, 1), LBIB_OK);
    EXPECT_LE(max_diff(forces(s, id), want), 0.0) << "the step after the change applies the new forces";
  }
}

// A rollback returns to the held forces of the good state: the run that tripped,
// rolled back and went on ends bit-identical to one that never tripped.
TEST(MembraneInterval, RollbackKeepsTheHold) {
  auto run = [](bool trip) {
    Sim s(20, 20, 20);
    const int32_t id = relaxing_capsule(s, 5e-3, 4);
    EXPECT_EQ(lbib_sim_set_int(s, LBIB_OPT_GUARD_INTERVAL, 6), LBIB_OK);
    EXPECT_EQ(lbib_sim_step(s, 7), LBIB_OK);  // good state at step 6 (held since step 4)
    if (trip) lbib_test::trip_and_roll_back(s, 6);
    EXPECT_EQ(lbib_sim_step(s, 8), LBIB_OK);
    return positions(s, id);
  };
  EXPECT_EQ(run(true), run(false));
}

}  // namespace
