// L1 with piecewise-constant adaptation: the prediction error at the sampling instants shrinks
// with the sampling period, a constant matched input disturbance is estimated with the law's
// one-period lag e^{-a_s T} (its q component from the first period on, the matched part after
// 1.4 s, slowed by nz's feedthrough of the elevator) and cancelled, the controller is registered
// with its section and genes, and its kernel is the same for every channel order.
#include "adaptune/src/controllers/l1_pwc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "adaptune/src/closed_loop.h"
#include "adaptune/src/simulator.h"
#include "adaptune/tuner/tuning_problem.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

const ControllerKind kPwc = ParseController("l1_pwc");

double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0.0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

SimulationResult RunLoop(const CaseConfig& cfg, ControllerKind kind, const CommandSpec& command,
                         double horizon) {
  return Simulate(ClosedLoop(cfg, kind), cfg, command, horizon, Record::kAll);
}

// Steps per sampling period as the controller rounds them (independently of its code).
int StepsPerSample(const CaseConfig& cfg) {
  return std::max(1,
                  static_cast<int>(std::lround(ParamsOf<controllers::L1Pwc>(cfg).Ts / cfg.sim.dt)));
}

// max over the sampling instants t = i M dt of |nz_m - nz|.
double MaxSampledPredictionError(const SimulationResult& res, int M) {
  double m = 0.0;
  for (size_t n = 0; n < res.traj.size(); n += M)
    m = std::max(m, std::abs(res.traj.nz_m[n] - res.traj.nz[n]));
  return m;
}

// On the tuning command (1 g from 1 s to 11 s, pitch break on), Ts = 0.04, 0.01 and 0.0025 s
// (0.0025 s runs at 3 steps, T = 3 ms). Measured: max |nz_m - nz| at the sampling instants
// = 9.23e-4 g, 2.94e-4 g and 9.46e-5 g, each 0.32 times the one before for periods 4 and 3.3
// times shorter: about linear in T, as the bound of the theory.
TEST(L1Pwc, SampledPredictionErrorShrinksWithThePeriod) {
  std::vector<double> errors;
  for (double Ts : {0.04, 0.01, 0.0025}) {
    CaseConfig cfg = testing::PaperCase();
    ParamsOf<controllers::L1Pwc>(&cfg).Ts = Ts;
    const SimulationResult res = RunLoop(cfg, kPwc, cfg.command, cfg.sim.horizon);
    ASSERT_TRUE(res.ok()) << "Ts = " << Ts << ": " << res.Brief();
    errors.push_back(MaxSampledPredictionError(res, StepsPerSample(cfg)));
  }
  EXPECT_EQ(StepsPerSample(testing::PaperCase({"l1_pwc.Ts=0.0025"})), 3);
  for (size_t i = 1; i < errors.size(); ++i) {
    EXPECT_LT(errors[i], errors[i - 1]);
    EXPECT_LT(errors[i], 0.5 * errors[i - 1]);
  }
}

// A constant elevator bias d = 0.002 rad (plant.eta_bias: sigma = b d, matched), no command,
// no pitch break, Ts = 0.01 s, a_s = 10 1/s. The law settles at sigma_hat = e^{-a_s T} b d, so
// the matched estimate sigma_m = b' sigma_hat / b'b tends to e^{-a_s T} d = 0.905 d.
TEST(L1Pwc, EstimatesAndCancelsAConstantMatchedDisturbance) {
  const double d = 0.002;
  CaseConfig cfg =
      testing::PaperCase({"plant.pitch_break=false", "l1_pwc.Ts=0.01", "l1_pwc.a_s=10"});
  cfg.plant.eta_bias = d;
  const CommandSpec none;  // r = 0 throughout
  const double horizon = 20.0;
  const SimulationResult res = RunLoop(cfg, kPwc, none, horizon);
  const SimulationResult base = RunLoop(cfg, ControllerKind::kBaseline, none, horizon);
  ASSERT_TRUE(res.ok()) << res.Brief();
  ASSERT_TRUE(base.ok()) << base.Brief();
  const Eigen::Vector3d b = ClosedLoop(cfg, kPwc).reference().b;
  const int M = StepsPerSample(cfg);
  ASSERT_EQ(M, 10);
  const double a_s = 10.0, T = M * cfg.sim.dt;
  const double lag = std::exp(-a_s * T);                // 0.905
  const double gain = a_s / (std::exp(a_s * T) - 1.0);  // 95.08 1/s
  const Trajectory& tr = res.traj;
  const size_t N = tr.size();
  ASSERT_EQ(N, 20001u);

  // The law itself at every sampling instant: sigma_hat = -gain (yhat - y*), held in between;
  // the eI component is predicted exactly (ytilde_eI' = -a_s ytilde_eI from 0), so it stays 0.
  double law_err = 0, hold_err = 0, eI_max = 0;
  for (size_t n = M; n < N; ++n) {
    if (n % M == 0) {
      law_err = std::max(law_err, std::abs(tr.theta_nz[n] + gain * (tr.nz_m[n] - tr.nz[n])));
      law_err = std::max(law_err, std::abs(tr.theta_q[n] + gain * (tr.q_m[n] - tr.q[n])));
    } else {
      hold_err = std::max(hold_err, std::abs(tr.theta_q[n] - tr.theta_q[n - 1]));
    }
    eI_max = std::max(eI_max, std::abs(tr.theta_eI[n]));
  }
  EXPECT_LT(law_err, 1e-12);
  EXPECT_EQ(hold_err, 0.0);
  EXPECT_EQ(eI_max, 0.0);

  std::vector<double> sigma_m(N);
  for (size_t n = 0; n < N; ++n)
    sigma_m[n] =
        b.dot(Eigen::Vector3d(tr.theta_nz[n], tr.theta_q[n], tr.theta_eI[n])) / b.squaredNorm();
  // The number of sampling periods after which `v` stays within `tol` of `target` to the end.
  auto periods_to_settle = [&](const std::vector<double>& v, double target, double tol) {
    size_t last_out = 0;
    for (size_t n = 0; n < N; ++n)
      if (std::abs(v[n] - target) > tol) last_out = n + 1;
    return static_cast<int>((last_out + M - 1) / M);
  };

  // The q component, where b is largest (b = [-25.9, -77.4, 0]), is within 5 % of
  // e^{-a_s T} b_q d from the first sampling instant on. Measured: 1 period, at most 1.7 % off.
  const double q_target = lag * b[1] * d;
  EXPECT_EQ(periods_to_settle(tr.theta_q, q_target, 0.05 * std::abs(q_target)), 1);
  double q_dev = 0;
  for (size_t n = M; n < N; ++n) q_dev = std::max(q_dev, std::abs(tr.theta_q[n] / q_target - 1));
  EXPECT_LT(q_dev, 0.025);

  // The matched estimate is not within a few periods. nz has a direct feedthrough of the
  // elevator, nz = ... - (V/g) Ze (eta + d), which the predictor (y* as a state) does not
  // model: the step of d at t = 0 is a 0.074 g step of nz, which the first update reads as
  // sigma_m = -11.5 d (one period, the wrong sign), and while eta moves the feedthrough's
  // derivative 36.8 eta' (g/s) lands in the nz component of the estimate and from there in
  // sigma_m (with weight b_nz / b'b, a third of the q component's). Measured: sigma_m stays within
  // 5 % of e^{-a_s T} d from period 143 (1.43 s) on, and within (1 - e^{-a_s T} + 2 %) of d
  // from period 105. (Ts = 0.001 s does not shorten it: also 1.43 s; it is the loop, not the
  // sampling.)
  EXPECT_NEAR(sigma_m[M] / d, -11.52, 0.05);
  EXPECT_NEAR(periods_to_settle(sigma_m, lag * d, 0.05 * lag * d), 143, 5);
  EXPECT_NEAR(periods_to_settle(sigma_m, d, (1.0 - lag + 0.02) * d), 105, 5);
  // At 20 s the estimate is e^{-a_s T} b d (measured: within 6e-6 relative per component).
  EXPECT_NEAR(tr.theta_nz.back() / (lag * b[0] * d), 1.0, 1e-4);
  EXPECT_NEAR(tr.theta_q.back() / q_target, 1.0, 1e-4);
  EXPECT_NEAR(sigma_m.back() / (lag * d), 1.0, 1e-4);

  // The disturbance is cancelled: eta settles at -d (measured 1.5e-7 rad off at 20 s). Measured
  // peak |nz| = 0.416 g (baseline alone: 1.629 g), |nz| <= 0.0014 g from 15 s (baseline:
  // 0.0092 g); the remaining 1 - e^{-a_s T} of d is left to the baseline's integrator.
  EXPECT_NEAR(tr.eta.back(), -d, 1e-6);
  double nz_peak = 0, base_peak = 0, nz_tail = 0, base_tail = 0;
  for (size_t n = 0; n < N; ++n) {
    nz_peak = std::max(nz_peak, std::abs(tr.nz[n]));
    base_peak = std::max(base_peak, std::abs(base.traj.nz[n]));
    if (tr.t[n] >= 15.0) {
      nz_tail = std::max(nz_tail, std::abs(tr.nz[n]));
      base_tail = std::max(base_tail, std::abs(base.traj.nz[n]));
    }
  }
  EXPECT_LT(nz_peak, 0.3 * base_peak);
  EXPECT_LT(nz_tail, 3e-3);
  EXPECT_LT(nz_tail, 0.25 * base_tail);
}

TEST(L1Pwc, RegisteredWithItsSectionAndTunableGains) {
  EXPECT_EQ(std::string(Name(kPwc)), "l1_pwc");
  EXPECT_EQ(Info(kPwc).description, "L1 with piecewise-constant adaptation");
  EXPECT_EQ(Info(kPwc).section, "l1_pwc");
  EXPECT_TRUE(IsAdaptive(kPwc));
  EXPECT_EQ(tuner::TunablePaths(kPwc), (std::vector<std::string>{"l1_pwc.Ts", "l1_pwc.k"}));
  const CaseConfig cfg = testing::PaperCase();
  const controllers::L1PwcParams& p = ParamsOf<controllers::L1Pwc>(cfg);
  EXPECT_EQ(p.Ts, 0.01);
  EXPECT_EQ(p.a_s, 10.0);
  EXPECT_EQ(p.k, 20.0);
  // 3 + 5 (real channel) + 5 (modelled channel) + 3 (yhat) + 1 (u_L1) + 3 (sigma_hat).
  EXPECT_EQ(ClosedLoop(cfg, kPwc).num_states(), 20);

  auto error_of = [](const Json& j) -> std::string {
    try {
      ParseConfig(j);
    } catch (const ConfigError& e) {
      return e.path() + " | " + e.what();
    }
    return "accepted";
  };
  Json j = testing::PaperJson();
  j["l1_pwc"]["Ts"] = 0.0;
  EXPECT_EQ(error_of(j), "l1_pwc.Ts | l1_pwc.Ts = 0 violates l1_pwc.Ts > 0");
  j["l1_pwc"]["Ts"] = -0.01;
  EXPECT_EQ(error_of(j), "l1_pwc.Ts | l1_pwc.Ts = -0.01 violates l1_pwc.Ts > 0");
  j = testing::PaperJson();
  j["l1_pwc"].erase("a_s");
  EXPECT_EQ(error_of(j), "l1_pwc.a_s | l1_pwc.a_s: missing key");
  j = testing::PaperJson();
  j["l1_pwc"]["k"] = 0.0;
  EXPECT_EQ(error_of(j).substr(0, 8), "l1_pwc.k");
  j = testing::PaperJson();
  j["l1_pwc"]["Tz"] = 0.01;
  EXPECT_EQ(error_of(j).substr(0, 9), "l1_pwc.Tz");

  // A tuning problem over its genes sets its own section and nothing else.
  const tuner::TuningProblem problem(cfg, kPwc, tuner::DefaultGenes(kPwc));
  const CaseConfig c = problem.Apply({-2.5, 1.5});
  EXPECT_NEAR(ParamsOf<controllers::L1Pwc>(c).Ts, std::pow(10.0, -2.5), 1e-15);
  EXPECT_NEAR(ParamsOf<controllers::L1Pwc>(c).k, std::pow(10.0, 1.5), 1e-12);
  EXPECT_EQ(ParamsOf<controllers::L1Pwc>(c).a_s, 10.0);
  EXPECT_EQ(testing::L1Of(c).k, testing::L1Of(cfg).k);

  const testing::TempDir dir("l1pwc");
  const testing::CliResult cli = testing::RunCli("simulate --config " + testing::PaperConfigPath() +
                                                 " --controller l1_pwc --out " + dir.str());
  EXPECT_EQ(cli.exit_code, 0) << cli.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "timeseries.csv")) << cli.output;
}

// Pole-zero-cancelling structural filters raise the channel order without changing its
// transfer function: from the paper channel (order 5) to 6, 7 and 8 (8 runs the general kernel,
// O = 0, which takes the offsets from the loop at run time).
TEST(L1Pwc, EveryChannelOrderGivesTheSameLoop) {
  const CaseConfig base = testing::PaperCase();
  const SimulationResult reference = RunLoop(base, kPwc, base.command, base.sim.horizon);
  ASSERT_TRUE(reference.ok()) << reference.Brief();
  const std::vector<TransferFunction> cancelling = {
      {{1.0, 4.0}, {1.0, 4.0}},
      {{1.0, 9.0, 20.0}, {1.0, 9.0, 20.0}},
      {{1.0, 15.0, 74.0, 120.0}, {1.0, 15.0, 74.0, 120.0}}};
  for (const TransferFunction& filter : cancelling) {
    CaseConfig cfg = base;
    cfg.input.structural_filter = filter;
    const ClosedLoop loop(cfg, kPwc);
    SCOPED_TRACE("channel order " + std::to_string(loop.channel().order()));
    ASSERT_EQ(loop.channel().order(), 5 + filter.order());
    const SimulationResult run = Simulate(loop, cfg, cfg.command, cfg.sim.horizon, Record::kAll);
    ASSERT_TRUE(run.ok()) << run.Brief();
    EXPECT_LT(MaxAbsDiff(run.traj.nz, reference.traj.nz), 1e-9);
    EXPECT_LT(MaxAbsDiff(run.traj.nz_m, reference.traj.nz_m), 1e-9);
  }
}

}  // namespace
}  // namespace adaptune
