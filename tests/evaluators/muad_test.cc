#include "adaptune/evaluators/muad.h"

#include <gtest/gtest.h>

#include <cmath>

#include "adaptune/evaluators/frequency_response.h"
#include "adaptune/src/config.h"

namespace adaptune {
namespace {

constexpr double kDeg = 180.0 / M_PI;

// A quadratic c2 s^2 + c1 s + c0 at s = j w, by hand: (c0 - c2 w^2) + j c1 w.
struct Quadratic {
  double c2, c1, c0;
  double Re(double w) const { return c0 - c2 * w * w; }
  double Im(double w) const { return c1 * w; }
  double Abs(double w) const { return std::hypot(Re(w), Im(w)); }
  // For w > 0 every quadratic below has c1 > 0, so the value lies in the upper half plane
  // and atan2 is continuous there.
  double Arg(double w) const { return std::atan2(Im(w), Re(w)); }
};

struct HandEnvelope {
  Quadratic num, den;
  double delay;
  double Db(double w) const { return 20.0 * std::log10(num.Abs(w) / den.Abs(w)); }
  double Deg(double w) const { return (num.Arg(w) - den.Arg(w) + delay * w) * kDeg; }
};

// docs/model.md section 15, typed in from the page.
const HandEnvelope kUpperGain{{3.16, 31.61, 22.79}, {1.0, 27.14, 1.84}, 0.0};
const HandEnvelope kLowerGain{{0.0955, 9.92, 2.15}, {1.0, 11.6, 4.96}, 0.0};
const HandEnvelope kUpperPhase{{68.89, 1100.12, -275.22}, {1.0, 39.94, 9.99}, 0.0059};
const HandEnvelope kLowerPhase{{475.32, 184100.0, 29456.1}, {1.0, 11.66, 0.0389}, -0.0072};

MuadParams PaperMuad() {
  const CaseConfig cfg = LoadConfig(std::string(ADAPTUNE_CONFIG_DIR) + "/paper.json");
  return ReadFrf(cfg).muad;
}

TEST(Muad, EnvelopesAtThreeFrequenciesEqualHandValues) {
  const std::vector<double> w = {0.1, 1.0, 10.0};
  const MuadBounds b = EvaluateMuad(PaperMuad(), w);
  // Worked out on paper (and with Python's cmath) to 1e-4.
  const double upper_gain[] = {16.9260, 2.7367, 3.4865};
  const double lower_gain[] = {-6.6405, -1.6553, -3.5653};
  const double upper_phase[] = {136.4841, 30.3925, 23.7533};
  const double lower_phase[] = {-56.6120, -14.0706, -44.1692};
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE("omega = " + std::to_string(w[i]));
    EXPECT_NEAR(b.upper_gain_db[i], kUpperGain.Db(w[i]), 1e-9);
    EXPECT_NEAR(b.lower_gain_db[i], kLowerGain.Db(w[i]), 1e-9);
    EXPECT_NEAR(b.upper_phase_deg[i], kUpperPhase.Deg(w[i]), 1e-7);
    EXPECT_NEAR(b.lower_phase_deg[i], kLowerPhase.Deg(w[i]), 1e-7);
    EXPECT_NEAR(b.upper_gain_db[i], upper_gain[i], 1e-4);
    EXPECT_NEAR(b.lower_gain_db[i], lower_gain[i], 1e-4);
    EXPECT_NEAR(b.upper_phase_deg[i], upper_phase[i], 1e-4);
    EXPECT_NEAR(b.lower_phase_deg[i], lower_phase[i], 1e-4);
    EXPECT_GT(b.upper_gain_db[i], b.lower_gain_db[i]);
    EXPECT_GT(b.upper_phase_deg[i], b.lower_phase_deg[i]);
  }
  // The tightest region is near 1 rad/s, where pilots notice the most.
  EXPECT_LT(b.upper_gain_db[1], b.upper_gain_db[0]);
  EXPECT_GT(b.lower_phase_deg[1], b.lower_phase_deg[0]);
}

TEST(Muad, UpperPhaseDelaySignIsAConfigValue) {
  MuadParams p = PaperMuad();
  const double lead = PhaseDeg(p.upper_phase, 10.0);
  p.upper_phase.delay_exponent_s = -0.0059;
  const double lag = PhaseDeg(p.upper_phase, 10.0);
  // e^(+0.0059 s) against e^(-0.0059 s) at 10 rad/s: 2 * 0.059 rad apart.
  EXPECT_NEAR(lead - lag, 2.0 * 0.059 * kDeg, 1e-9);
  EXPECT_NEAR(lag, 16.9924, 1e-4);

  Json j = LoadConfig(std::string(ADAPTUNE_CONFIG_DIR) + "/paper.json").resolved;
  ApplyOverride(&j, "frf.muad.upper_phase.delay_exponent_s=-0.0059");
  EXPECT_NEAR(PhaseDeg(ReadFrf(ParseConfig(j)).muad.upper_phase, 10.0), lag, 1e-12);
}

TEST(Muad, PhaseIsContinuousAcrossTheGrid) {
  // A right-half-plane complex zero pair would make the principal arg jump by 360 deg where
  // omega passes its imaginary part; the factor branches keep the phase continuous.
  MuadEnvelope e;
  e.tf = TransferFunction{{1.0, -0.2, 1.01}, {1.0, 2.0, 1.0}};  // zeros 0.1 +- 1j
  double prev = PhaseDeg(e, 0.01);
  for (double w = 0.02; w < 10.0; w *= 1.02) {
    const double a = PhaseDeg(e, w);
    EXPECT_LT(std::abs(a - prev), 20.0) << "at omega = " << w;
    prev = a;
  }
  // Starts at 0 deg (positive DC gain); a right-half-plane zero pair takes 360 deg away over
  // frequency where a left-half-plane pair would add 180, and the two poles take 180: -360.
  EXPECT_NEAR(PhaseDeg(e, 1e-4), 0.0, 0.1);
  EXPECT_NEAR(PhaseDeg(e, 1e4), -360.0, 0.1);
}

TEST(Muad, ExcursionsAreTheRunsOutsideTheEnvelopes) {
  const std::vector<double> w = LogGrid(0.1, 10.0, 21);
  const MuadBounds b = EvaluateMuad(PaperMuad(), w);
  std::vector<double> db(w.size(), 0.0), deg(w.size(), 0.0), coh(w.size(), 0.95);
  // Points 10..12 (near 1 rad/s) dip 3 dB: below the lower gain bound (-1.66 dB at 1 rad/s).
  for (int i = 10; i <= 12; ++i) db[i] = -3.0;
  coh[11] = 0.5;
  deg[20] = -50.0;        // beyond -44.2 deg at 10 rad/s
  deg[5] = std::nan("");  // unresolved points are skipped
  const auto ex = FindExcursions(b, db, deg, coh);
  ASSERT_EQ(ex.size(), 2u);
  EXPECT_EQ(ex[0].bound, "lower_gain");
  EXPECT_DOUBLE_EQ(ex[0].omega_from, w[10]);
  EXPECT_DOUBLE_EQ(ex[0].omega_to, w[12]);
  EXPECT_EQ(ex[0].points, 3);
  EXPECT_DOUBLE_EQ(ex[0].min_coherence, 0.5);
  // The bound rises towards 1.3 rad/s, so the excess is largest at the run's last point.
  EXPECT_NEAR(ex[0].worst_excess, b.lower_gain_db[12] + 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(ex[0].worst_omega, w[12]);
  EXPECT_EQ(ex[1].bound, "lower_phase");
  EXPECT_EQ(ex[1].points, 1);
  EXPECT_DOUBLE_EQ(ex[1].worst_omega, 10.0);
  EXPECT_NEAR(ex[1].worst_excess, b.lower_phase_deg[20] + 50.0, 1e-12);
  // Zero deviation is inside everywhere.
  std::fill(db.begin(), db.end(), 0.0);
  std::fill(deg.begin(), deg.end(), 0.0);
  EXPECT_TRUE(FindExcursions(b, db, deg, coh).empty());
}

TEST(Muad, BadEnvelopesAreRejectedNamingTheField) {
  Json j = LoadConfig(std::string(ADAPTUNE_CONFIG_DIR) + "/paper.json").resolved;
  Json bad = j;
  ApplyOverride(&bad, "frf.muad.lower_gain.num=[1,0,0,0]");
  try {
    ReadFrf(ParseConfig(bad));
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "frf.muad.lower_gain");
    EXPECT_NE(std::string(e.what()).find("improper envelope"), std::string::npos) << e.what();
  }
  bad = j;
  ApplyOverride(&bad, "frf.muad.upper_gain.den=[1,0,4]");  // poles at +-2j
  try {
    ReadFrf(ParseConfig(bad));
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "frf.muad.upper_gain.den");
    EXPECT_NE(std::string(e.what()).find("imaginary axis"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace adaptune
