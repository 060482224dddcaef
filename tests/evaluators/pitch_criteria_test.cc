// Bandwidth and phase delay, Gibson's dropback and the level verdicts (evaluators/
// pitch_criteria.h) on responses whose answers are known by hand.
#include "adaptune/evaluators/pitch_criteria.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <functional>

#include "adaptune/evaluators/frequency_response.h"
#include "adaptune/evaluators/hq_criteria.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

constexpr double kDeg = 180.0 / M_PI;

struct BodeData {
  std::vector<double> w, db, deg;
};

// Gain (dB) and continuous phase (deg) functions sampled on a log grid.
BodeData Sample(const std::function<double(double)>& db, const std::function<double(double)>& deg,
                double lo, double hi, int n) {
  BodeData b;
  b.w = LogGrid(lo, hi, n);
  for (double w : b.w) {
    b.db.push_back(db(w));
    b.deg.push_back(deg(w));
  }
  return b;
}

TEST(Bandwidth, IntegratorWithDelayClosedForm) {
  // theta/r = e^(-tau s) / s: phase -90 - omega tau (deg), gain -20 log10 omega. Then
  // omega_135 = pi / (4 tau), omega_180 = pi / (2 tau), the 6 dB point omega_180 / 10^(6/20)
  // (just above omega_135: phase-limited), and tau_p = (90 deg) / (2 omega_180) = tau / 2.
  const double tau = 0.1;
  const BodeData b = Sample([](double w) { return -20.0 * std::log10(w); },
                            [&](double w) { return -90.0 - w * tau * kDeg; }, 0.1, 100.0, 3000);
  const BandwidthResult r = PitchAttitudeBandwidth(b.w, b.db, b.deg);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(*r.omega_bw_phase, M_PI / (4 * tau), 1e-3);
  EXPECT_NEAR(*r.omega_180, M_PI / (2 * tau), 1e-3);
  EXPECT_NEAR(*r.omega_bw_gain, M_PI / (2 * tau) / std::pow(10.0, 0.3), 1e-3);
  EXPECT_EQ(r.limited_by, "phase");
  EXPECT_DOUBLE_EQ(*r.omega_bw, *r.omega_bw_phase);
  EXPECT_NEAR(*r.phase_delay_s, tau / 2, 1e-5);
  EXPECT_TRUE(r.message.empty()) << r.message;
}

TEST(Bandwidth, HandComputedSecondOrderLag) {
  // theta/r = 1 / (s (s/a + 1)^2), a = 4 rad/s, worked by hand:
  //   phase -90 - 2 atan(omega/a): -135 at omega = a tan(22.5 deg) = 1.65685 rad/s,
  //                                -180 at omega = a = 4 rad/s;
  //   |G(a)| = 1 / (2a): -18.0618 dB; G + 6 dB where omega (1 + omega^2/a^2) = 2a 10^(-6/20):
  //   omega = 2.73327 rad/s (the cubic solved by bisection);
  //   omega_BW = min(1.65685, 2.73327): phase-limited;
  //   phi(2a) = -90 - 2 atan 2 = -216.870 deg: tau_p = 36.870 / (57.2958 * 8) = 0.0804376 s.
  const double a = 4.0;
  const BodeData b =
      Sample([&](double w) { return -20.0 * std::log10(w * (1.0 + w * w / (a * a))); },
             [&](double w) { return -90.0 - 2.0 * std::atan(w / a) * kDeg; }, 0.1, 20.0, 2000);
  const BandwidthResult r = PitchAttitudeBandwidth(b.w, b.db, b.deg);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(*r.omega_bw_phase, 1.65685, 2e-4);
  EXPECT_NEAR(*r.omega_180, 4.0, 2e-4);
  EXPECT_NEAR(r.gain_at_180_db, -18.0618, 1e-3);
  EXPECT_NEAR(*r.omega_bw_gain, 2.73327, 2e-4);
  EXPECT_NEAR(*r.omega_bw, 1.65685, 2e-4);
  EXPECT_EQ(r.limited_by, "phase");
  EXPECT_NEAR(*r.phase_delay_s, 0.0804376, 1e-5);
}

TEST(Bandwidth, GainLimitedWhenTheGainFallsSlowly) {
  // theta/r = (s/b + 1) e^(-tau s) / s with b = 1, tau = 0.3: the lead flattens the gain, so the
  // 6 dB point falls below the 45-deg point. Expected values solved here by bisection.
  const double b0 = 1.0, tau = 0.3;
  const auto db = [&](double w) { return 20.0 * std::log10(std::hypot(1.0, w / b0) / w); };
  const auto deg = [&](double w) { return -90.0 + std::atan(w / b0) * kDeg - w * tau * kDeg; };
  const auto solve = [](const std::function<double(double)>& f, double lo, double hi) {
    for (int i = 0; i < 200; ++i) {
      const double m = 0.5 * (lo + hi);
      (f(m) > 0 ? lo : hi) = m;
    }
    return 0.5 * (lo + hi);
  };
  const double w135 = solve([&](double w) { return deg(w) + 135.0; }, 0.1, 20.0);
  const double w180 = solve([&](double w) { return deg(w) + 180.0; }, 0.1, 20.0);
  const double wg = solve([&](double w) { return db(w) - db(w180) - 6.0; }, 0.1, w180);
  const double taup = -(deg(2 * w180) + 180.0) / (kDeg * 2 * w180);
  ASSERT_LT(wg, w135);
  const BodeData s = Sample(db, deg, 0.1, 30.0, 3000);
  const BandwidthResult r = PitchAttitudeBandwidth(s.w, s.db, s.deg);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.limited_by, "gain");
  EXPECT_NEAR(*r.omega_bw, wg, 1e-3 * wg);
  EXPECT_NEAR(*r.omega_bw_phase, w135, 1e-3 * w135);
  EXPECT_NEAR(*r.phase_delay_s, taup, 1e-3 * taup);
}

TEST(Bandwidth, QuantitiesOutsideTheDataAreNotDefinedAndSaySo) {
  // omega_180 = 15.7 rad/s lies beyond data that end at 10 rad/s: only the phase bandwidth.
  const double tau = 0.1;
  const BodeData b = Sample([](double w) { return -20.0 * std::log10(w); },
                            [&](double w) { return -90.0 - w * tau * kDeg; }, 0.1, 10.0, 200);
  const BandwidthResult r = PitchAttitudeBandwidth(b.w, b.db, b.deg);
  EXPECT_FALSE(r.ok());
  ASSERT_TRUE(r.omega_bw_phase);
  EXPECT_FALSE(r.omega_180);
  EXPECT_FALSE(r.phase_delay_s);
  EXPECT_EQ(*r.omega_bw, *r.omega_bw_phase);
  EXPECT_NE(r.message.find("omega_180 not determined: the phase stays above -180 deg up to the "
                           "highest frequency (10 rad/s)"),
            std::string::npos)
      << r.message;
  // 2 omega_180 beyond the data: no phase delay.
  const BodeData c = Sample([](double w) { return -20.0 * std::log10(w); },
                            [&](double w) { return -90.0 - w * tau * kDeg; }, 0.1, 20.0, 200);
  const BandwidthResult s = PitchAttitudeBandwidth(c.w, c.db, c.deg);
  ASSERT_TRUE(s.omega_180);
  EXPECT_FALSE(s.phase_delay_s);
  EXPECT_NE(s.message.find("tau_p not determined: 2 omega_180 = 31.42 rad/s is above the highest "
                           "frequency (20 rad/s)"),
            std::string::npos)
      << s.message;
  // Non-finite points are skipped; all of them: nothing, with a message.
  const std::vector<double> nan(3, std::nan(""));
  const BandwidthResult t = PitchAttitudeBandwidth({1, 2, 3}, nan, nan);
  EXPECT_FALSE(t.omega_bw);
  EXPECT_EQ(t.message, "fewer than two usable points of theta/r");
}

// q of a pulse through (1 + Ta s)/(1 + Tb s), amplitude A, on at t0, off at t1, sampled every dt.
struct Pulse {
  std::vector<double> t, q;
};
Pulse LeadLagPulse(double Ta, double Tb, double A, double t0, double t1, double t_end, double dt) {
  const auto step = [&](double s) {
    return s < 0 ? 0.0 : 1.0 - (1.0 - Ta / Tb) * std::exp(-s / Tb);
  };
  Pulse p;
  for (int n = 0; n * dt <= t_end + 1e-12; ++n) {
    const double t = n * dt;
    p.t.push_back(t);
    p.q.push_back(A * (step(t - t0) - step(t - t1)));
  }
  return p;
}

TEST(Dropback, AnalyticFirstOrderCases) {
  // (1 + Ta s)/(1 + Tb s): the attitude ramp lags the command by Tb - Ta, so DB/q_ss = Ta - Tb;
  // the rate jumps to Ta/Tb of q_ss at the step (the overshoot when Ta > Tb).
  struct Case {
    double Ta, Tb, A;
  };
  for (const Case c :
       {Case{0.8, 0.5, 1.0}, Case{0.0, 0.6, 1.0}, Case{0.3, 0.9, 2.0}, Case{0.8, 0.5, -0.5}}) {
    const Pulse p = LeadLagPulse(c.Ta, c.Tb, c.A, 1.0, 16.0, 46.0, 1e-3);
    const DropbackResult d = GibsonDropback(p.t, p.q, 1.0, 16.0, 0.02);
    ASSERT_TRUE(d.valid) << d.message;
    EXPECT_TRUE(d.steady) << d.message;
    EXPECT_NEAR(d.q_ss, std::abs(c.A), 1e-6);  // e^(-15 / Tb) of the lag is left
    EXPECT_NEAR(d.dropback_ratio_s, c.Ta - c.Tb, 1e-3) << c.Ta << " " << c.Tb;
    EXPECT_NEAR(d.q_peak_ratio, std::max(1.0, c.Ta / c.Tb), 1e-6);
    // With a lead the attitude peaks at the release and drops back by all of DB; without,
    // it only rises after the release.
    EXPECT_NEAR(d.peak_drop_ratio_s, std::max(0.0, c.Ta - c.Tb), 1e-3);
  }
}

TEST(Dropback, TooShortOrUnsteadyIsSaid) {
  const Pulse p = LeadLagPulse(0.0, 2.0, 1.0, 1.0, 3.0, 6.0, 1e-3);  // 2 s hold of a 2 s lag
  const DropbackResult d = GibsonDropback(p.t, p.q, 1.0, 3.0, 0.02);
  EXPECT_TRUE(d.valid);
  EXPECT_FALSE(d.steady);
  EXPECT_NE(d.message.find("not steady"), std::string::npos);
  const DropbackResult e =
      GibsonDropback(p.t, std::vector<double>(p.t.size(), 0.0), 1.0, 3.0, 0.02);
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(e.message, "no steady pitch rate at the release");
  EXPECT_THROW(GibsonDropback(p.t, p.q, 3.0, 1.0, 0.02), std::invalid_argument);
}

TEST(Levels, PaperBoundariesGiveTheHandbookLevels) {
  const HqParams hp = ReadHqParams(testing::PaperCase());
  const HqLevels& L = hp.levels;
  // CAP, Category A: level 1 inside 0.28..3.6 x 0.35..1.30 (bounds included), level 2 inside
  // 0.16..10 x 0.25..2, level 3 zeta >= 0.15 (with CAP >= 0.16), else worse.
  EXPECT_EQ(CapLevel(L, 1.0, 0.7).level, 1);
  EXPECT_EQ(CapLevel(L, 0.28, 0.35).level, 1);
  EXPECT_EQ(CapLevel(L, 0.2, 0.7).level, 2);
  EXPECT_EQ(CapLevel(L, 1.0, 1.5).level, 2);
  EXPECT_EQ(CapLevel(L, 20.0, 0.7).level, 3);
  EXPECT_EQ(CapLevel(L, 1.0, 0.2).level, 3);
  EXPECT_EQ(CapLevel(L, 1.0, 0.1).level, 4);
  EXPECT_EQ(CapLevel(L, 0.05, 0.7).level, 4);
  EXPECT_EQ(CapLevel(L, 0.05, 0.7).Name(), "worse than 3");
  // tau_e <= 0.10 / 0.20 / 0.25 s.
  EXPECT_EQ(DelayLevel(L, 0.10).level, 1);
  EXPECT_EQ(DelayLevel(L, 0.15).level, 2);
  EXPECT_EQ(DelayLevel(L, 0.25).level, 3);
  EXPECT_EQ(DelayLevel(L, 0.26).level, 4);
  // Bandwidth: two levels; outside level 2 is "worse than 2".
  EXPECT_EQ(BandwidthLevel(L, 7.0, 0.03).level, 1);
  EXPECT_EQ(BandwidthLevel(L, 7.0, 0.10).level, 2);
  EXPECT_EQ(BandwidthLevel(L, 6.0, 0.01).level, 2);
  EXPECT_EQ(BandwidthLevel(L, 0.5, 0.05).level, 3);
  EXPECT_EQ(BandwidthLevel(L, 0.5, 0.05).Name(), "worse than 2");
  EXPECT_EQ(BandwidthLevel(L, 20.0, 0.2).level, 3);
  // The boundary is interpolated between its points: at 1.08 rad/s halfway 0.085 .. 0.10.
  EXPECT_NEAR(L.bandwidth[1].BoundAt(1.08), 0.0925, 1e-12);
  // Gibson: satisfactory 0 <= DB/q_ss <= 0.25 s with q_peak/q_ss <= 3.
  EXPECT_EQ(DropbackLevel(L, 0.1, 2.0).level, 1);
  EXPECT_EQ(DropbackLevel(L, 0.3, 1.2).level, 2);
  EXPECT_EQ(DropbackLevel(L, -0.1, 1.0).Name(), "worse than 1");
  EXPECT_EQ(LevelVerdict().Name(), "not evaluated");
}

}  // namespace
}  // namespace adaptune
