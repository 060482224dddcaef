// The LOES fit of MIL-HDBK-1797 (evaluators/loes.h): known answers of the mismatch cost, exact
// recovery of a known short-period-plus-delay system, and the statuses of a fit that cannot be
// made (no data in the range, an evaluation budget too small), none of them a throw.
#include "adaptune/evaluators/loes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "adaptune/evaluators/frequency_response.h"
#include "adaptune/src/config_error.h"

namespace adaptune {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

LoesModel PitchModel() {
  LoesModel m;
  m.form = LoesForm::kPitchRate;
  m.gain = 3.1;
  m.omega_sp = 2.3;
  m.zeta_sp = 0.55;
  m.one_over_T_theta2 = 0.8;
  m.tau_e = 0.07;
  return m;
}

std::vector<std::complex<double>> Response(const LoesModel& m, const std::vector<double>& w) {
  std::vector<std::complex<double>> h;
  for (double x : w) h.push_back(m.At(x));
  return h;
}

TEST(Loes, ModelIsTheHandbookFormAtJOmega) {
  const LoesModel m = PitchModel();
  const std::complex<double> s(0.0, 1.7);
  const std::complex<double> expected =
      3.1 * (s + 0.8) * std::exp(-0.07 * s) / (s * s + 2.0 * 0.55 * 2.3 * s + 2.3 * 2.3);
  EXPECT_NEAR(std::abs(m.At(1.7) - expected), 0.0, 1e-14);
  LoesModel n = m;
  n.form = LoesForm::kLoadFactor;
  EXPECT_NEAR(
      std::abs(n.At(1.7) - 3.1 * std::exp(-0.07 * s) / (s * s + 2.0 * 0.55 * 2.3 * s + 2.3 * 2.3)),
      0.0, 1e-14);
}

TEST(Loes, MismatchKnownAnswers) {
  // 20/N sum [(dG dB)^2 + 0.01745 (dphi deg)^2]: a uniform 1 dB excess costs 20, a uniform 10 deg
  // lag 20 * 0.01745 * 100 = 34.9, both 54.9; the model against itself 0.
  const std::vector<double> w = LogGrid(0.1, 10.0, 40);
  const LoesModel m = PitchModel();
  const std::vector<std::complex<double>> h = Response(m, w);
  EXPECT_NEAR(LoesMismatch(w, h, m), 0.0, 1e-20);
  std::vector<std::complex<double>> louder, later, both;
  const double db = std::pow(10.0, 1.0 / 20.0);
  const std::complex<double> lag = std::polar(1.0, -10.0 * M_PI / 180.0);
  for (const auto& x : h) {
    louder.push_back(x * db);
    later.push_back(x * lag);
    both.push_back(x * db * lag);
  }
  EXPECT_NEAR(LoesMismatch(w, louder, m), 20.0, 1e-10);
  EXPECT_NEAR(LoesMismatch(w, later, m), 34.9, 1e-10);
  EXPECT_NEAR(LoesMismatch(w, both, m), 54.9, 1e-10);
  // Points that are not finite do not count (N is the number of the others).
  std::vector<std::complex<double>> holes = louder;
  holes[3] = holes[17] = {kNaN, kNaN};
  EXPECT_NEAR(LoesMismatch(w, holes, m), 20.0, 1e-10);
}

TEST(Loes, RecoversAKnownPitchRateSystemToOnePercent) {
  const std::vector<double> w = LogGrid(0.1, 10.0, 100);
  const LoesModel truth = PitchModel();
  const LoesFit f = FitLoes(w, Response(truth, w), LoesForm::kPitchRate, LoesFitOptions{});
  ASSERT_EQ(f.status, LoesStatus::kOk) << f.message;
  EXPECT_EQ(f.points, 100);
  // The issue asks for 1 %; the exact data give far better.
  for (const auto& [got, want] : {std::pair{f.model.omega_sp, truth.omega_sp},
                                  {f.model.zeta_sp, truth.zeta_sp},
                                  {f.model.one_over_T_theta2, truth.one_over_T_theta2},
                                  {f.model.tau_e, truth.tau_e},
                                  {f.model.gain, truth.gain}}) {
    EXPECT_NEAR(got, want, 0.01 * want);
    EXPECT_NEAR(got, want, 1e-5 * want);
  }
  EXPECT_LT(f.cost, 1e-8);
  EXPECT_TRUE(f.good);
  EXPECT_TRUE(f.at_bound.empty());
}

TEST(Loes, RecoversAKnownLoadFactorSystemWithAndWithoutDelay) {
  const std::vector<double> w = LogGrid(0.1, 10.0, 60);
  for (double tau : {0.0, 0.12}) {
    LoesModel truth;
    truth.form = LoesForm::kLoadFactor;
    truth.gain = 4.0;
    truth.omega_sp = 1.1;
    truth.zeta_sp = 0.35;
    truth.tau_e = tau;
    const LoesFit f = FitLoes(w, Response(truth, w), LoesForm::kLoadFactor, LoesFitOptions{});
    ASSERT_TRUE(f.ok()) << f.message;
    EXPECT_NEAR(f.model.omega_sp, 1.1, 1e-5);
    EXPECT_NEAR(f.model.zeta_sp, 0.35, 1e-5);
    EXPECT_NEAR(f.model.tau_e, tau, 1e-5);
    EXPECT_NEAR(f.model.gain, 4.0, 1e-4);
    EXPECT_TRUE(std::isnan(f.model.one_over_T_theta2));
  }
}

TEST(Loes, ZeroHeldFixedIsNotFitted) {
  const std::vector<double> w = LogGrid(0.1, 10.0, 50);
  LoesFitOptions o;
  o.fixed_one_over_T_theta2 = 0.8;
  const LoesFit f = FitLoes(w, Response(PitchModel(), w), LoesForm::kPitchRate, o);
  ASSERT_EQ(f.status, LoesStatus::kOk) << f.message;
  EXPECT_EQ(f.model.one_over_T_theta2, 0.8);
  EXPECT_NEAR(f.model.omega_sp, 2.3, 1e-5);
  EXPECT_NEAR(f.model.tau_e, 0.07, 1e-6);
}

TEST(Loes, SameFitTwice) {
  const std::vector<double> w = LogGrid(0.1, 10.0, 50);
  std::vector<std::complex<double>> h = Response(PitchModel(), w);
  for (size_t i = 0; i < h.size(); ++i) h[i] *= std::polar(1.0 + 0.05 * std::sin(3.0 * i), 0.1);
  const LoesFit a = FitLoes(w, h, LoesForm::kPitchRate, {});
  const LoesFit b = FitLoes(w, h, LoesForm::kPitchRate, {});
  EXPECT_EQ(a.cost, b.cost);
  EXPECT_EQ(a.model.omega_sp, b.model.omega_sp);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_GT(a.cost, 0.0);
}

TEST(Loes, NoDataInTheRangeIsAStatusNotAThrow) {
  const std::vector<double> w = LogGrid(0.1, 10.0, 50);
  const std::vector<std::complex<double>> none(w.size(), {kNaN, kNaN});
  const LoesFit f = FitLoes(w, none, LoesForm::kPitchRate, {});
  EXPECT_EQ(f.status, LoesStatus::kInsufficientData);
  EXPECT_FALSE(f.ok());
  EXPECT_EQ(f.points, 0);
  EXPECT_EQ(f.message, "q/r: 0 usable points in [0.1, 10] rad/s, the fit needs 10");
  const Json j = ToJson(f);
  EXPECT_EQ(j["status"], "insufficient_data");
  EXPECT_TRUE(j["omega_sp_rad_s"].is_null());
  EXPECT_TRUE(j["fit_cost"].is_null());
  // A range that holds no grid point.
  LoesFitOptions o;
  o.omega_min = 20.0;
  o.omega_max = 30.0;
  const LoesFit g = FitLoes(w, Response(PitchModel(), w), LoesForm::kLoadFactor, o);
  EXPECT_EQ(g.status, LoesStatus::kInsufficientData);
  EXPECT_EQ(g.message, "nz/r: 0 usable points in [20, 30] rad/s, the fit needs 10");
}

TEST(Loes, AnExhaustedBudgetIsReportedAsNotConverged) {
  const std::vector<double> w = LogGrid(0.1, 10.0, 50);
  LoesFitOptions o;
  o.max_evaluations = 8;
  const LoesFit f = FitLoes(w, Response(PitchModel(), w), LoesForm::kPitchRate, o);
  EXPECT_EQ(f.status, LoesStatus::kNotConverged);
  EXPECT_FALSE(f.ok());
  EXPECT_NE(f.message.find("without converging"), std::string::npos) << f.message;
  EXPECT_TRUE(std::isfinite(f.cost));
}

TEST(Loes, AFormThatDoesNotFitEndsOnABoundAndSaysSo) {
  // A second-order response without a zero, fitted with the pitch-rate form: the zero runs to
  // the top of its range.
  const std::vector<double> w = LogGrid(0.1, 10.0, 50);
  LoesModel n;
  n.form = LoesForm::kLoadFactor;
  n.omega_sp = 1.0;
  n.zeta_sp = 0.4;
  const LoesFit f = FitLoes(w, Response(n, w), LoesForm::kPitchRate, {});
  EXPECT_EQ(f.status, LoesStatus::kAtBound);
  EXPECT_TRUE(f.ok());
  ASSERT_EQ(f.at_bound.size(), 1u);
  EXPECT_EQ(f.at_bound[0], "one_over_T_theta2 upper");
}

TEST(Loes, OptionsAreReadAndCheckedByName) {
  const Json j{{"omega_min", 0.2}, {"omega_max", 8.0}, {"min_points", 12}, {"good_fit_cost", 5}};
  const LoesFitOptions o = ReadLoesFitOptions(JsonReader(j, "hq_criteria.loes"));
  EXPECT_EQ(o.omega_min, 0.2);
  EXPECT_EQ(o.omega_max, 8.0);
  EXPECT_EQ(o.min_points, 12);
  EXPECT_EQ(o.good_fit_cost, 5.0);
  EXPECT_FALSE(o.airframe_zero);  // the default: "fit"
  EXPECT_FALSE(
      ReadLoesFitOptions(JsonReader(Json{{"one_over_T_theta2", "fit"}}, "l")).airframe_zero);
  EXPECT_TRUE(
      ReadLoesFitOptions(JsonReader(Json{{"one_over_T_theta2", "airframe"}}, "l")).airframe_zero);
  const auto error = [](const Json& bad) {
    try {
      ReadLoesFitOptions(JsonReader(bad, "hq_criteria.loes"));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error({{"one_over_T_theta2", "free"}}),
            "hq_criteria.loes.one_over_T_theta2: must be \"airframe\" or \"fit\", got \"free\"");
  EXPECT_EQ(error({{"min_points", 3}}),
            "hq_criteria.loes.min_points = 3 violates hq_criteria.loes.min_points >= 5 (the "
            "pitch-rate form has 5 parameters)");
  EXPECT_NE(error({{"omega_min", 5.0}, {"omega_max", 1.0}}).find("omega_max > "),
            std::string::npos);
  EXPECT_NE(error({{"omega_mx", 5.0}}).find("omega_mx"), std::string::npos);
}

}  // namespace
}  // namespace adaptune
