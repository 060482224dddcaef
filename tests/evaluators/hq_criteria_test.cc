// The handling-qualities criteria on the paper case (evaluators/hq_criteria.h, adaptune hq):
// the baseline's measured criteria against its exact LTI model, a delay that adds to tau_e, the
// statuses of runs and fits that cannot give a criterion, the config section's checks and the
// subcommand's files.
#include "adaptune/evaluators/hq_criteria.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>

#include "adaptune/evaluators/frequency_response.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;
using testing::RunCli;
using testing::TempDir;

std::string ErrorOf(const std::vector<std::string>& sets) {
  try {
    ReadHqParams(PaperCase(sets));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

HqEvaluation Evaluate(const CaseConfig& cfg, ControllerKind kind, double tau) {
  const HqParams hp = ReadHqParams(cfg);
  const MapParams mp = ReadMapParams(cfg);
  const PlantParams truth = MakeCell(cfg, mp, {}, {}).truth;
  return EvaluateHq(cfg, hp, ReadFrf(cfg), mp, ClosedLoop(cfg, kind, truth, tau), truth, true,
                    true);
}

TEST(HqCriteria, NAlphaIsVOverGTimesMinusZa) {
  const CaseConfig cfg = PaperCase();
  EXPECT_NEAR(LoadFactorPerAlpha(cfg.plant), 253.7 / 9.81 * 0.704, 1e-12);
  EXPECT_NEAR(LoadFactorPerAlpha(cfg.plant), 18.21, 0.01);
}

TEST(HqCriteria, ChirpResponsesMeasureNzAsTheFrfEvaluatorDoes) {
  const CaseConfig cfg = PaperCase();
  const FrfParams p = ReadFrf(cfg);
  const FrfResult frf = FrequencyResponseStudy(cfg, p, {ControllerKind::kBaseline});
  const ChirpResponses m =
      MeasureChirpResponses(cfg, p, ClosedLoop(cfg, ControllerKind::kBaseline));
  ASSERT_EQ(m.nz.H.size(), frf.runs[0].estimate.H.size());
  for (size_t i = 0; i < m.nz.H.size(); ++i) {
    if (!frf.runs[0].estimate.resolved(i)) {
      EXPECT_FALSE(m.nz.resolved(i));
      continue;
    }
    EXPECT_EQ(m.nz.H[i], frf.runs[0].estimate.H[i]) << i;  // bit for bit
    EXPECT_EQ(m.nz.coherence[i], frf.runs[0].estimate.coherence[i]) << i;
  }
}

TEST(HqCriteria, BaselineNominalCriteriaAgreeWithItsExactModel) {
  // With the pitch break off (the map's plant) the baseline loop is LTI, and its exact q/r is
  // the desired loop's (design = plant in the paper case). The measured criteria must agree
  // with the same computations on the exact response.
  const CaseConfig cfg = PaperCase();
  const HqParams hp = ReadHqParams(cfg);
  const HqEvaluation e = Evaluate(cfg, ControllerKind::kBaseline, 0.0);
  ASSERT_EQ(e.chirp_status, SimStatus::kOk);
  ASSERT_TRUE(e.loes_q.ok()) << e.loes_q.message;
  const StateSpace q = DesiredLoopPitchRateModel(cfg);
  std::vector<std::complex<double>> exact = ExactResponse(q, e.omega);
  for (size_t i = 0; i < exact.size(); ++i)
    if (!std::isfinite(e.q_r[i].real())) exact[i] = {NAN, NAN};  // the same points
  const LoesFit fe = FitLoes(e.omega, exact, LoesForm::kPitchRate, hp.loes);
  EXPECT_NEAR(e.loes_q.model.omega_sp, fe.model.omega_sp, 0.01 * fe.model.omega_sp);
  EXPECT_NEAR(e.loes_q.model.zeta_sp, fe.model.zeta_sp, 0.02 * fe.model.zeta_sp);
  EXPECT_NEAR(e.loes_q.model.tau_e, fe.model.tau_e, 0.005);
  // The measured response is the exact one to the estimator's accuracy: the fit's cost too.
  EXPECT_NEAR(e.loes_q.cost, fe.cost, 0.2 * fe.cost);
  // CAP = omega_sp^2 / (n/alpha), n/alpha = 18.21 g/rad.
  EXPECT_NEAR(e.cap, e.loes_q.model.omega_sp * e.loes_q.model.omega_sp / 18.2061, 1e-4);
  // Bandwidth of the exact theta/r on a dense grid against the measured one.
  const std::vector<double> w = LogGrid(0.1, 10.0, 2000);
  std::vector<double> db, deg;
  const std::vector<double> ph = UnwrappedPhaseDeg(ExactResponse(q, w));
  for (size_t i = 0; i < w.size(); ++i) {
    db.push_back(20.0 * std::log10(std::abs(q.At(w[i])(0)) / w[i]));
    deg.push_back(ph[i] - 90.0);
  }
  const BandwidthResult be = PitchAttitudeBandwidth(w, db, deg);
  ASSERT_TRUE(be.ok()) << be.message;
  ASSERT_TRUE(e.bandwidth.ok()) << e.bandwidth.message;
  // The estimate's phase error (up to 1.8 deg on the desired loop, configs/README.md) moves the
  // -135 deg crossing by a few per cent where the phase falls slowly.
  EXPECT_NEAR(*e.bandwidth.omega_bw, *be.omega_bw, 0.04 * *be.omega_bw);
  EXPECT_NEAR(*e.bandwidth.phase_delay_s, *be.phase_delay_s, 0.03 * *be.phase_delay_s);
  EXPECT_EQ(e.bandwidth.limited_by, be.limited_by);
  // Dropback of an LTI loop after a long hold: minus the attitude ramp's lag, which is
  // -G'(0)/G(0) = C A^-2 B / (C A^-1 B) of the exact q/r... with G = C (sI - A)^-1 B:
  // G(0) = -C A^-1 B, G'(0) = -C A^-2 B, lag = -G'(0)/G(0).
  const Eigen::MatrixXd Ai = q.A.inverse();
  const double g0 = -(q.C * Ai * q.B)(0), g1 = -(q.C * Ai * Ai * q.B)(0);
  const double lag = -g1 / g0;
  ASSERT_TRUE(e.dropback.valid && e.dropback.steady) << e.dropback.message;
  EXPECT_NEAR(e.dropback.dropback_ratio_s, -lag, 2e-3);
  // 1 g: q_ss = g / V once steady (the slowest mode, at 0.61 rad/s, leaves 0.1 % after 15 s).
  EXPECT_NEAR(e.dropback.q_ss, 9.81 / 253.7, 0.005 * 9.81 / 253.7);
  // Every criterion has its level stated.
  for (const LevelVerdict* v :
       {&e.cap_level, &e.tau_e_level, &e.bandwidth_level, &e.dropback_level})
    EXPECT_TRUE(v->evaluated()) << v->reason;
}

TEST(HqCriteria, TheQrZeroIsFittedOrHeldAtTheAirframes) {
  // "fit" (the paper case) searches 1/T_theta2: on the baseline loop, whose q/r shows no lead in
  // 0.1-10 rad/s (the integral loop's pole cancels the airframe's zero), it ends on the search's
  // upper bound. "airframe" holds it at -Za = 0.704 1/s; the match is then far worse (that
  // mismatch, not the zero, is what says this loop is unlike a classical LOES).
  const HqEvaluation fit = Evaluate(PaperCase(), ControllerKind::kBaseline, 0.0);
  const HqEvaluation held = Evaluate(PaperCase({"hq_criteria.loes.one_over_T_theta2=airframe"}),
                                     ControllerKind::kBaseline, 0.0);
  EXPECT_FALSE(fit.loes_q.zero_held);
  EXPECT_EQ(fit.loes_q.status, LoesStatus::kAtBound);
  EXPECT_GT(fit.loes_q.model.one_over_T_theta2, 10.0);
  EXPECT_TRUE(held.loes_q.zero_held);
  EXPECT_EQ(held.loes_q.model.one_over_T_theta2, 0.704);
  EXPECT_GT(held.loes_q.cost, 10.0 * fit.loes_q.cost);
  EXPECT_FALSE(held.loes_q.good);
  // CAP from each fit's omega_sp over the same n/alpha.
  EXPECT_NEAR(held.cap, held.loes_q.model.omega_sp * held.loes_q.model.omega_sp / 18.2061, 1e-4);
  // The nz/r fit has no zero: the same either way, bit for bit.
  EXPECT_EQ(fit.loes_nz.cost, held.loes_nz.cost);
  EXPECT_EQ(fit.loes_nz.model.omega_sp, held.loes_nz.model.omega_sp);
}

TEST(HqCriteria, APureDelayAddsToTheEquivalentDelay) {
  const CaseConfig cfg = PaperCase();
  const HqEvaluation a = Evaluate(cfg, ControllerKind::kBaseline, 0.0);
  const HqEvaluation b = Evaluate(cfg, ControllerKind::kBaseline, 0.1);
  ASSERT_TRUE(a.loes_q.ok() && b.loes_q.ok());
  EXPECT_NEAR(b.loes_q.model.tau_e - a.loes_q.model.tau_e, 0.1, 0.01);
  EXPECT_EQ(b.delay_s, 0.1);
}

TEST(HqCriteria, ADivergedLoopIsWorseThanEveryLevelNotACrash) {
  // MRAC without hedging at the default gains diverges on the chirp and on the pulse.
  const HqEvaluation e = Evaluate(PaperCase(), ParseController("mrac_nohedge"), 0.0);
  EXPECT_EQ(e.chirp_status, SimStatus::kDiverged);
  EXPECT_EQ(e.pulse_status, SimStatus::kDiverged);
  EXPECT_EQ(e.loes_q.status, LoesStatus::kInsufficientData);
  EXPECT_EQ(e.cap_level.Name(), "worse than 3");
  EXPECT_EQ(e.bandwidth_level.Name(), "worse than 2");
  EXPECT_EQ(e.dropback_level.Name(), "worse than 1");
  EXPECT_EQ(e.cap_level.reason, "the run diverged");
  const Json j = ToJson(e);
  EXPECT_EQ(j["chirp"]["status"], "diverged");
  EXPECT_EQ(j["loes"]["status"], "insufficient_data");
  EXPECT_EQ(j["criteria"]["cap"]["level"], 4);
  EXPECT_TRUE(j["criteria"]["cap"]["value"].is_null());
}

TEST(HqCriteria, NoTrustedDataIsAStatedStatus) {
  // A coherence threshold no estimate reaches: no trusted point, no fit, no bandwidth; each
  // criterion says why it was not evaluated.
  const HqEvaluation e =
      Evaluate(PaperCase({"frf.coherence_min=1"}), ControllerKind::kBaseline, 0.0);
  EXPECT_EQ(e.loes_q.status, LoesStatus::kInsufficientData);
  EXPECT_FALSE(e.cap_level.evaluated());
  EXPECT_EQ(e.cap_level.reason, "q/r: 0 usable points in [0.1, 10] rad/s, the fit needs 10");
  EXPECT_FALSE(e.bandwidth_level.evaluated());
  EXPECT_EQ(e.bandwidth_level.reason, "fewer than two usable points of theta/r");
  EXPECT_EQ(e.cap_level.Name(), "not evaluated");
  // The dropback needs no chirp.
  EXPECT_TRUE(e.dropback_level.evaluated());
}

TEST(HqCriteria, SectionIsRequiredAndCheckedByName) {
  Json j = testing::PaperJson();
  j.erase("hq_criteria");
  const CaseConfig old = ParseConfig(j);  // other subcommands still run without it
  try {
    ReadHqParams(old);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "hq_criteria");
    EXPECT_NE(std::string(e.what()).find("hq_criteria: missing"), std::string::npos) << e.what();
  }
  EXPECT_EQ(
      ErrorOf({"hq_criteria.tau_e.levels[1].max_s=-0.2"}),
      "hq_criteria.tau_e.levels[1].max_s = -0.2 violates hq_criteria.tau_e.levels[1].max_s > 0");
  EXPECT_NE(ErrorOf({"hq_criteria.cap.levels[0].cap_max=0.1"})
                .find("hq_criteria.cap.levels[0].cap_max = 0.1 violates"),
            std::string::npos);
  EXPECT_NE(ErrorOf({"hq_criteria.bandwidth.levels[0].tau_p_max_s[2]=[6.0,0.035]"})
                .find("hq_criteria.bandwidth.levels[0].tau_p_max_s[2][0] = 6 violates"),
            std::string::npos);
  EXPECT_NE(ErrorOf({"hq_criteria.cap.levels[0].zeta_mn=0.3"}).find("zeta_mn"), std::string::npos);
  EXPECT_NE(ErrorOf({"hq_criteria.dropback.hold_s=1"}).find("hold_s >= 2"), std::string::npos);
  EXPECT_NE(ErrorOf({"hq_criteria.cap.levels=[]"}).find("expected a non-empty array of levels"),
            std::string::npos);
  EXPECT_EQ(ErrorOf({}), "no error");
}

TEST(HqCriteria, MapCriterionNamesAreChecked) {
  EXPECT_EQ(ParseHqCriterion("bandwidth", "map.criterion"), HqCriterion::kBandwidth);
  try {
    ParseHqCriterion("cpa", "map.criterion");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "map.criterion = \"cpa\" is not a criterion (cap, tau_e, bandwidth or dropback)");
  }
}

TEST(MapCriterion, EveryCellGetsTheCriterionOfItsOwnPlant) {
  const CaseConfig cfg = PaperCase({"map.criterion=\"dropback\""});
  const MapParams p = ReadMapParams(cfg);
  ASSERT_TRUE(p.criterion);
  const MapResult m =
      EvaluateMap(cfg, p, {ParseAxisSpec("plant.lambda=0.5,1")}, {ControllerKind::kBaseline});
  ASSERT_EQ(m.outcomes[0].size(), 2u);
  for (const CellOutcome& o : m.outcomes[0]) {
    ASSERT_TRUE(o.criterion);
    EXPECT_EQ(o.criterion->criterion, HqCriterion::kDropback);
    EXPECT_TRUE(o.criterion->verdict.evaluated()) << o.criterion->verdict.reason;
  }
  // The lambda = 1 cell is the nominal plant: the criterion is the hq evaluation's.
  const HqEvaluation e = Evaluate(cfg, ControllerKind::kBaseline, 0.0);
  EXPECT_EQ(m.outcomes[0][1].criterion->value, e.dropback.dropback_ratio_s);
  EXPECT_EQ(m.nominal[0].criterion->value, e.dropback.dropback_ratio_s);
  EXPECT_EQ(m.outcomes[0][1].criterion->verdict.level, e.dropback_level.level);
  // Without map.criterion nothing is added (the Table 5 outcome alone, as before).
  const CaseConfig plain = PaperCase();
  const MapResult n =
      EvaluateMap(plain, ReadMapParams(plain), {ParseAxisSpec("plant.lambda=0.5,1")},
                  {ControllerKind::kBaseline});
  EXPECT_FALSE(n.outcomes[0][0].criterion);
  EXPECT_FALSE(ToJson(n.outcomes[0][0]).contains("criterion"));
  EXPECT_EQ(n.outcomes[0][1].level, m.outcomes[0][1].level);
}

TEST(MapCriterion, CliWritesTheCriterionLevelsAndRefusesAnUnknownOne) {
  TempDir tmp("map-criterion");
  const std::string out = tmp / "map";
  const auto r = RunCli("map --config " + testing::PaperConfigPath() +
                        " --set map.criterion=cap --controllers baseline --axis "
                        "plant.Ma=-1,-0.484 --no-plot --quiet --out " +
                        out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("map.criterion cap, cells per level"), std::string::npos) << r.output;
  const Json j = ReadJsonFile(out + "/map.json");
  const Json& c = j["controllers"]["baseline"]["criterion"];
  EXPECT_EQ(c["name"], "cap");
  EXPECT_EQ(c["levels_defined"], 3);
  ASSERT_EQ(c["level"].size(), 2u);
  EXPECT_EQ(c["level_counts"].size(), 5u);
  EXPECT_TRUE(c["value"][1].is_number());
  // A stiffer airframe (Ma more negative), a higher short-period frequency: a larger CAP.
  EXPECT_GT(c["value"][0].get<double>(), c["value"][1].get<double>());
  const std::string csv = testing::ReadText(out + "/map.csv");
  EXPECT_NE(csv.substr(0, csv.find('\n')).find(",criterion_value,criterion_level"),
            std::string::npos);
  const auto bad = RunCli("map --config " + testing::PaperConfigPath() +
                          " --set map.criterion=cpa --out " + (tmp / "bad"));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("map.criterion = \"cpa\" is not a criterion"), std::string::npos)
      << bad.output;
  EXPECT_FALSE(std::filesystem::exists(tmp / "bad"));
}

TEST(HqCli, WritesJsonCsvAndChartsWithTheIssueKeys) {
  TempDir tmp("hq-cli");
  const std::string out = tmp / "hq";
  const auto r = RunCli("hq --config " + testing::PaperConfigPath() +
                        " --controllers baseline,mrac --delays 0.1 --threads 2 --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json j = ReadJsonFile(out + "/hq.json");
  for (const char* k : {"baseline", "mrac"}) {
    const Json& c = j["controllers"][k];
    for (const char* key :
         {"omega_sp_rad_s", "zeta_sp", "tau_e_s", "one_over_T_theta2", "fit_cost"})
      EXPECT_TRUE(c["loes"][key].is_number()) << k << " " << key;
    for (const char* crit : {"cap", "tau_e", "bandwidth", "dropback"}) {
      EXPECT_TRUE(c["criteria"][crit].contains("value")) << k << " " << crit;
      EXPECT_TRUE(c["criteria"][crit]["level"].is_number()) << k << " " << crit;
      EXPECT_TRUE(c["criteria"][crit]["level_name"].is_string());
    }
    EXPECT_EQ(c["label"], "nominal");
    ASSERT_EQ(c["delayed"].size(), 1u);
    EXPECT_EQ(c["delayed"][0]["delay_s"], 0.1);
  }
  EXPECT_NEAR(j["n_alpha_g_per_rad"].get<double>(), 18.2061, 1e-3);
  EXPECT_EQ(j["hq_criteria"]["category"], "A");
  EXPECT_TRUE(j["provenance"]["config"].contains("hq_criteria"));
  const std::string csv = testing::ReadText(out + "/hq.csv");
  EXPECT_EQ(csv.substr(0, csv.find(',')), "controller");
  const std::string loes = testing::ReadText(out + "/loes.csv");
  EXPECT_EQ(loes.substr(0, loes.find('\n')),
            "controller,omega_rad_s,q_r_db,q_r_deg,loes_db,loes_deg");
  for (const char* f : {"cap_zeta.png", "cap_zeta.svg", "bandwidth_phase_delay.png",
                        "bandwidth_phase_delay.svg", "loes_fit.png", "loes_fit.svg"})
    EXPECT_TRUE(std::filesystem::is_regular_file(out + "/" + f)) << f;
}

TEST(HqCli, AFitRangeWithoutDataIsAStatusInTheOutput) {
  // 20-30 rad/s lies above the chirp's 10 rad/s: no point to fit. Not an error: hq.json says so
  // for each fit and each criterion that needs it, and the dropback is still evaluated.
  TempDir tmp("hq-range");
  const std::string out = tmp / "hq";
  const auto r = RunCli("hq --config " + testing::PaperConfigPath() +
                        " --controllers baseline --set hq_criteria.loes.omega_min=20 --set "
                        "hq_criteria.loes.omega_max=30 --no-plot --out " +
                        out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json c = ReadJsonFile(out + "/hq.json")["controllers"]["baseline"];
  EXPECT_EQ(c["loes"]["status"], "insufficient_data");
  EXPECT_EQ(c["loes"]["message"], "q/r: 0 usable points in [20, 30] rad/s, the fit needs 10");
  EXPECT_TRUE(c["loes"]["omega_sp_rad_s"].is_null());
  EXPECT_TRUE(c["criteria"]["cap"]["level"].is_null());
  EXPECT_EQ(c["criteria"]["cap"]["level_name"], "not evaluated");
  EXPECT_EQ(c["criteria"]["tau_e"]["reason"], c["loes"]["message"]);
  EXPECT_TRUE(c["criteria"]["dropback"]["level"].is_number());
}

TEST(HqCli, BadInputExitsTwoAndWritesNothing) {
  TempDir tmp("hq-bad");
  const std::string out = tmp / "hq";
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"--delays -0.1", "--delays"},
           {"--delays 2.5", "--delays = 2.5 violates --delays <= tdm.max_delay = 2"},
           {"--delays 0.1,x", "--delays"},
           {"--controllers desired", "\"desired\" ignores the plant"},
           {"--set hq_criteria.loes.min_points=2", "hq_criteria.loes.min_points = 2 violates"}}) {
    const auto r =
        RunCli("hq --config " + testing::PaperConfigPath() + " " + args + " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << args << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  }
}

}  // namespace
}  // namespace adaptune
