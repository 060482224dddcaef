// Bad input: every class of MODEL/issue-2 error names the JSON path and the violated rule, and
// the CLI exits 2 without writing anything under --out.
#include "adaptune/src/config.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>

#include "adaptune/src/closed_loop.h"
#include "adaptune/src/reference_model.h"
#include "adaptune/src/transfer_function.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperJson;

std::string ErrorOf(const Json& j) {
  try {
    ParseConfig(j);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "<no error>";
}

Json With(const std::string& path, const Json& value) {
  Json j = PaperJson();
  SetPath(&j, path, value);
  return j;
}

TEST(Config, PaperCaseCarriesModelValues) {
  const CaseConfig c = testing::PaperCase();
  EXPECT_DOUBLE_EQ(c.plant.coef.Za, -0.704);
  EXPECT_DOUBLE_EQ(c.plant.coef.Me, -77.38);
  EXPECT_DOUBLE_EQ(c.plant.V, 253.7);
  EXPECT_DOUBLE_EQ(c.baseline.ky[0], 5.0e-4);
  EXPECT_DOUBLE_EQ(c.baseline.ky[1], 2.0e-3);
  EXPECT_DOUBLE_EQ(c.baseline.ky[2], -5.0e-4);
  EXPECT_DOUBLE_EQ(testing::MracOf(c).gamma[0], 1e-6);
  EXPECT_DOUBLE_EQ(testing::L1Of(c).k, 20.0);
  EXPECT_DOUBLE_EQ(c.projection.theta_max[2], 9.0);
  EXPECT_DOUBLE_EQ(c.sim.dt, 1e-3);
  EXPECT_EQ(c.command.switches.size(), 2u);
}

TEST(Config, OverridesByDottedPath) {
  Json j = PaperJson();
  ApplyOverride(&j, "plant.Ma=-0.3");
  ApplyOverride(&j, "mrac.gamma=[0.02,0.01,0.01]");
  ApplyOverride(&j, "input.tau=0.1");
  ApplyOverride(&j, "l1.form=predictor");  // not JSON: taken as a string
  ApplyOverride(&j, "projection.theta_max[1]=4");
  const CaseConfig c = ParseConfig(j);
  EXPECT_DOUBLE_EQ(c.plant.coef.Ma, -0.3);
  EXPECT_DOUBLE_EQ(c.design.Ma, -0.484);  // the design model is untouched
  EXPECT_DOUBLE_EQ(testing::MracOf(c).gamma[0], 0.02);
  EXPECT_DOUBLE_EQ(c.input.tau, 0.1);
  EXPECT_EQ(testing::L1Of(c).form, PredictorForm::kPredictor);
  EXPECT_DOUBLE_EQ(c.projection.theta_max[1], 4.0);
  EXPECT_EQ(c.resolved.at("plant").at("Ma").get<double>(), -0.3);
}

TEST(Config, OverrideOfUnknownPathNamesIt) {
  Json j = PaperJson();
  // A new last key is set (optional keys can be given), and the section's reader refuses it.
  try {
    ApplyOverride(&j, "plant.Mx=1");
    ParseConfig(j);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "plant.Mx");
    EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos);
  }
  // A missing parent is refused by ApplyOverride itself.
  EXPECT_THROW(ApplyOverride(&j, "plantx.Ma=1"), ConfigError);
  EXPECT_THROW(ApplyOverride(&j, "plant.Ma"), ConfigError);
  EXPECT_THROW(ApplyOverride(&j, "mrac.gamma[7]=1"), ConfigError);
}

TEST(Config, MissingKey) {
  Json j = PaperJson();
  j["plant"].erase("Mq");
  EXPECT_EQ(ErrorOf(j), "plant.Mq: missing key");
}

TEST(Config, UnknownKey) {
  Json j = PaperJson();
  j["sim"]["dtt"] = 0.001;
  EXPECT_EQ(ErrorOf(j), "sim.dtt: unknown key");
  Json k = PaperJson();
  k["extra"] = 1;
  EXPECT_EQ(ErrorOf(k), "extra: unknown key");
}

TEST(Config, WrongType) {
  EXPECT_EQ(ErrorOf(With("plant.Ma", "fast")), "plant.Ma: expected a number, got a string");
  EXPECT_EQ(ErrorOf(With("plant.pitch_break", 1)),
            "plant.pitch_break: expected true or false, got a number");
  EXPECT_EQ(ErrorOf(With("mrac.gamma", Json::array({1e-6, 1e-6}))),
            "mrac.gamma: expected 3 numbers, got 2");
  EXPECT_EQ(ErrorOf(With("l1.form", "literal")),
            "l1.form = \"literal\" violates l1.form in {hedged, predictor}");
}

TEST(Config, OutOfRange) {
  EXPECT_EQ(ErrorOf(With("sim.dt", -0.001)), "sim.dt = -0.001 violates sim.dt > 0");
  EXPECT_EQ(ErrorOf(With("l1.k", -5)), "l1.k = -5 violates l1.k > 0");
  EXPECT_EQ(ErrorOf(With("projection.lambda_min", 5.0)),
            "projection.lambda_min = 5 violates projection.lambda_min < projection.lambda_max "
            "(= 5)");
  EXPECT_EQ(ErrorOf(With("mrac.gamma", Json::array({1e-6, -1.0, 1e-6}))),
            "mrac.gamma[1] = -1 violates mrac.gamma[1] >= 0");
  EXPECT_EQ(ErrorOf(With("input.tau", -0.1)), "input.tau = -0.1 violates input.tau >= 0");
}

TEST(Config, ImproperOrUnstableTransferFunction) {
  const std::string improper =
      ErrorOf(With("input.structural_filter", Json{{"num", {1.0, 2.0, 3.0}}, {"den", {1.0, 1.0}}}));
  EXPECT_EQ(improper.rfind("input.structural_filter: improper transfer function", 0), 0u)
      << improper;
  const std::string unstable =
      ErrorOf(With("input.actuator.den", Json::array({1.0, -81.0, 3564.0, 19800.0})));
  EXPECT_EQ(unstable.rfind("input.actuator.den: unstable transfer function", 0), 0u) << unstable;
  const std::string biproper =
      ErrorOf(With("input.actuator", Json{{"num", {1.0, 1.0}}, {"den", {1.0, 2.0}}}));
  EXPECT_NE(biproper.find("must be strictly proper"), std::string::npos) << biproper;
}

TEST(Config, Q0MustBePositiveDefinite) {
  EXPECT_EQ(ErrorOf(With("reference.Q0", Json::array({{1, 0, 0}, {0, -1, 0}, {0, 0, 1}}))),
            "reference.Q0: must be positive definite");
  EXPECT_EQ(ErrorOf(With("reference.Q0", Json::array({{1, 0.5, 0}, {0, 1, 0}, {0, 0, 1}}))),
            "reference.Q0: must be symmetric");
}

TEST(Config, ReferenceModelMustBeHurwitz) {
  // A positive load-factor integral gain of this size destabilises the nominal loop.
  const std::string e = ErrorOf(With("baseline.ky", Json::array({5e-4, 2e-3, 5e-2})));
  EXPECT_EQ(e.rfind("baseline.ky: reference model A_M is not Hurwitz", 0), 0u) << e;
}

TEST(Config, MalformedJsonFile) {
  testing::TempDir dir("cfg");
  const std::string p = dir / "bad.json";
  std::ofstream(p) << "{ \"plant\": { \"Za\": -0.704, } ";
  try {
    LoadConfig(p);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos);
  }
}

// Numbers in messages and reports: the shortest text that reads back, written as people write
// them (10, not 1e+01).
TEST(FormatNumber, ShortestTextThatReadsBack) {
  EXPECT_EQ(FormatNumber(10.0), "10");
  EXPECT_EQ(FormatNumber(250.0), "250");
  EXPECT_EQ(FormatNumber(100000.0), "100000");
  EXPECT_EQ(FormatNumber(0.3), "0.3");
  EXPECT_EQ(FormatNumber(0.0001), "0.0001");
  EXPECT_EQ(FormatNumber(-0.001), "-0.001");
  EXPECT_EQ(FormatNumber(1e-6), "1e-06");
  EXPECT_EQ(FormatNumber(0.0), "0");
  EXPECT_EQ(FormatNumber(6 * 0.05), "0.30000000000000004");
  EXPECT_EQ(FormatNumber(1e21), "1e+21");
  EXPECT_EQ(FormatNumber(999.9999999999999), "999.9999999999999");
  EXPECT_EQ(FormatNumber(1e16), "10000000000000000");
  EXPECT_EQ(FormatNumber(1e17), "1e+17");
  EXPECT_EQ(FormatNumber(5e-324), "5e-324");
  for (double v : {1.0 / 3.0, 77.38, -1.423, 19800.0, 5.21e-5, 123456.789, 2.0 / 7.0 * 1e-9,
                   9007199254740993.0, std::ldexp(1.0, -44), 2.2250738585072014e-308})
    EXPECT_EQ(std::strtod(FormatNumber(v).c_str(), nullptr), v) << FormatNumber(v);
  // Every power of two, where the spacing of doubles changes, and their neighbours.
  for (int k = -1074; k <= 1023; ++k) {
    const double p = std::ldexp(1.0, k);
    for (double v : {p, std::nextafter(p, 0.0), std::nextafter(p, INFINITY)})
      ASSERT_EQ(std::strtod(FormatNumber(v).c_str(), nullptr), v) << k << ": " << FormatNumber(v);
  }
}

TEST(ReferenceModel, LyapunovSolutionAndEigenvalues) {
  const CaseConfig c = testing::PaperCase();
  const ReferenceModel m = ReferenceModel::Build(c.design, c.plant.V / c.plant.g, c.baseline, c.Q0);
  const Eigen::Matrix3d residual = m.A_M.transpose() * m.P + m.P * m.A_M + c.Q0;
  EXPECT_LT(residual.cwiseAbs().maxCoeff(), 1e-9 * m.P.norm());
  Eigen::Vector3cd ev = m.A_M.eigenvalues();
  std::sort(ev.data(), ev.data() + 3, [](auto a, auto b) { return a.imag() < b.imag(); });
  // docs/model.md section 5: -0.473 +- 1.003j, -0.580.
  EXPECT_NEAR(ev[0].real(), -0.473, 5e-4);
  EXPECT_NEAR(ev[0].imag(), -1.003, 5e-4);
  EXPECT_NEAR(ev[1].real(), -0.580, 5e-4);
  EXPECT_NEAR(ev[2].imag(), 1.003, 5e-4);
}

TEST(TransferFunction, StateSpaceAndSeriesMatchTheProductOfResponses) {
  const InputChannelParams p;
  const InputChannel ch = InputChannel::FromParams(p);
  const StateSpace ss = ch.ToStateSpace();
  EXPECT_EQ(ss.states(), 5);
  for (double w : {0.1, 1.0, 10.0, 100.0}) {
    const std::complex<double> want =
        p.structural_filter.At(w) * p.computer_delay.At(w) * p.actuator.At(w);
    EXPECT_LT(std::abs(ss.At(w)(0) - want), 1e-12 * std::abs(want)) << w;
  }
  // The Pade section is all-pass: unit magnitude, phase of a 26 ms delay at low frequency.
  EXPECT_NEAR(std::abs(p.computer_delay.At(3.0)), 1.0, 1e-12);
  EXPECT_NEAR(std::arg(p.computer_delay.At(1.0)), -0.026, 1e-5);
}

// A margin search builds a loop per delay on one chain; the chain's realisation is checked once
// per thread while it is among the last 8 checked, and a chain that differs in one bit is checked.
TEST(InputChannel, AChainCheckedLatelyOnThisThreadIsNotCheckedAgain) {
  InputChannelParams p;
  p.actuator.num[0] = 5.000123;  // a chain no other test of this process builds
  const std::uint64_t before = InputChannel::RealisationChecks();
  const InputChannel first = InputChannel::FromParams(p);
  EXPECT_EQ(InputChannel::RealisationChecks(), before + 1);
  const InputChannel again = InputChannel::FromParams(p);
  EXPECT_EQ(InputChannel::RealisationChecks(), before + 1);
  EXPECT_EQ(again.combined().num, first.combined().num);
  EXPECT_EQ(again.combined().den, first.combined().den);
  EXPECT_EQ(again.order(), first.order());

  CaseConfig cfg = ParseConfig(PaperJson());
  cfg.input = p;
  for (double tau : {0.0, 0.05, 0.1, 0.2}) {
    const ClosedLoop loop(cfg, ParseController("mrac"), cfg.plant, tau);
    EXPECT_EQ(loop.channel().combined().den, first.combined().den);
  }
  EXPECT_EQ(InputChannel::RealisationChecks(), before + 1);

  InputChannelParams next = p;
  next.actuator.num[0] = std::nextafter(p.actuator.num[0], 10.0);
  (void)InputChannel::FromParams(next);
  EXPECT_EQ(InputChannel::RealisationChecks(), before + 2);
  // Seven more chains: p is the oldest of the 9 checked, no longer remembered.
  for (int k = 1; k <= 7; ++k) {
    next.actuator.num[0] = 5.000123 + 1e-4 * k;
    (void)InputChannel::FromParams(next);
  }
  EXPECT_EQ(InputChannel::RealisationChecks(), before + 9);
  (void)InputChannel::FromParams(p);
  EXPECT_EQ(InputChannel::RealisationChecks(), before + 10);
}

// A check's message is built only when the check fails, and reads "<path>: <message>".
TEST(RequireThat, BuildsALazyMessageOnlyWhenItThrows) {
  int built = 0;
  const auto message = [&] {
    ++built;
    return "the value is " + FormatNumber(0.25);
  };
  RequireThat(true, "input", message);
  EXPECT_EQ(built, 0);
  try {
    RequireThat(false, "input", message);
    ADD_FAILURE() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "input");
    EXPECT_STREQ(e.what(), "input: the value is 0.25");
  }
  EXPECT_EQ(built, 1);
}

// The CLI turns each bad input into exit code 2, one message naming the field, and writes
// nothing under --out.
TEST(Cli, BadInputExitsTwoAndWritesNothing) {
  testing::TempDir dir("cli");
  const std::string out = dir / "out";
  struct Case {
    std::string args;
    std::string expect;
  };
  Json bad = PaperJson();
  bad["sim"]["dt"] = -1;
  const std::string bad_cfg = testing::WriteJson(dir, "bad.json", bad);
  const std::vector<Case> cases = {
      {"--config " + bad_cfg, "sim.dt = -1 violates sim.dt > 0"},
      {"--set plant.Mx=1", "plant.Mx: unknown key"},
      {"--set sim.dt=\\\"x\\\"", "sim.dt: expected a number, got a string"},
      {"--set projection.lambda_min=6", "violates projection.lambda_min < projection.lambda_max"},
      {"--controller pid", "--controller = \"pid\" violates"},
      {"--command steps:1", "--command"},
      {"--config /nonexistent.json", "/nonexistent.json: cannot open file"},
  };
  for (const auto& c : cases) {
    const std::string base = c.args.rfind("--config", 0) == 0
                                 ? "simulate "
                                 : "simulate --config " + testing::PaperConfigPath() + " ";
    const auto r = testing::RunCli(base + c.args + " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.args;
  }
}

TEST(Cli, SimulateWritesTimeseriesAndSummary) {
  testing::TempDir dir("sim");
  const auto r =
      testing::RunCli("simulate --config " + testing::PaperConfigPath() +
                      " --controller l1 --set input.tau=0.05 --every 10 --out " + dir.str());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string csv = testing::ReadText(dir / "timeseries.csv");
  const std::string header = csv.substr(0, csv.find('\n'));
  for (const char* col : {"t", "r", "nz", "q", "alpha", "eta", "u_cmd", "nz_m", "nz_des",
                          "lambda_hat", "theta_nz", "theta_q", "theta_eI"}) {
    EXPECT_NE(("," + header + ",").find("," + std::string(col) + ","), std::string::npos) << col;
  }
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 2501);
  const Json s = ReadJsonFile(dir / "summary.json");
  EXPECT_EQ(s.at("status"), "ok");
  EXPECT_EQ(s.at("controller"), "l1");
  EXPECT_EQ(s.at("provenance").at("config").at("input").at("tau"), 0.05);
  EXPECT_TRUE(s.at("provenance").contains("version"));
  EXPECT_FALSE(std::filesystem::exists(dir / "timeseries.csv.tmp"));
}

}  // namespace
}  // namespace adaptune

namespace adaptune {
namespace {

// Case version 2: one sigma per law, the version-1 `sigma` refused with its replacements named.
TEST(ConfigV2, TwoSigmaPerLawAndTheOldKeyNamesItsReplacement) {
  const CaseConfig c = testing::PaperCase();
  EXPECT_EQ(testing::MracOf(c).sigma_theta, 1e6);
  EXPECT_EQ(testing::MracOf(c).sigma_lambda, 0.01);
  EXPECT_EQ(testing::L1Of(c).adapt.sigma_theta, 1e6);
  EXPECT_EQ(testing::L1Of(c).adapt.sigma_lambda, 0.01);
  for (const char* law : {"mrac", "l1"}) {
    Json j = PaperJson();
    j[law]["sigma"] = 0.01;
    EXPECT_EQ(ErrorOf(j), std::string(law) + ".sigma: replaced by " + law + ".sigma_theta and " +
                              law +
                              ".sigma_lambda (case version 2; both = 0.01 gives the "
                              "version-1 behaviour)");
    EXPECT_EQ(ErrorOf(With(std::string(law) + ".sigma_theta", -1.0)),
              std::string(law) + ".sigma_theta = -1 violates " + law + ".sigma_theta >= 0");
    EXPECT_EQ(ErrorOf(With(std::string(law) + ".sigma_lambda", "x")),
              std::string(law) + ".sigma_lambda: expected a number, got a string");
    Json k = PaperJson();
    k[law].erase("sigma_lambda");
    EXPECT_EQ(ErrorOf(k), std::string(law) + ".sigma_lambda: missing key");
  }
}

// Case version 2 of the margin test: its windows, the removed `window` key, and bad values.
TEST(ConfigV2, MarginWindowsAndTheirRules) {
  const CaseConfig c = testing::PaperCase();
  EXPECT_EQ(c.tdm.horizon, 60.0);
  EXPECT_EQ(c.tdm.first_window.begin, 20.0);
  EXPECT_EQ(c.tdm.first_window.end, 30.0);
  EXPECT_EQ(c.tdm.last_window.begin, 50.0);
  EXPECT_EQ(c.tdm.last_window.end, 60.0);
  EXPECT_EQ(c.tdm.scan_step, 0.01);
  EXPECT_EQ(c.tdm.resolution, 0.002);
  EXPECT_EQ(c.tdm.hq_grid, 0.01);
  Json j = PaperJson();
  j["tdm"]["window"] = 10.0;
  EXPECT_NE(ErrorOf(j).find("tdm.window: replaced by tdm.first_window and tdm.last_window"),
            std::string::npos)
      << ErrorOf(j);
  EXPECT_EQ(ErrorOf(With("tdm.last_window", Json{50.0, 70.0})),
            "tdm.last_window[1] = 70 violates tdm.last_window[1] <= tdm.horizon (= 60)");
  EXPECT_EQ(ErrorOf(With("tdm.first_window", Json{30.0, 20.0})),
            "tdm.first_window[1] = 20 violates tdm.first_window[1] > tdm.first_window[0] (= 30)");
  EXPECT_EQ(ErrorOf(With("tdm.first_window", Json{20.0, 55.0})),
            "tdm.first_window[1] = 55 violates tdm.first_window[1] <= tdm.last_window[0] (= 50)");
  EXPECT_EQ(ErrorOf(With("tdm.first_window", Json{-1.0, 30.0})),
            "tdm.first_window[0] = -1 violates tdm.first_window[0] >= 0");
  EXPECT_EQ(ErrorOf(With("tdm.first_window", Json{20.0})),
            "tdm.first_window: expected 2 numbers, got 1");
  EXPECT_EQ(ErrorOf(With("tdm.hq_grid", 0.0)), "tdm.hq_grid = 0 violates tdm.hq_grid > 0");
  EXPECT_EQ(ErrorOf(With("tdm.hq_grid", 3.0)),
            "tdm.hq_grid = 3 violates tdm.hq_grid <= tdm.max_delay");
  EXPECT_EQ(ErrorOf(With("tdm.scan_step", 3.0)),
            "tdm.scan_step = 3 violates tdm.scan_step <= tdm.max_delay");
}

// The CLI: bad input to every new key and flag exits 2, names it, and writes nothing.
TEST(ConfigV2, BadNewKeysAndFlagsExitTwoAndWriteNothing) {
  const testing::TempDir dir("v2-bad");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"tdm --set mrac.sigma_theta=-1", "mrac.sigma_theta"},
      {"tdm --set l1.sigma_lambda=-0.5", "l1.sigma_lambda"},
      {"tdm --set tdm.first_window=[30,20]", "tdm.first_window[1]"},
      {"tdm --set tdm.last_window=[50,61]", "tdm.last_window[1]"},
      {"tdm --set tdm.hq_grid=-1", "tdm.hq_grid"},
      {"tdm --strip 0:0.3", "--strip"},
      {"tdm --strip 0:0.3:1", "--strip"},
      {"tdm --strip 0.3:0.1:5", "--strip"},
      {"tdm --strip -1:0.3:5", "--strip"},
      {"tdm --strip 0:9:5", "--strip"},
      {"tdm --strip 0:x:5", "--strip"},
      {"tdm --strip 0:0.3:1e9", "--strip"},
      {"tune --controller mrac --set tuner.screen_scan_step=0.001", "tuner.screen_scan_step"},
      {"tune --controller mrac --verification-grid 0.1", "tuner.verification_grid"},
      {"tune --controller mrac --set tuner.verification_grid=-1", "tuner.verification_grid"},
      {"reproduce --set report.seeds=0", "report.seeds"},
      {"reproduce --set report.profiles.quick.seeds=1.5", "report.profiles.quick.seeds"},
  };
  for (const auto& [args, key] : cases) {
    SCOPED_TRACE(args);
    const std::string out = dir / "out";
    const testing::CliResult r =
        testing::RunCli(args + " --config " + testing::PaperConfigPath() + " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(key), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(out));
  }
}

}  // namespace
}  // namespace adaptune

namespace adaptune {
namespace {

// plant.eta_bias: a constant matched input disturbance, the elevator the aircraft sees is
// eta + d in all three equations (to round-off: the bias term is added before the eta term);
// 0 leaves every number as it is, even the sign of a zero; refused beyond 0.5 rad.
TEST(Plant, EtaBiasIsAMatchedInputDisturbance) {
  PlantParams p = testing::PaperCase().plant;
  const ShortPeriodPlant nominal(p);
  p.eta_bias = 0.01;
  const ShortPeriodPlant biased(p);
  for (const double eta : {0.0, -0.02, 0.005}) {
    // The rates are below 2 in size here: 1e-15 is a few units in the last place.
    EXPECT_NEAR(biased.AlphaRate(0.01, 0.02, eta), nominal.AlphaRate(0.01, 0.02, eta + 0.01),
                1e-15);
    EXPECT_NEAR(biased.PitchRate(0.03, 0.02, eta), nominal.PitchRate(0.03, 0.02, eta + 0.01),
                1e-15);
    EXPECT_NEAR(biased.LoadFactor(0.01, eta), nominal.LoadFactor(0.01, eta + 0.01), 1e-15);
  }
  // d = 0: the model's equations as written, bit for bit.
  const ShortPeriodCoefficients& c = p.coef;
  for (const double eta : {0.0, -0.02, 0.005}) {
    EXPECT_EQ(nominal.AlphaRate(0.01, 0.02, eta),
              (c.Za * 0.01 + (1.0 + c.Zq) * 0.02) + c.Ze * p.lambda * eta);
    EXPECT_EQ(nominal.LoadFactor(0.01, eta),
              -(p.V / p.g) * c.Za * 0.01 + -(p.V / p.g) * c.Ze * p.lambda * eta);
  }
  // Both terms of nz are -0.0 here; a bias held as +0.0 would turn the sum into +0.0.
  EXPECT_TRUE(std::signbit(nominal.LoadFactor(-0.0, -0.0)));
  EXPECT_NE(biased.LoadFactor(0.0, 0.0), 0.0);
  EXPECT_EQ(ErrorOf(With("plant.eta_bias", 0.6)),
            "plant.eta_bias = 0.6 violates |plant.eta_bias| <= 0.5 rad");
}

}  // namespace
}  // namespace adaptune
