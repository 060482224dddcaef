#include "adaptune/evaluators/frequency_response.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "adaptune/src/config.h"
#include "adaptune/src/simulator.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;

constexpr double kDeg = 180.0 / M_PI;

std::string ErrorOf(const std::vector<std::string>& sets) {
  try {
    ReadFrf(PaperCase(sets));
  } catch (const ConfigError& e) {
    return e.path() + " | " + e.what();
  }
  return "no error";
}

// The chirp samples of the case, lead + chirp + tail, as RunFrequencyResponse uses them.
std::vector<double> ChirpSamples(const CaseConfig& cfg, const FrfParams& p) {
  return FrfCommand(cfg, p).Sample(cfg.sim.dt, FrfSteps(cfg, p));
}

// x' = A x + B r with r held over each step, classical RK4; returns y = C x + D r at every step
// boundary. Independent of the project's simulator.
std::vector<double> RunLti(const StateSpace& m, const std::vector<double>& r, double h) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m.states());
  std::vector<double> y;
  y.reserve(r.size());
  for (size_t n = 0; n < r.size(); ++n) {
    y.push_back((m.C * x)(0) + m.D(0, 0) * r[n]);
    const auto f = [&](const Eigen::VectorXd& z) -> Eigen::VectorXd {
      return m.A * z + m.B.col(0) * r[n];
    };
    const Eigen::VectorXd k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2),
                          k4 = f(x + h * k3);
    x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return y;
}

struct Agreement {
  int resolved = 0;
  int trusted = 0;  // points with coherence > 0.9
  double worst_db = 0.0, worst_deg = 0.0, mean_coherence = 0.0, min_coherence = 1.0;
};

Agreement Compare(const SpectralEstimate& e, const std::vector<std::complex<double>>& exact) {
  Agreement a;
  for (size_t i = 0; i < e.size(); ++i) {
    if (!e.resolved(i)) continue;
    ++a.resolved;
    a.mean_coherence += e.coherence[i];
    a.min_coherence = std::min(a.min_coherence, e.coherence[i]);
    EXPECT_LE(e.coherence[i], 1.0 + 1e-12);
    if (e.coherence[i] <= 0.9) continue;
    ++a.trusted;
    const std::complex<double> ratio = e.H[i] / exact[i];
    a.worst_db = std::max(a.worst_db, std::abs(20.0 * std::log10(std::abs(ratio))));
    a.worst_deg = std::max(a.worst_deg, std::abs(std::arg(ratio) * kDeg));
  }
  a.mean_coherence /= std::max(a.resolved, 1);
  return a;
}

TEST(FrequencyResponse, ChirpIsTheExponentialSweepOfModelSection15) {
  const CaseConfig cfg = PaperCase();
  const ChirpParams& c = cfg.chirp;
  EXPECT_DOUBLE_EQ(c.omega_min, 0.1);
  EXPECT_DOUBLE_EQ(c.omega_max, 10.0);
  EXPECT_DOUBLE_EQ(c.amplitude, 2.0);
  EXPECT_DOUBLE_EQ(c.duration, 90.0);
  EXPECT_NEAR(c.Frequency(c.start), 0.1, 1e-15);
  EXPECT_NEAR(c.Frequency(c.start + 45.0), 1.0, 1e-12);  // geometric mean at half time
  EXPECT_NEAR(c.Frequency(c.start + c.duration), 10.0, 1e-12);
  EXPECT_EQ(c.Value(c.start - 0.5), 0.0);
  EXPECT_EQ(c.Value(c.start + c.duration + 0.5), 0.0);
  // The phase's derivative is the instantaneous frequency: the spacing of the upward zero
  // crossings over t' = 60..70 s (2.2 to 3.6 rad/s, outside the fades) is one period of the
  // frequency at their midpoint, to (c T)^2 / 24 = 4e-4 relative.
  const double h = 1e-4;
  std::vector<double> crossings;
  for (double t = c.start + 60.0; t < c.start + 70.0; t += h)
    if (c.Value(t) < 0.0 && c.Value(t + h) >= 0.0) crossings.push_back(t);
  ASSERT_GE(crossings.size(), 3u);
  for (size_t i = 1; i < crossings.size(); ++i) {
    const double mid = 0.5 * (crossings[i] + crossings[i - 1]);
    const double w = 2.0 * M_PI / (crossings[i] - crossings[i - 1]);
    EXPECT_NEAR(w / c.Frequency(mid), 1.0, 1e-3);
  }
  double peak = 0.0;
  for (double t = c.start + 60.0; t < c.start + 70.0; t += 1e-3) peak = std::max(peak, c.Value(t));
  EXPECT_NEAR(peak, 2.0, 1e-3);
  // Raised-cosine fade: half amplitude envelope at half the fade time.
  const double tf = c.start + 0.5 * c.fade;
  const double phase = c.omega_min * (std::exp(std::log(100.0) / 90.0 * (tf - c.start)) - 1.0) /
                       (std::log(100.0) / 90.0);
  EXPECT_NEAR(c.Value(tf), 2.0 * 0.5 * std::sin(phase), 1e-12);
  // The frf run starts it lead_s later and lasts lead + start + duration + tail.
  const FrfParams p = ReadFrf(cfg);
  const CommandSpec fc = FrfCommand(cfg, p);
  EXPECT_DOUBLE_EQ(fc.chirp.start, c.start + p.lead_s);
  EXPECT_EQ(FrfSteps(cfg, p), StepsFor(p.lead_s + c.start + c.duration + p.tail_s, cfg.sim.dt));
}

TEST(FrequencyResponse, GridAndSegmentsKnownAnswers) {
  const std::vector<double> w = LogGrid(0.1, 10.0, 3);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_DOUBLE_EQ(w[0], 0.1);
  EXPECT_NEAR(w[1], 1.0, 1e-15);
  EXPECT_NEAR(w[2], 10.0, 1e-14);
  EXPECT_EQ(SegmentStarts(100, 40, 0.5), (std::vector<int>{0, 20, 40, 60}));
  // One sample more: a fifth segment, all spread evenly so that the record's end is used.
  EXPECT_EQ(SegmentStarts(101, 40, 0.5), (std::vector<int>{0, 15, 31, 46, 61}));
  EXPECT_EQ(SegmentStarts(40, 40, 0.5), (std::vector<int>{0}));
  EXPECT_TRUE(SegmentStarts(39, 40, 0.5).empty());
}

TEST(FrequencyResponse, PureGainAndDelayOnNoise) {
  // y[n] = 2 x[n - 3]: H = 2 exp(-j omega 3 ts) exactly, coherence 1 up to the few samples
  // the delay shifts across a window's edge.
  std::mt19937 gen(7);
  std::normal_distribution<double> nd;
  const double ts = 0.02;
  std::vector<double> x(6000), y(6000, 0.0);
  for (auto& v : x) v = nd(gen);
  for (size_t n = 3; n < x.size(); ++n) y[n] = 2.0 * x[n - 3];
  const std::vector<double> w = LogGrid(0.5, 50.0, 30);
  const SpectralEstimate e = WelchEstimate(x, y, ts, 20.0, 0.5, 4, w);
  for (size_t i = 0; i < w.size(); ++i) {
    const std::complex<double> exact = 2.0 * std::exp(std::complex<double>(0.0, -w[i] * 3 * ts));
    EXPECT_NEAR(std::abs(e.H[i]), 2.0, 0.02) << w[i];
    EXPECT_NEAR(std::arg(e.H[i] / exact) * kDeg, 0.0, 0.5) << w[i];
    EXPECT_GT(e.coherence[i], 0.97) << w[i];
    EXPECT_EQ(e.segments[i], 11);  // (6000 - 1000) / 500 + 1
  }
  // White noise of unit variance: one-sided density 2 ts / (2 pi) per rad/s, on average.
  double mean_gxx = 0.0;
  for (double g : e.gxx) mean_gxx += g / w.size();
  EXPECT_NEAR(mean_gxx, 2.0 * ts / (2.0 * M_PI), 0.15 * 2.0 * ts / (2.0 * M_PI));
}

TEST(FrequencyResponse, SecondOrderSystemMatchesExactResponse) {
  const CaseConfig cfg = PaperCase();
  const FrfParams p = ReadFrf(cfg);
  // omega_n = 3 rad/s, zeta = 0.3: a resonance well inside the chirp's band.
  const TransferFunction g{{9.0}, {1.0, 1.8, 9.0}};
  const StateSpace m = ToStateSpace(g);
  const std::vector<double> r = ChirpSamples(cfg, p);
  const std::vector<double> y = RunLti(m, r, cfg.sim.dt);
  const std::vector<double> w = LogGrid(p.omega_min, p.omega_max, p.points);
  std::vector<std::complex<double>> exact;
  for (double v : w) exact.push_back(g.At(v));
  for (WindowCombine c : {WindowCombine::kBestCoherence, WindowCombine::kInverseVariance}) {
    SpectralOptions o = p.spectral;
    o.combine = c;
    const SpectralEstimate e = EstimateFrequencyResponse(r, y, cfg.sim.dt, w, o);
    const Agreement a = Compare(e, exact);
    SCOPED_TRACE(c == WindowCombine::kBestCoherence ? "best_coherence" : "inverse_variance");
    EXPECT_LT(a.worst_db, 0.5);
    EXPECT_LT(a.worst_deg, 3.0);
    EXPECT_GE(a.trusted, 0.85 * p.points);
    EXPECT_GT(a.mean_coherence, 0.97);
  }
}

TEST(FrequencyResponse, DesiredLoopModelMatchesTheSimulatedLoop) {
  const CaseConfig cfg = PaperCase();
  const StateSpace m = DesiredLoopModel(cfg);
  EXPECT_EQ(m.states(), 3 + 5 + 0);  // alpha, q, eI; Pade (2) and actuator (3); unit filter
  // Integral action: unit gain at DC.
  EXPECT_NEAR(std::abs(m.At(1e-7)(0)), 1.0, 1e-6);
  // The same 1 g step through the simulated desired loop and through the LTI model.
  const std::vector<double> r =
      StepCommand(1.0, 1.0).Sample(cfg.sim.dt, StepsFor(12.0, cfg.sim.dt));
  SimOptions opt;
  opt.dt = cfg.sim.dt;
  const SimulationResult sim = Simulate(DesiredLoop(cfg), r, opt);
  const std::vector<double> y = RunLti(m, r, cfg.sim.dt);
  ASSERT_EQ(sim.traj.nz.size(), y.size());
  double worst = 0.0;
  for (size_t i = 0; i < y.size(); ++i) worst = std::max(worst, std::abs(sim.traj.nz[i] - y[i]));
  EXPECT_LT(worst, 1e-9);
  // And the known step answer (docs/model.md section 3): overshoot 4.58 %.
  EXPECT_NEAR(*std::max_element(y.begin(), y.end()), 1.0458, 5e-4);
}

TEST(FrequencyResponse, DesiredLoopEstimateMatchesItsExactResponse) {
  const CaseConfig cfg = PaperCase();
  const FrfParams p = ReadFrf(cfg);
  const std::vector<double> w = LogGrid(p.omega_min, p.omega_max, p.points);
  const auto exact = ExactResponse(DesiredLoopModel(cfg), w);
  const MuadBounds muad = EvaluateMuad(p.muad, w);
  const FrfRun run = RunFrequencyResponse(cfg, p, ControllerKind::kDesired, exact, muad);
  ASSERT_TRUE(run.status == SimStatus::kOk) << run.message;
  const Agreement a = Compare(run.estimate, exact);
  EXPECT_LT(a.worst_db, 0.5);
  EXPECT_LT(a.worst_deg, 3.0);
  EXPECT_GE(a.trusted, 0.85 * p.points);
  EXPECT_GT(a.mean_coherence, 0.97);
  // Its deviation from itself is the estimation error only: inside MUAD with room to spare.
  for (size_t i = 0; i < w.size(); ++i) {
    if (!run.estimate.resolved(i) || run.estimate.coherence[i] <= 0.9) continue;
    EXPECT_NEAR(run.deviation_db[i], 0.0, 0.5) << w[i];
    EXPECT_NEAR(run.deviation_deg[i], 0.0, 3.0) << w[i];
  }
  EXPECT_TRUE(run.inside_muad) << run.Brief();
  EXPECT_TRUE(run.excursions.empty()) << run.Brief();
}

TEST(FrequencyResponse, DeviationOfTheDesiredLoopFromItselfIsZero) {
  const CaseConfig cfg = PaperCase();
  const std::vector<double> w = LogGrid(0.1, 10.0, 50);
  const auto exact = ExactResponse(DesiredLoopModel(cfg), w);
  const Deviation d = DeviationFrom(exact, exact);
  for (size_t i = 0; i < w.size(); ++i) {
    EXPECT_NEAR(d.db[i], 0.0, 1e-12);  // h / h is 1 to round-off
    EXPECT_NEAR(d.deg[i], 0.0, 1e-12);
  }
  // A known deviation: a pure 0.1 s delay and half the gain.
  std::vector<std::complex<double>> delayed;
  for (size_t i = 0; i < w.size(); ++i)
    delayed.push_back(0.5 * exact[i] * std::exp(std::complex<double>(0.0, -0.1 * w[i])));
  const Deviation dd = DeviationFrom(delayed, exact);
  for (size_t i = 0; i < w.size(); ++i) {
    EXPECT_NEAR(dd.db[i], 20.0 * std::log10(0.5), 1e-12);
    EXPECT_NEAR(dd.deg[i], -0.1 * w[i] * kDeg, 1e-9);  // -57 deg at 10 rad/s
  }
}

TEST(FrequencyResponse, CoherenceDropsWhenTheOutputIsNoisy) {
  const CaseConfig cfg = PaperCase();
  const FrfParams p = ReadFrf(cfg);
  const TransferFunction g{{9.0}, {1.0, 1.8, 9.0}};
  const std::vector<double> r = ChirpSamples(cfg, p);
  std::vector<double> y = RunLti(ToStateSpace(g), r, cfg.sim.dt);
  const std::vector<double> w = LogGrid(p.omega_min, p.omega_max, p.points);
  std::vector<std::complex<double>> exact;
  for (double v : w) exact.push_back(g.At(v));
  const Agreement clean =
      Compare(EstimateFrequencyResponse(r, y, cfg.sim.dt, w, p.spectral), exact);
  EXPECT_GT(clean.min_coherence, 0.9);
  std::mt19937 gen(11);
  std::normal_distribution<double> nd(0.0, 3.0);
  for (auto& v : y) v += nd(gen);  // 3 g rms white noise at 1 kHz (0.7 g after decimation)
  const Agreement a = Compare(EstimateFrequencyResponse(r, y, cfg.sim.dt, w, p.spectral), exact);
  // Where the response is small (well above the resonance) the noise dominates.
  EXPECT_GE(a.resolved - a.trusted, 10) << a.mean_coherence;
  EXPECT_LT(a.min_coherence, 0.5);
  EXPECT_LT(a.mean_coherence, 0.95);
}

TEST(FrequencyResponse, BadSettingsNameTheField) {
  EXPECT_NE(ErrorOf({"frf.windows_s=[10,20,140]"})
                .find("frf.windows_s[2] | frf.windows_s[2] = " + FormatNumber(140) +
                      " violates frf.windows_s[2] <= the longest window giving "
                      "frf.min_segments = 3 segments of the 151 s record"),
            std::string::npos)
      << ErrorOf({"frf.windows_s=[10,20,140]"});
  EXPECT_NE(ErrorOf({"frf.windows_s=[20,10]"})
                .find("frf.windows_s[1] = " + FormatNumber(10) + " violates"),
            std::string::npos);
  EXPECT_NE(ErrorOf({"frf.min_segments=1"}).find("frf.min_segments = 1 violates"),
            std::string::npos);
  EXPECT_NE(ErrorOf({"frf.sample_time=0.0125"}).find("frf.sample_time: 0.0125 must be a whole"),
            std::string::npos)
      << ErrorOf({"frf.sample_time=0.0125"});
  EXPECT_NE(ErrorOf({"frf.sample_time=0.2"})
                .find("frf.omega_max = " + FormatNumber(10) + " violates frf.omega_max < pi"),
            std::string::npos)
      << ErrorOf({"frf.sample_time=0.2"});
  EXPECT_NE(ErrorOf({"frf.combine=\"mean\""}).find("frf.combine"), std::string::npos);
  EXPECT_NE(ErrorOf({"frf.overlap=1"}).find("frf.overlap = 1 violates frf.overlap < 1"),
            std::string::npos);
  EXPECT_NE(ErrorOf({"frf.max_periods=2"})
                .find("frf.max_periods = 2 violates frf.max_periods > "
                      "frf.min_periods"),
            std::string::npos);
  EXPECT_NE(ErrorOf({"frf.muad.upper_gain.delay_exponent_s=\"x\""})
                .find("frf.muad.upper_gain.delay_exponent_s"),
            std::string::npos);
}

TEST(FrequencyResponse, AnEmptySectionMeansThePaperDefaults) {
  // A config from before this section existed (e.g. a tuner's output with "frf": {}) runs the
  // same study as configs/paper.json, whose frf section spells the defaults out.
  Json j = PaperCase().resolved;
  const Json full = ToJson(ReadFrf(ParseConfig(j)));
  j["frf"] = Json::object();
  EXPECT_EQ(ToJson(ReadFrf(ParseConfig(j))), full);
  j["frf"] = Json{{"points", 7},
                  {"muad",
                   {{"upper_phase",
                     {{"num", {68.89, 1100.12, -275.22}},
                      {"den", {1.0, 39.94, 9.99}},
                      {"delay_exponent_s", -0.0059}}}}}};
  const FrfParams p = ReadFrf(ParseConfig(j));
  EXPECT_EQ(p.points, 7);
  EXPECT_EQ(p.muad.upper_phase.delay_exponent_s, -0.0059);
  EXPECT_EQ(p.muad.lower_phase.delay_exponent_s, -0.0072);
  j["frf"] = Json{{"windows", {10, 20}}};  // a misspelt key is not silently ignored
  try {
    ReadFrf(ParseConfig(j));
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("frf.windows"), std::string::npos) << e.what();
  }
}

TEST(FrequencyResponse, MaxPeriodsLimitsTheWindowsUsed) {
  const CaseConfig cfg = PaperCase();
  FrfParams p = ReadFrf(cfg);
  p.spectral.max_periods = 8.0;
  const std::vector<double> r = ChirpSamples(cfg, p);
  const std::vector<double> y =
      RunLti(ToStateSpace(TransferFunction{{9.0}, {1.0, 1.8, 9.0}}), r, cfg.sim.dt);
  const std::vector<double> w = LogGrid(p.omega_min, p.omega_max, p.points);
  const SpectralEstimate e = EstimateFrequencyResponse(r, y, cfg.sim.dt, w, p.spectral);
  int resolved = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    if (!e.resolved(i)) continue;
    ++resolved;
    const double periods = w[i] * e.window_s[i] / (2.0 * M_PI);
    EXPECT_GE(periods, 2.0) << w[i];
    EXPECT_LE(periods, 8.0) << w[i];
  }
  // The shortest window (10 s) holds 8 periods at 5 rad/s; above that nothing qualifies.
  EXPECT_EQ(resolved, static_cast<int>(std::count_if(w.begin(), w.end(), [](double v) {
              return v * 80.0 / (2 * M_PI) >= 2.0 && v * 10.0 / (2 * M_PI) <= 8.0;
            })));
}

// The paper's finding (Section 5, Fig. 11) where it holds with the default gains: below the
// short-period frequency the adaptive loops stay close to the desired one, the baseline with
// the pitch break does not.
TEST(FrequencyResponse, AdaptiveLoopsTrackTheDesiredResponseBelowOneRadPerSecond) {
  const CaseConfig cfg = PaperCase();
  const FrfParams p = ReadFrf(cfg);
  const FrfResult res = FrequencyResponseStudy(
      cfg, p, {ControllerKind::kBaseline, ControllerKind::kMrac, ControllerKind::kL1});
  std::vector<double> worst(3, 0.0), coherence(3, 1.0);
  for (size_t k = 0; k < 3; ++k) {
    const FrfRun& run = res.runs[k];
    ASSERT_TRUE(run.status == SimStatus::kOk) << run.message;
    for (size_t i = 0; i < res.omega.size(); ++i) {
      if (res.omega[i] > 1.0 || !run.estimate.resolved(i)) continue;
      worst[k] = std::max(worst[k], std::abs(run.deviation_db[i]));
      coherence[k] = std::min(coherence[k], run.estimate.coherence[i]);
    }
  }
  // Measured: baseline 4.8 dB, mrac 1.1 dB, l1 0.8 dB.
  EXPECT_GT(worst[0], 3.0);  // baseline: a bump of several dB below 1 rad/s
  EXPECT_LT(worst[1], 1.5);  // mrac
  EXPECT_LT(worst[2], 1.5);  // l1
  EXPECT_LT(worst[1], worst[0] / 3.0);
  EXPECT_LT(worst[2], worst[0] / 3.0);
  EXPECT_GT(coherence[1], 0.9);
  EXPECT_GT(coherence[2], 0.9);
  std::printf(
      "below 1 rad/s: max |deviation| baseline %.3f, mrac %.3f, l1 %.3f dB; min "
      "coherence %.3f %.3f %.3f\n",
      worst[0], worst[1], worst[2], coherence[0], coherence[1], coherence[2]);
}

TEST(FrequencyResponse, SameNumbersWhateverTheThreadCount) {
  const CaseConfig cfg = PaperCase();
  const FrfParams p = ReadFrf(cfg);
  const std::vector<ControllerKind> kinds = {ControllerKind::kBaseline, ControllerKind::kMrac};
  FrfResult serial, parallel;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    serial = FrequencyResponseStudy(cfg, p, kinds);
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    parallel = FrequencyResponseStudy(cfg, p, kinds);
  }
  ASSERT_EQ(serial.runs.size(), 2u);
  for (size_t k = 0; k < kinds.size(); ++k) {
    EXPECT_EQ(serial.runs[k].kind, kinds[k]);
    for (size_t i = 0; i < serial.omega.size(); ++i) {
      const auto& a = serial.runs[k];
      const auto& b = parallel.runs[k];
      // Bitwise: NaN where unresolved in both.
      EXPECT_EQ(std::isnan(a.deviation_db[i]), std::isnan(b.deviation_db[i]));
      if (!std::isnan(a.deviation_db[i])) {
        EXPECT_EQ(a.deviation_db[i], b.deviation_db[i]);
        EXPECT_EQ(a.deviation_deg[i], b.deviation_deg[i]);
        EXPECT_EQ(a.estimate.coherence[i], b.estimate.coherence[i]);
      }
    }
  }
}

// The command-line interface other tools rely on.
int RunCli(const std::string& args) {
  return testing::RunShell("frf --config " + testing::PaperConfigPath() + " " + args +
                           " > /dev/null 2>&1");
}

TEST(FrfCli, WritesCsvJsonAndFigures) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("adaptune_frf_test_" + std::to_string(getpid()));
  fs::remove_all(dir);
  ASSERT_EQ(RunCli("--controllers desired,baseline --threads 2 --out " + dir.string()), 0);
  for (const char* f :
       {"frf.json", "frf.csv", "chirp.csv", "fig10_chirp_response.png", "fig10_chirp_response.svg",
        "fig11_muad_deviation.png", "fig11_muad_deviation.svg"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  std::ifstream csv(dir / "frf.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("controller,omega_rad_s,magnitude_db,phase_deg,coherence,deviation_db,"
                         "deviation_deg,muad_upper_gain_db,muad_lower_gain_db,"
                         "muad_upper_phase_deg,muad_lower_phase_deg",
                         0),
            0u)
      << header;
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, 2 * 100);
  const Json j = Json::parse(std::ifstream(dir / "frf.json"));
  EXPECT_EQ(j.at("controllers").size(), 2u);
  EXPECT_EQ(j.at("controllers")[1].at("controller"), "baseline");
  EXPECT_TRUE(j.at("provenance").contains("git_commit"));
  EXPECT_EQ(j.at("provenance").at("config").at("frf").at("points"), 100);
  fs::remove_all(dir);

  // Bad input: exit 2 and nothing written.
  EXPECT_EQ(RunCli("--controllers desired,pid --out " + dir.string()), 2);
  EXPECT_EQ(RunCli("--controllers baseline,baseline --out " + dir.string()), 2);
  EXPECT_EQ(RunCli("--set frf.points=1 --out " + dir.string()), 2);
  EXPECT_FALSE(fs::exists(dir));
}

}  // namespace
}  // namespace adaptune
