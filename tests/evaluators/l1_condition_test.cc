// L1 norms of impulse responses and the L1 stability condition (docs/model.md section 16).
#include "adaptune/evaluators/l1_condition.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "adaptune/src/config.h"
#include "adaptune/src/input_channel.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;
using testing::Tf;

constexpr double kPi = std::numbers::pi;

// An independent reference: the impulse response x' = A x, x(0) = B by classical RK4 on a
// fine grid, |C x| integrated by the trapezoid rule. Slow and only second-order accurate in
// |g| (which is why L1Norm does not work this way), but it shares nothing with L1Norm. (A
// modal reference, g = sum of residues e^{lambda t}, is not good enough here: the eigenvector
// matrix of the companion-form channel has condition number ~1.5e7 and its residues are off
// by 2e-5.)
std::vector<double> Rk4TrapezoidL1(const StateSpace& s, double dt, double T) {
  Eigen::VectorXd x = s.B.col(0);
  const int p = static_cast<int>(s.C.rows());
  std::vector<double> acc(p, 0.0), prev(p);
  for (int r = 0; r < p; ++r) prev[r] = std::abs(s.C.row(r).dot(x));
  const long n = static_cast<long>(std::ceil(T / dt));
  for (long k = 0; k < n; ++k) {
    const Eigen::VectorXd k1 = s.A * x, k2 = s.A * (x + 0.5 * dt * k1),
                          k3 = s.A * (x + 0.5 * dt * k2), k4 = s.A * (x + dt * k3);
    x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    for (int r = 0; r < p; ++r) {
      const double a = std::abs(s.C.row(r).dot(x));
      acc[r] += 0.5 * dt * (prev[r] + a);
      prev[r] = a;
    }
  }
  for (int r = 0; r < p; ++r) acc[r] += std::abs(s.D(r, 0));
  return acc;
}

TEST(L1Norm, FirstOrderIsOneOverA) {
  for (double a : {0.05, 0.5, 2.0, 50.0}) {
    SCOPED_TRACE(a);
    const L1NormResult r = L1Norm(Tf({1.0}, {1.0, a}));
    EXPECT_TRUE(r.converged);
    EXPECT_NEAR(r.norm, 1.0 / a, 1e-9 / a);
    EXPECT_LE(r.error_bound, 1e-9 / a);
    EXPECT_EQ(r.sign_changes, 0);
  }
}

// wn^2 / (s^2 + 2 zeta wn s + wn^2): g(t) = (wn^2/wd) e^{-zeta wn t} sin(wd t). Summing the
// half periods gives int |g| = coth(pi zeta / (2 sqrt(1 - zeta^2))), independent of wn; a fine
// numerical integration of the same g agrees.
TEST(L1Norm, LightlyDampedSecondOrder) {
  const double zeta = 0.05, wn = 10.0;
  const L1NormResult r = L1Norm(Tf({wn * wn}, {1.0, 2 * zeta * wn, wn * wn}));
  const double closed = 1.0 / std::tanh(kPi * zeta / (2.0 * std::sqrt(1.0 - zeta * zeta)));
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.norm, closed, 1e-9 * closed);
  // Fine numerical integration of |g| (trapezoid, dt = 2e-5 s, to where e^{-zeta wn t} < 1e-13).
  const double wd = wn * std::sqrt(1.0 - zeta * zeta);
  const double dt = 2e-5, T = std::log(1e13) / (zeta * wn);
  double acc = 0.0, prev = 0.0;
  for (long k = 1; k * dt <= T; ++k) {
    const double t = k * dt;
    const double g = std::abs(wn * wn / wd * std::exp(-zeta * wn * t) * std::sin(wd * t));
    acc += 0.5 * dt * (prev + g);
    prev = g;
  }
  EXPECT_NEAR(r.norm, acc, 1e-6 * closed);
  // About two zeros per period over the decay: the integrator split every one of them.
  EXPECT_GT(r.sign_changes, 2 * static_cast<long>(r.horizon_s * wd / (2 * kPi)) - 4);
}

// The result does not depend on the grid: intervals are integrated exactly, zeros located.
TEST(L1Norm, IndependentOfTheGridStep) {
  const StateSpace s = Tf({3.0, 1.0}, {1.0, 0.4, 9.0, 1.0});
  L1NormOptions fine;
  fine.max_rotation = 0.01;
  L1NormOptions coarse;
  coarse.max_rotation = 0.5;
  coarse.max_step = 1.0;
  const L1NormResult a = L1Norm(s, fine), b = L1Norm(s, coarse);
  EXPECT_NEAR(a.norm, b.norm, 1e-10 * a.norm);
  EXPECT_LT(b.steps, a.steps / 10);
}

// Feedthrough counts once: 1/(s+1) - 1 = -s/(s+1) has norm 1 + 1; (s+3)/(s+1) = 1 + 2/(s+1)
// has norm 3. Per-row norms, then the maximum.
TEST(L1Norm, FeedthroughAndRows) {
  StateSpace s = Tf({1.0}, {1.0, 1.0});
  s.D(0, 0) -= 1.0;
  EXPECT_NEAR(L1Norm(s).norm, 2.0, 1e-9);
  EXPECT_NEAR(L1Norm(Tf({1.0, 3.0}, {1.0, 1.0})).norm, 3.0, 1e-9);

  StateSpace two = Tf({1.0}, {1.0, 2.0});
  two.C = Eigen::MatrixXd(2, 1);
  two.C << 1.0, -3.0;
  two.D = Eigen::MatrixXd::Zero(2, 1);
  const L1NormResult r = L1Norm(two);
  ASSERT_EQ(r.rows.size(), 2u);
  EXPECT_NEAR(r.rows[0], 0.5, 1e-9);
  EXPECT_NEAR(r.rows[1], 1.5, 1e-9);
  EXPECT_DOUBLE_EQ(r.norm, r.rows[1]);
}

TEST(L1Norm, UnstableSystemThrows) {
  try {
    L1Norm(Tf({1.0}, {1.0, -0.5}));
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stable"), std::string::npos) << e.what();
  }
  L1NormOptions bad;
  bad.rel_tol = 0.0;
  EXPECT_THROW(L1Norm(Tf({1.0}, {1.0, 1.0}), bad), std::invalid_argument);
}

// The paper case's H(s) = (sI - A_M)^-1 b and G(s) = H(s)(C(s) - 1) against the modal
// trapezoid reference, row by row.
TEST(L1Norm, PaperCaseAgainstAnRk4Reference) {
  const CaseConfig cfg = PaperCase();
  const StateSpace H = ReferenceInputResponse(cfg);
  const L1NormResult h = L1Norm(H);
  const std::vector<double> h_ref = Rk4TrapezoidL1(H, 2e-4, 80.0);
  ASSERT_TRUE(h.converged);
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(h.rows[r], h_ref[r], 1e-7 * h.rows[r]) << "row " << r;
  }

  StateSpace cm1 = InputChannel::FromParams(cfg.input).ToStateSpace();
  cm1.D(0, 0) -= 1.0;
  const StateSpace G = Series(cm1, H);
  const L1NormResult g = L1Norm(G);
  const std::vector<double> g_ref = Rk4TrapezoidL1(G, 4e-5, 70.0);
  ASSERT_TRUE(g.converged);
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(g.rows[r], g_ref[r], 1e-7 * g.rows[r]) << "row " << r;
  }
}

// The condition on the paper case: every value follows from its norms, the norms satisfy the
// inequalities any L1 norm must (||H (C-1)|| <= ||H|| ||C-1||, row L1 norm >= its peak gain),
// and, as the paper's projection bounds imply, the condition is far from satisfied.
TEST(L1Condition, PaperCaseIsFarFromSatisfied) {
  const CaseConfig cfg = PaperCase();
  const L1ConditionReport rep = L1Condition(cfg);
  EXPECT_DOUBLE_EQ(rep.alpha, 6.5 + 3.0 + 9.0);
  EXPECT_NEAR(rep.lambda_ratio, 5.0 / 0.3, 1e-12);
  ASSERT_EQ(rep.cases.size(), 4u);
  EXPECT_EQ(rep.cases[0].name, "mrac");
  EXPECT_EQ(rep.cases[1].name, "l1");
  EXPECT_NEAR(rep.cases[2].filter_bandwidth_rad_s, 0.3 * testing::L1Of(cfg).k, 1e-12);
  EXPECT_NEAR(rep.cases[3].filter_bandwidth_rad_s, 5.0 * testing::L1Of(cfg).k, 1e-12);
  const StateSpace H = ReferenceInputResponse(cfg);
  for (const auto& c : rep.cases) {
    SCOPED_TRACE(c.name);
    EXPECT_TRUE(c.G.converged && c.C_minus_1.converged);
    EXPECT_DOUBLE_EQ(c.known, c.G.norm * rep.alpha);
    EXPECT_DOUBLE_EQ(c.unknown, rep.H.norm * c.C_minus_1.norm * rep.lambda_ratio * rep.alpha);
    EXPECT_GT(c.known, 10.0);
    EXPECT_GT(c.unknown, c.known);
    EXPECT_FALSE(c.known_satisfied());
    EXPECT_FALSE(c.unknown_satisfied());
    // C(0) = 1 and C is strictly proper: ||C - 1|| = 1 + ||C|| >= 2.
    EXPECT_GE(c.C_minus_1.norm, 2.0 - 1e-9);
    for (int r = 0; r < 3; ++r) {
      EXPECT_LE(c.G.rows[r], rep.H.rows[r] * c.C_minus_1.norm * (1 + 1e-9));
      EXPECT_GE(rep.H.rows[r], std::abs(H.At(0.0)(r)) * (1 - 1e-9));
    }
  }
  // The L1 filter at lambda_min is the slowest: C - 1 is largest there, and so is ||G||.
  EXPECT_GT(rep.cases[2].G.norm, rep.cases[1].G.norm);
  EXPECT_GT(rep.cases[1].G.norm, rep.cases[3].G.norm);
  const Json j = ToJson(rep);
  EXPECT_EQ(j.at("cases").size(), 4u);
  EXPECT_FALSE(j.at("cases")[0].at("known_lambda").at("satisfied").get<bool>());
}

// A known limit: with a first-order channel a/(s+a), G = H (C - 1) = -H(s) s/(s+a), and
// a ||G||_L1 -> ||s H||_L1 as a -> infinity, where s H(s) = b + A_M (sI - A_M)^-1 b (the
// impulse b delta(t) counts |b_i| in each row). On the paper case the relative gap is
// 2.2e-3 at a = 20 and 2.1e-5 at a = 200: second order in 1/a, which is what is asserted.
TEST(L1Condition, FastChannelLimit) {
  const CaseConfig cfg = PaperCase();
  const StateSpace H = ReferenceInputResponse(cfg);
  StateSpace sH = H;
  sH.C = H.A;
  sH.D = H.B;
  const L1NormResult limit = L1Norm(sH);
  std::vector<double> gaps;
  for (double a : {20.0, 200.0}) {
    SCOPED_TRACE(a);
    StateSpace cm1 = Tf({a}, {1.0, a});
    cm1.D(0, 0) -= 1.0;
    const L1NormResult g = L1Norm(Series(cm1, H));
    ASSERT_TRUE(g.converged);
    gaps.push_back(std::abs(a * g.norm / limit.norm - 1.0));
    EXPECT_LT(gaps.back(), 0.01 * (20.0 / a) * (20.0 / a));
  }
  EXPECT_GT(gaps[0] / gaps[1], 50.0);  // a ten times larger: the gap ~100 times smaller
}

}  // namespace
}  // namespace adaptune
