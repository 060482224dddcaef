#include "adaptune/evaluators/robust_map.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "adaptune/src/command.h"
#include "adaptune/src/input_channel.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

/// Map options of `threads` threads, the rest their defaults.
MapOptions Threads(int threads) {
  MapOptions o;
  o.threads = threads;
  return o;
}

using testing::PaperCase;
using testing::ReadText;

namespace fs = std::filesystem;

// ADAPTUNE_PROFILE=full runs the paper-size grids; the default (ci) smaller ones with the
// same assertions.
bool FullProfile() {
  const char* p = std::getenv("ADAPTUNE_PROFILE");
  return p != nullptr && std::string(p) == "full";
}

const std::string kPaper = std::string(ADAPTUNE_CONFIG_DIR) + "/paper.json";

// The message of the ConfigError `f` throws ("" if it does not throw).
template <class F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// What `adaptune simulate --config <resolved> --controller K --command C --horizon H --set ...`
// runs (src/cli/cmd_simulate.cc): the config re-parsed with the overrides, the loop of the
// case's own plant, the command parsed from its CLI form, everything recorded.
SimulationResult SimulateLikeCli(const Json& resolved, const std::vector<std::string>& sets,
                                 ControllerKind kind, const std::string& command, double horizon,
                                 CommandSpec* cmd_out = nullptr) {
  Json j = resolved;
  for (const auto& s : sets) ApplyOverride(&j, s);
  const CaseConfig c = ParseConfig(j);
  const CommandSpec cmd = ParseCommandArgument(command, c.chirp);
  if (cmd_out) *cmd_out = cmd;
  SimOptions opt;
  opt.dt = c.sim.dt;
  opt.divergence_nz = c.sim.divergence_nz;
  opt.record = Record::kAll;
  return Simulate(ClosedLoop(c, kind), cmd.Sample(c.sim.dt, StepsFor(horizon, c.sim.dt)), opt);
}

StepMetrics MetricsOf(const SimulationResult& run, const CommandSpec& cmd) {
  return ComputeStepMetrics(run.traj.t, run.traj.nz, cmd.FirstStepTime(), cmd.FirstStepValue(),
                            !run.ok());
}

void ExpectSameOutcome(const CellOutcome& a, const CellOutcome& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.level, b.level);
  EXPECT_EQ(a.t_end, b.t_end);
  EXPECT_EQ(a.metrics.diverged, b.metrics.diverged);
  EXPECT_EQ(a.metrics.overshoot, b.metrics.overshoot);
  EXPECT_EQ(a.metrics.rise80_s, b.metrics.rise80_s);
  EXPECT_EQ(a.metrics.settle5_s, b.metrics.settle5_s);
  EXPECT_EQ(a.metrics.settle1_s, b.metrics.settle1_s);
}

void ExpectSameMetrics(const CellOutcome& map, const StepMetrics& sim, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(map.metrics.diverged, sim.diverged);
  EXPECT_EQ(map.metrics.overshoot, sim.overshoot);
  EXPECT_EQ(map.metrics.rise80_s, sim.rise80_s);
  EXPECT_EQ(map.metrics.settle5_s, sim.settle5_s);
  EXPECT_EQ(map.metrics.settle1_s, sim.settle1_s);
}

// ---------------------------------------------------------------------------------------------
// Axes

TEST(MapAxis, RangeHasExactEndsAndShortReadableInnerValues) {
  const MapAxis a = ParseAxisSpec("plant.Ma=-1:0.5:21");
  ASSERT_EQ(a.values.size(), 21u);
  EXPECT_TRUE(a.range);
  EXPECT_EQ(a.values.front(), -1.0);
  EXPECT_EQ(a.values.back(), 0.5);
  EXPECT_EQ(a.values[3], -0.775);  // -1 + 3 * 0.075 without the round-off of the sum
  for (int i = 0; i < 21; ++i) {
    const std::string text = FormatNumber(a.values[i]);
    EXPECT_LE(text.size(), 6u) << text;
    EXPECT_EQ(std::stod(text), a.values[i]) << text;  // a --set reads back the same double
    EXPECT_NEAR(a.values[i], -1.0 + 0.075 * i, 1e-12);
  }
  EXPECT_EQ(a.Spec(), "plant.Ma=-1:0.5:21");
  // -0.9 + 1.2 * (9/12) is -1.1e-16 in floating point: the grid has a true (positive) zero.
  const MapAxis z = ParseAxisSpec("plant.Ma=-0.9:0.3:13");
  EXPECT_EQ(z.values[9], 0.0);
  EXPECT_FALSE(std::signbit(z.values[9]));
  EXPECT_EQ(z.values[10], 0.1);
  const MapAxis l = ParseAxisSpec("plant.lambda=0.2:3:29");
  EXPECT_EQ(l.values[8], 1.0);
  EXPECT_EQ(l.values[1], 0.3);
}

TEST(MapAxis, ListsAndThePitchBreak) {
  const MapAxis a = ParseAxisSpec("plant.lambda=0.5,1,2.5");
  EXPECT_FALSE(a.range);
  EXPECT_EQ(a.values, (std::vector<double>{0.5, 1.0, 2.5}));
  EXPECT_EQ(a.Spec(), "plant.lambda=0.5,1,2.5");
  EXPECT_EQ(ParseAxisSpec("plant.pitch_break=false,true").values, (std::vector<double>{0, 1}));
  EXPECT_EQ(ParseAxisSpec("plant.pitch_break=0,1").values, (std::vector<double>{0, 1}));
  EXPECT_EQ(ParseAxisSpec("step.amplitude=-2,-1,1,2").values.size(), 4u);
}

TEST(MapAxis, BadSpecificationsNameTheField) {
  EXPECT_NE(ErrorOf([] {
              ParseAxisSpec("plant.Mx=0:1:3");
            }).find("--axis: unknown parameter \"plant.Mx\" (one of plant.Za"),
            std::string::npos);
  EXPECT_EQ(ErrorOf([] { ParseAxisSpec("plant.Ma=-1:0.5:1"); }),
            "--axis plant.Ma: points = 1 violates points >= 2");
  EXPECT_EQ(ErrorOf([] { ParseAxisSpec("plant.Ma=0.5:-1:21"); }),
            "--axis plant.Ma: min = 0.5 violates min < max = -1");
  EXPECT_EQ(ErrorOf([] { ParseAxisSpec("plant.Mq=-1:-1:5"); }),
            "--axis plant.Mq: min = -1 violates min < max = -1");
  EXPECT_EQ(ErrorOf([] { ParseAxisSpec("plant.lambda=1"); }),
            "--axis plant.lambda: points = 1 violates points >= 2 (a fixed value is a --set)");
  EXPECT_NE(ErrorOf([] {
              ParseAxisSpec("plant.lambda=1,0.5");
            }).find("--axis plant.lambda: values must be strictly increasing (1 then 0.5)"),
            std::string::npos);
  EXPECT_EQ(ErrorOf([] { ParseAxisSpec("plant.Ma=a:1:3"); }),
            "--axis plant.Ma: min \"a\" is not a finite number");
  EXPECT_EQ(ErrorOf([] { ParseAxisSpec("plant.Ma=0:1:2.5"); }),
            "--axis plant.Ma: points \"2.5\" is not an integer");
  EXPECT_EQ(ErrorOf([] { ParseAxisSpec("plant.Ma=0:1"); }),
            "--axis plant.Ma: \"0:1\" is not of the form MIN:MAX:N");
  EXPECT_NE(ErrorOf([] { ParseAxisSpec("plant.Ma"); }).find("is not of the form PATH=MIN:MAX:N"),
            std::string::npos);
  EXPECT_EQ(ErrorOf([] { ParseAxisSpec("plant.lambda=0.5,,1"); }),
            "--axis plant.lambda: value \"\" is not a finite number");
}

TEST(MapAxis, ValuesMustBeAdmissibleForTheCase) {
  const CaseConfig cfg = PaperCase();
  const MapParams p = ReadMapParams(cfg);
  auto check = [&](const std::vector<std::string>& specs) {
    return ErrorOf([&] {
      std::vector<MapAxis> axes;
      for (const auto& s : specs) axes.push_back(ParseAxisSpec(s));
      ValidateAxes(cfg, p, axes, "--axis");
    });
  };
  EXPECT_EQ(check({"plant.lambda=-1,1"}),
            "--axis plant.lambda = -1 is not admissible: plant.lambda = -1 violates "
            "plant.lambda > 0");
  EXPECT_EQ(check({"plant.Me=-1,0"}),
            "--axis plant.Me = 0 is not admissible: plant.Me: must be non-zero (the elevator "
            "must move q)");
  EXPECT_EQ(check({"step.amplitude=-1,0"}),
            "--axis step.amplitude = 0 violates step.amplitude != 0");
  EXPECT_EQ(check({"plant.pitch_break=0:1:3"}),
            "--axis plant.pitch_break = 0.5 violates plant.pitch_break in {0, 1} (or "
            "false/true)");
  EXPECT_EQ(check({"plant.Ma=-1:0:3", "plant.Ma=0,1"}), "--axis: plant.Ma given twice");
  EXPECT_EQ(check({"plant.Ma=-1:0:3", "plant.Mq=-1:0:3"}), "");
  const CaseConfig small = PaperCase({"map.max_cells=500"});
  EXPECT_EQ(ErrorOf([&] {
              ValidateAxes(small, ReadMapParams(small),
                           {ParseAxisSpec("plant.Ma=-1:0:30"), ParseAxisSpec("plant.Mq=-1:0:30")},
                           "--axis");
            }),
            "--axis: 900 cells violates cells <= map.max_cells = 500 (raise it with --set "
            "map.max_cells=N)");
  EXPECT_EQ(ErrorOf([] { ReadMapParams(PaperCase({"map.max_cells=100"})); }),
            "map.grids.malpha_mq: 441 cells violates cells <= map.max_cells = 100 (raise it with "
            "--set map.max_cells=N)");
}

TEST(MapAxis, ControllerLists) {
  EXPECT_EQ(ParseControllerList("baseline,mrac,l1").size(), 3u);
  EXPECT_EQ(ParseControllerList("l1")[0], ControllerKind::kL1);
  EXPECT_EQ(ErrorOf([] { ParseControllerList("baseline,pid"); }),
            "--controllers = \"pid\" violates --controllers in " + ControllerNames());
  EXPECT_EQ(ErrorOf([] { ParseControllerList("desired"); }),
            "--controllers: \"desired\" ignores the plant; registered controllers only");
  EXPECT_EQ(ErrorOf([] { ParseControllerList("mrac,mrac"); }),
            "--controllers: \"mrac\" given twice");
}

// ---------------------------------------------------------------------------------------------
// The map section of the config

TEST(MapConfig, PaperDefaultsAreModelSection14) {
  const MapParams p = ReadMapParams(PaperCase());
  EXPECT_EQ(p.step_time, 1.0);
  EXPECT_EQ(p.step_amplitude, 1.0);
  EXPECT_EQ(p.horizon(), 31.0);
  EXPECT_FALSE(p.pitch_break);
  EXPECT_EQ(p.controllers, AllControllers());  // every registered controller
  EXPECT_EQ(p.default_grid, "malpha_mq");
  const auto& g = p.grids.at("malpha_mq");
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].path, "plant.Ma");
  EXPECT_EQ(g[0].values.size(), 21u);
  EXPECT_EQ(g[0].values.front(), -1.0);
  EXPECT_EQ(g[0].values.back(), 0.5);
  EXPECT_EQ(g[1].path, "plant.Mq");
  EXPECT_EQ(g[1].values.front(), -1.5);
  EXPECT_EQ(g[1].values.back(), 0.0);
  const auto& l = p.grids.at("lambda");
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0].values.size(), 29u);
  EXPECT_EQ(l[0].values.front(), 0.2);
  EXPECT_EQ(l[0].values.back(), 3.0);

  // The scenario and the grids are the case's: no default in the code, a missing key is named.
  for (const char* key :
       {"step_time", "step_amplitude", "after_step", "pitch_break", "grids", "default_grid"}) {
    Json j = ReadJsonFile(kPaper);
    j["map"].erase(key);
    EXPECT_NE(ErrorOf([&] { ReadMapParams(ParseConfig(j)); }).find(std::string("map.") + key),
              std::string::npos)
        << key;
  }
  Json j = ReadJsonFile(kPaper);
  j["map"]["grids"] = Json::object();
  EXPECT_EQ(ErrorOf([&] { ReadMapParams(ParseConfig(j)); }),
            "map.grids: expected at least one named grid");
}

TEST(MapConfig, BadSectionNamesTheField) {
  EXPECT_EQ(ErrorOf([] { ReadMapParams(PaperCase({"map.grids.lambda[0].points=1"})); }),
            "map.grids.lambda[0]: points = 1 violates points >= 2");
  EXPECT_EQ(ErrorOf([] { ReadMapParams(PaperCase({"map.grids.malpha_mq[1].max=-2"})); }),
            "map.grids.malpha_mq[1]: min = -1.5 violates min < max = -2");
  EXPECT_NE(ErrorOf([] {
              ReadMapParams(PaperCase({"map.grids.lambda[0].path=\"plant.V\""}));
            }).find("map.grids.lambda[0]: unknown parameter \"plant.V\""),
            std::string::npos);
  EXPECT_EQ(ErrorOf([] { ReadMapParams(PaperCase({"map.default_grid=\"mq\""})); }),
            "map.default_grid: \"mq\" is not a key of map.grids");
  EXPECT_EQ(ErrorOf([] { ReadMapParams(PaperCase({"map.after_step=-1"})); }),
            "map.after_step = -1 violates map.after_step > 0");
  {
    Json k = ReadJsonFile(kPaper);
    k["map"]["controllers"] = {"mrac", "x"};
    EXPECT_EQ(ErrorOf([&] { ReadMapParams(ParseConfig(k)); }),
              "map.controllers = \"x\" violates map.controllers in " + ControllerNames());
    // Without the key: every registered controller.
    EXPECT_EQ(ReadMapParams(PaperCase()).controllers, AllControllers());
  }
  Json j = ReadJsonFile(kPaper);
  j["map"]["bogus"] = 1;
  EXPECT_NE(ErrorOf([&] { ReadMapParams(ParseConfig(j)); }).find("map.bogus"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Known answers

// Metrics and level of a 1 g step written out from docs/model.md section 10, independently of
// ComputeStepMetrics / HandlingQualityLevel.
struct HandMetrics {
  double overshoot, rise80, settle5, settle1;
  int level;
};
HandMetrics ByHand(const Trajectory& tr, double t0, double a, const CaseConfig& cfg) {
  HandMetrics h{0.0, INFINITY, INFINITY, INFINITY, 4};
  double peak = -INFINITY;
  for (size_t i = 0; i < tr.size(); ++i) {
    if (tr.t[i] < t0) continue;
    peak = std::max(peak, tr.nz[i]);
    if (std::isinf(h.rise80) && tr.nz[i] >= 0.8 * a) h.rise80 = tr.t[i] - t0;
  }
  h.overshoot = std::max(0.0, peak - a) / a;
  for (double* s : {&h.settle5, &h.settle1}) {
    const double band = s == &h.settle5 ? 0.05 : 0.01;
    long last_out = -1;  // the last sample outside the band
    for (size_t i = 0; i < tr.size(); ++i)
      if (tr.t[i] >= t0 && std::abs(tr.nz[i] - a) > band * a) last_out = static_cast<long>(i);
    if (last_out + 1 < static_cast<long>(tr.size()))
      *s = tr.t[last_out < 0 ? 0 : last_out + 1] - t0;
  }
  for (int l = 3; l >= 1; --l) {
    const LevelBound& b = cfg.levels[l - 1];
    if (h.overshoot < b.overshoot && h.rise80 < b.rise80_s && h.settle5 < b.settle5_s &&
        h.settle1 < b.settle1_s)
      h.level = l;
  }
  return h;
}

TEST(RobustMap, HandCheckedBaselineCells) {
  const CaseConfig cfg = PaperCase();
  const MapParams p = ReadMapParams(cfg);
  const std::vector<MapAxis> axes = {ParseAxisSpec("plant.pitch_break=0,1")};
  const MapCell off = MakeCell(cfg, p, axes, {0.0});
  const MapCell on = MakeCell(cfg, p, axes, {1.0});
  EXPECT_EQ(off.overrides, (std::vector<std::string>{"plant.pitch_break=false"}));
  EXPECT_EQ(on.overrides, (std::vector<std::string>{"plant.pitch_break=true"}));
  EXPECT_EQ(on.command, "steps:1=1");

  // Nominal plant without the pitch break: docs/model.md section 3's step, level 1.
  const CellOutcome a = EvaluateCell(cfg, p, ControllerKind::kBaseline, off);
  CommandSpec cmd;
  const SimulationResult ra = SimulateLikeCli(cfg.resolved, off.overrides,
                                              ControllerKind::kBaseline, "steps:1=1", 31.0, &cmd);
  const HandMetrics ha = ByHand(ra.traj, 1.0, 1.0, cfg);
  EXPECT_EQ(a.status, SimStatus::kOk);
  EXPECT_NEAR(ha.overshoot, 0.0458, 5e-5);
  EXPECT_NEAR(ha.rise80, 3.286, 1.5e-3);
  EXPECT_NEAR(ha.settle5, 3.876, 1.5e-3);
  EXPECT_NEAR(ha.settle1, 9.362, 1.5e-3);
  EXPECT_EQ(ha.level, 1);
  EXPECT_EQ(a.level, 1);
  EXPECT_DOUBLE_EQ(a.metrics.overshoot, ha.overshoot);
  EXPECT_DOUBLE_EQ(a.metrics.rise80_s, ha.rise80);
  EXPECT_DOUBLE_EQ(a.metrics.settle5_s, ha.settle5);
  EXPECT_DOUBLE_EQ(a.metrics.settle1_s, ha.settle1);

  // With the pitch break: about 47 % overshoot (docs/model.md section 3), worse than level 3, but
  // the run itself is fine.
  const CellOutcome b = EvaluateCell(cfg, p, ControllerKind::kBaseline, on);
  const SimulationResult rb =
      SimulateLikeCli(cfg.resolved, on.overrides, ControllerKind::kBaseline, "steps:1=1", 31.0);
  const HandMetrics hb = ByHand(rb.traj, 1.0, 1.0, cfg);
  EXPECT_EQ(b.status, SimStatus::kOk);
  EXPECT_NEAR(hb.overshoot, 0.47, 0.02);
  EXPECT_EQ(hb.level, 4);
  EXPECT_EQ(b.level, 4);
  EXPECT_DOUBLE_EQ(b.metrics.overshoot, hb.overshoot);
  EXPECT_DOUBLE_EQ(b.metrics.settle5_s, hb.settle5);
}

TEST(RobustMap, NominalCellEqualsTheSimulateRun) {
  const CaseConfig cfg = PaperCase();
  const MapParams p = ReadMapParams(cfg);
  const std::vector<ControllerKind> all = {ControllerKind::kBaseline, ControllerKind::kMrac,
                                           ControllerKind::kL1};
  // lambda = 1 is the nominal value: the grid cell and the nominal row are the same run.
  const MapResult m = EvaluateMap(cfg, p, {ParseAxisSpec("plant.lambda=0.5,1")}, all);
  const MapCell nominal = MakeCell(cfg, p, {}, {});
  EXPECT_EQ(nominal.overrides, (std::vector<std::string>{"plant.pitch_break=false"}));
  EXPECT_EQ(nominal.command, "steps:1=1");
  EXPECT_EQ(NominalCoordinates(cfg, p, m.axes), (std::vector<double>{1.0}));
  for (size_t c = 0; c < all.size(); ++c) {
    CommandSpec cmd;
    const SimulationResult run =
        SimulateLikeCli(cfg.resolved, nominal.overrides, all[c], nominal.command, 31.0, &cmd);
    ASSERT_EQ(run.traj.size(), 31001u);
    ExpectSameMetrics(m.nominal[c], MetricsOf(run, cmd), Name(all[c]));
    EXPECT_EQ(m.nominal[c].level, HandlingQualityLevel(MetricsOf(run, cmd), cfg.levels));
    ExpectSameOutcome(m.outcomes[c][1], m.nominal[c], std::string(Name(all[c])) + " lambda=1");
    // The other cell, re-run alone from its recorded overrides.
    const MapCell cell = MakeCell(cfg, p, m.axes, m.Coordinates(0));
    EXPECT_EQ(cell.overrides,
              (std::vector<std::string>{"plant.pitch_break=false", "plant.lambda=0.5"}));
    const SimulationResult r0 =
        SimulateLikeCli(cfg.resolved, cell.overrides, all[c], cell.command, 31.0, &cmd);
    ExpectSameMetrics(m.outcomes[c][0], MetricsOf(r0, cmd), std::string(Name(all[c])) + " 0.5");
  }
  // The desired loop is the nominal baseline without pitch break.
  ExpectSameOutcome(m.desired, m.nominal[0], "desired");
  EXPECT_EQ(m.nominal[0].level, 1);
}

TEST(RobustMap, CellsWithAmplitudeAndPitchBreakReRunAlone) {
  const CaseConfig cfg = PaperCase({"mrac.gamma=[2e-6,1e-6,1e-6]"});
  const MapParams p = ReadMapParams(cfg);
  const std::vector<ControllerKind> ks = {ControllerKind::kBaseline, ControllerKind::kMrac};
  const MapResult m = EvaluateMap(
      cfg, p, {ParseAxisSpec("plant.pitch_break=0,1"), ParseAxisSpec("step.amplitude=0.5,2")}, ks);
  ASSERT_EQ(m.num_cells(), 4u);
  const MapCell c3 = MakeCell(cfg, p, m.axes, m.Coordinates(3));
  EXPECT_EQ(c3.overrides, (std::vector<std::string>{"plant.pitch_break=true"}));
  EXPECT_EQ(c3.command, "steps:1=2");
  for (size_t k = 0; k < 4; ++k) {
    const MapCell cell = MakeCell(cfg, p, m.axes, m.Coordinates(k));
    for (size_t c = 0; c < ks.size(); ++c) {
      CommandSpec cmd;
      const SimulationResult run =
          SimulateLikeCli(cfg.resolved, cell.overrides, ks[c], cell.command, 31.0, &cmd);
      ExpectSameMetrics(m.outcomes[c][k], MetricsOf(run, cmd),
                        std::string(Name(ks[c])) + " cell " + std::to_string(k));
    }
  }
  // The baseline is linear without the break: its metrics do not depend on the amplitude
  // (up to the round-off of the scaling).
  EXPECT_NEAR(m.outcomes[0][0].metrics.overshoot, m.outcomes[0][1].metrics.overshoot, 1e-9);
  EXPECT_EQ(m.outcomes[0][0].level, m.outcomes[0][1].level);
}

// ---------------------------------------------------------------------------------------------
// Whole maps

// Largest real part of the eigenvalues of the linear baseline loop (docs/model.md sections 1-3, no
// pitch break, tau = 0) on `p`, built here from the equations and independently of ClosedLoop:
// states [alpha, q, eI, input channel], u = ky' [nz, q, eI], eta = C_ch x_ch.
double BaselineSpectralAbscissa(const CaseConfig& cfg, const PlantParams& p) {
  const StateSpace ch = InputChannel::FromParams(cfg.input).ToStateSpace();
  EXPECT_EQ(ch.D.norm(), 0.0);  // strictly proper channel
  const int nc = ch.states(), n = 3 + nc;
  const ShortPeriodCoefficients& k = p.coef;
  const double vg = p.V / p.g, l = p.lambda;
  const Eigen::Vector3d& ky = cfg.baseline.ky;
  Eigen::RowVectorXd nz = Eigen::RowVectorXd::Zero(n);  // nz = nz x
  nz(0) = -vg * k.Za;
  nz.tail(nc) = -vg * k.Ze * l * ch.C.row(0);
  Eigen::RowVectorXd u = ky[0] * nz;
  u(1) += ky[1];
  u(2) += ky[2];
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  A(0, 0) = k.Za;
  A(0, 1) = 1.0 + k.Zq;
  A.block(0, 3, 1, nc) = k.Ze * l * ch.C.row(0);
  A(1, 0) = k.Ma;
  A(1, 1) = k.Mq;
  A.block(1, 3, 1, nc) = k.Me * l * ch.C.row(0);
  A.row(2) = -nz;
  A.bottomRows(nc) = ch.B * u;
  A.bottomRightCorner(nc, nc) += ch.A;
  return Eigen::EigenSolver<Eigen::MatrixXd>(A).eigenvalues().real().maxCoeff();
}

// The baseline without pitch break is linear: a cell may diverge only if that loop is
// unstable, and every unstable cell is worse than level 3.
size_t ExpectBaselineStatusMatchesStability(const CaseConfig& cfg, const MapParams& p,
                                            const MapResult& m) {
  const int b = m.Find(ControllerKind::kBaseline);
  EXPECT_GE(b, 0);
  size_t unstable = 0;
  for (size_t k = 0; k < m.num_cells(); ++k) {
    const MapCell cell = MakeCell(cfg, p, m.axes, m.Coordinates(k));
    const double s = BaselineSpectralAbscissa(cfg, cell.truth);
    const CellOutcome& o = m.outcomes[b][k];
    if (s < 0.0) {
      EXPECT_EQ(o.status, SimStatus::kOk) << "cell " << k << " abscissa " << s;
    } else {
      ++unstable;
      EXPECT_EQ(o.level, 4) << "cell " << k << " abscissa " << s;
    }
    if (o.status == SimStatus::kDiverged) {
      EXPECT_GT(s, 0.0) << "cell " << k;
      EXPECT_EQ(o.level, 4);
      EXPECT_TRUE(o.metrics.diverged);
      EXPECT_LT(o.t_end, p.horizon());
    }
  }
  return unstable;
}

void ExpectCountsSumToGrid(const MapResult& m) {
  for (size_t c = 0; c < m.controllers.size(); ++c) {
    const auto n = m.LevelCounts(c);
    EXPECT_EQ(n[0] + n[1] + n[2] + n[3], m.num_cells()) << Name(m.controllers[c]);
    size_t by_hand = 0;
    for (const auto& o : m.outcomes[c]) by_hand += o.level == 1;
    EXPECT_EQ(n[0], by_hand);
  }
}

TEST(RobustMap, OneDimensionalLambdaMap) {
  const CaseConfig cfg = PaperCase();
  const MapParams p = ReadMapParams(cfg);
  const int points = FullProfile() ? 29 : 8;
  const MapAxis axis = RangeAxis("plant.lambda", 0.2, 3.0, points, "test");
  const MapResult m = EvaluateMap(cfg, p, {axis}, p.controllers, Threads(2));
  ASSERT_EQ(m.num_cells(), static_cast<size_t>(points));
  ExpectCountsSumToGrid(m);
  // lambda = 1 is a grid point (0.2 + k 2.8/(n-1)); there every controller is its nominal.
  const auto it = std::find(axis.values.begin(), axis.values.end(), 1.0);
  ASSERT_NE(it, axis.values.end());
  const size_t k1 = it - axis.values.begin();
  for (size_t c = 0; c < m.controllers.size(); ++c)
    ExpectSameOutcome(m.outcomes[c][k1], m.nominal[c], Name(m.controllers[c]));
  EXPECT_EQ(m.outcomes[0][k1].level, 1);
  // lambda in [0.2, 3] stays inside the baseline's 21 dB gain margin: nothing diverges.
  EXPECT_EQ(ExpectBaselineStatusMatchesStability(cfg, p, m), 0u);
  EXPECT_EQ(m.Diverged(0), 0u);
}

TEST(RobustMap, TwoDimensionalMapIsIndependentOfThreads) {
  const CaseConfig cfg = PaperCase();
  const MapParams p = ReadMapParams(cfg);
  const int n = FullProfile() ? 21 : 5;
  const std::vector<MapAxis> axes = {RangeAxis("plant.Ma", -1.0, 0.5, n, "test"),
                                     RangeAxis("plant.Mq", -1.5, 0.0, n, "test")};
  std::atomic<size_t> calls{0}, last{0};
  MapOptions serial = Threads(1);
  serial.progress = [&](size_t d, size_t t) {
    ++calls;
    if (d == t) last = d;
  };
  const MapResult m1 = EvaluateMap(cfg, p, axes, p.controllers, serial);
  const MapResult m2 = EvaluateMap(cfg, p, axes, p.controllers, Threads(2));
  // Every cell and the nominal cell per mapped controller (default: every registered one), and
  // the desired loop once.
  const size_t nc = p.controllers.size();
  const size_t runs = static_cast<size_t>(n * n) * nc + nc + 1;
  EXPECT_EQ(calls.load(), runs);
  EXPECT_EQ(last.load(), runs);
  ASSERT_EQ(m1.num_cells(), static_cast<size_t>(n * n));
  EXPECT_EQ(m1.shape(), (std::vector<size_t>{static_cast<size_t>(n), static_cast<size_t>(n)}));
  ExpectCountsSumToGrid(m1);
  for (size_t c = 0; c < 3; ++c) {
    for (size_t k = 0; k < m1.num_cells(); ++k)
      ExpectSameOutcome(m1.outcomes[c][k], m2.outcomes[c][k],
                        std::string(Name(m1.controllers[c])) + " cell " + std::to_string(k));
    ExpectSameOutcome(m1.nominal[c], m2.nominal[c], "nominal");
  }
  // Row-major, last axis fastest.
  EXPECT_EQ(m1.Coordinates(1), (std::vector<double>{-1.0, axes[1].values[1]}));
  EXPECT_EQ(m1.Coordinates(n), (std::vector<double>{axes[0].values[1], -1.5}));
  // The corner Ma = 0.5, Mq = 0 (statically unstable, no damping) defeats the baseline: the
  // run diverges, and that is a linear instability.
  EXPECT_EQ(m1.outcomes[0][m1.num_cells() - 1].status, SimStatus::kDiverged);
  EXPECT_GE(ExpectBaselineStatusMatchesStability(cfg, p, m1), 1u);
}

TEST(RobustMap, MracWithoutAdaptationMapsExactlyAsTheBaseline) {
  // Gamma = 0 and gamma_lambda = 0 keep theta = 0 and lambda_hat = 1, so u_cmd = u_BL: on
  // every truth plant the MRAC loop must reproduce the baseline's run, diverged cells included.
  const CaseConfig cfg = PaperCase({"mrac.gamma=[0,0,0]", "mrac.gamma_lambda=0"});
  const MapParams p = ReadMapParams(cfg);
  const MapResult m =
      EvaluateMap(cfg, p, {ParseAxisSpec("plant.Ma=-1:0.5:4"), ParseAxisSpec("plant.Mq=-1.5:0:3")},
                  {ControllerKind::kBaseline, ControllerKind::kMrac});
  for (size_t k = 0; k < m.num_cells(); ++k)
    ExpectSameOutcome(m.outcomes[1][k], m.outcomes[0][k], "cell " + std::to_string(k));
  EXPECT_GE(m.Diverged(0), 1u);  // the corner (0.5, 0)
  EXPECT_TRUE(m.WorseThanBaseline().empty());
}

// ---------------------------------------------------------------------------------------------
// The subcommand

int RunAdaptune(const std::string& args, const std::string& log) {
  return testing::RunShell(args + " >" + log + " 2>&1");
}

std::vector<std::vector<std::string>> ReadCsv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(cell);
    rows.push_back(row);
  }
  return rows;
}

class MapCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("adaptune_map_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(MapCli, WritesMapAndReRunsACellWithSimulate) {
  const std::string out = P("map");
  ASSERT_EQ(RunAdaptune(
                "map --config " + kPaper +
                    " --controllers baseline,l1 --axis plant.lambda=0.5,1 --threads 2 --out " + out,
                P("map.log")),
            0)
      << ReadText(P("map.log"));
  const std::string log = ReadText(P("map.log"));
  EXPECT_NE(log.find("map: 7/7 runs (100.0 %)"), std::string::npos) << log;  // progress
  EXPECT_NE(log.find("fraction of cells at level"), std::string::npos) << log;
  EXPECT_NE(log.find("adaptive worse than baseline:"), std::string::npos) << log;
  for (const char* f : {"map.json", "map.csv", "config.json", "metrics.png", "metrics.svg"})
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  EXPECT_GT(fs::file_size(fs::path(out) / "metrics.png"), 10000u);

  const auto rows = ReadCsv(out + "/map.csv");
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0],
            (std::vector<std::string>{"controller", "plant.lambda", "overshoot_pct", "rise80_s",
                                      "settle5_s", "settle1_s", "level", "status"}));
  EXPECT_EQ(rows[1][0], "baseline");
  EXPECT_EQ(rows[1][1], "0.5");
  EXPECT_EQ(rows[3][0], "l1");

  const Json j = Json::parse(ReadText(out + "/map.json"));
  EXPECT_EQ(j["shape"], Json({2}));
  EXPECT_EQ(j["provenance"]["config"], ReadJsonFile(out + "/config.json"));
  EXPECT_TRUE(j["provenance"].contains("git_commit"));
  const Json& l1 = j["controllers"]["l1"];
  EXPECT_EQ(l1["level_counts"][0].get<int>() + l1["level_counts"][1].get<int>() +
                l1["level_counts"][2].get<int>() + l1["level_counts"][3].get<int>(),
            2);
  EXPECT_EQ(l1["level"][0].get<int>(), std::stoi(rows[3][6]));

  // Re-run the l1 cell lambda = 0.5 with the real `simulate` from what map.json records.
  const Json& cell = j["cells"][0];
  std::string args = "simulate --config " + out + "/config.json --controller l1 --command " +
                     cell["command"].get<std::string>() + " --horizon " +
                     FormatNumber(j["scenario"]["horizon_s"].get<double>());
  for (const auto& s : cell["set"]) args += " --set " + s.get<std::string>();
  ASSERT_EQ(RunAdaptune(args + " --out " + P("sim"), P("sim.log")), 0) << ReadText(P("sim.log"));
  const auto ts = ReadCsv(P("sim") + "/timeseries.csv");
  ASSERT_EQ(ts.size(), 31002u);
  std::vector<double> t, nz;
  for (size_t i = 1; i < ts.size(); ++i) {
    t.push_back(std::stod(ts[i][0]));
    nz.push_back(std::stod(ts[i][2]));
  }
  const StepMetrics sm = ComputeStepMetrics(t, nz, 1.0, 1.0);
  // timeseries.csv keeps 10 significant digits, so agreement to that precision.
  EXPECT_NEAR(100.0 * sm.overshoot, std::stod(rows[3][2]), 1e-6);  // map.csv: percent
  EXPECT_NEAR(sm.rise80_s, std::stod(rows[3][3]), 1e-9);
  EXPECT_NEAR(sm.settle5_s, std::stod(rows[3][4]), 1e-9);
  EXPECT_NEAR(sm.settle1_s, std::stod(rows[3][5]), 1e-9);
  EXPECT_EQ(HandlingQualityLevel(sm, PaperCase().levels), std::stoi(rows[3][6]));
}

TEST_F(MapCli, HeatMapsForATwoDimensionalGrid) {
  const std::string out = P("map2");
  ASSERT_EQ(
      RunAdaptune("map --config " + kPaper +
                      " --axis plant.Ma=-1:0.5:3 --axis plant.Mq=-1.5:0:3 --quiet --out " + out,
                  P("log")),
      0)
      << ReadText(P("log"));
  for (const char* f : {"levels_baseline.png", "levels_mrac.svg", "levels_l1.png", "map.csv"})
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  EXPECT_EQ(ReadCsv(out + "/map.csv").size(), 1u + AllControllers().size() * 9);
  EXPECT_EQ(ReadText(P("log")).find("runs ("), std::string::npos);  // --quiet
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_NE(e.path().extension(), ".tmp") << "temporary file left: " << e.path();
}

TEST_F(MapCli, BadAxesExitTwoAndWriteNothing) {
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"--axis plant.Foo=0:1:3", "--axis: unknown parameter \"plant.Foo\""},
      {"--axis plant.Ma=-1:0.5:1", "--axis plant.Ma: points = 1 violates points >= 2"},
      {"--axis plant.Ma=0.5:-1:21", "--axis plant.Ma: min = 0.5 violates min < max = -1"},
      {"--axis plant.lambda=-1,1", "--axis plant.lambda = -1 is not admissible"},
      {"--grid nope", "--grid: \"nope\" is not a grid of map.grids (lambda, malpha_mq)"},
      {"--grid lambda --axis plant.Ma=0,1", "--grid: cannot be combined with --axis"},
      {"--controllers baseline,foo --grid lambda", "--controllers = \"foo\" violates"},
      {"--set map.grids.lambda[0].points=1 --grid lambda",
       "map.grids.lambda[0]: points = 1 violates points >= 2"},
  };
  for (const Case& c : cases) {
    const std::string out = P("never");
    EXPECT_EQ(RunAdaptune("map --config " + kPaper + " " + c.args + " --out " + out, P("log")), 2)
        << c.args;
    const std::string log = ReadText(P("log"));
    EXPECT_NE(log.find(c.message), std::string::npos) << c.args << "\n" << log;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
}

}  // namespace
}  // namespace adaptune
