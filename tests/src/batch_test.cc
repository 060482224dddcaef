// The batched lockstep kernel (SimulateBatch, src/lanes.h) and the single-run kernel of each
// instruction set: every lane's SimulationResult, and every single run's, equals the single run
// of x86-64's kernel bit for bit, for every registered controller and kernel form, with lanes of
// different gains, plant coefficients, delays (tau = 0 and > 0) and horizons, including lanes
// that diverge mid-run next to lanes that do not.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "adaptune/src/closed_loop.h"
#include "adaptune/src/controllers/l1_pwc.h"
#include "adaptune/src/controllers/mrac_nohedge.h"
#include "adaptune/src/simulator.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;

bool SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}
bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void ExpectSameResult(const SimulationResult& want, const SimulationResult& got) {
  EXPECT_EQ(want.status, got.status);
  EXPECT_EQ(want.message, got.message);
  EXPECT_TRUE(SameBits(want.dt, got.dt));
  EXPECT_TRUE(SameBits(want.t_end, got.t_end)) << want.t_end << " vs " << got.t_end;
  EXPECT_EQ(want.steps, got.steps);
  const Trajectory& a = want.traj;
  const Trajectory& b = got.traj;
  const std::vector<
      std::pair<const char*, std::pair<const std::vector<double>*, const std::vector<double>*>>>
      columns = {{"t", {&a.t, &b.t}},
                 {"r", {&a.r, &b.r}},
                 {"nz", {&a.nz, &b.nz}},
                 {"q", {&a.q, &b.q}},
                 {"alpha", {&a.alpha, &b.alpha}},
                 {"eta", {&a.eta, &b.eta}},
                 {"eta_rate", {&a.eta_rate, &b.eta_rate}},
                 {"eta_hat", {&a.eta_hat, &b.eta_hat}},
                 {"u_cmd", {&a.u_cmd, &b.u_cmd}},
                 {"u_c", {&a.u_c, &b.u_c}},
                 {"nz_m", {&a.nz_m, &b.nz_m}},
                 {"q_m", {&a.q_m, &b.q_m}},
                 {"lambda_hat", {&a.lambda_hat, &b.lambda_hat}},
                 {"theta_nz", {&a.theta_nz, &b.theta_nz}},
                 {"theta_q", {&a.theta_q, &b.theta_q}},
                 {"theta_eI", {&a.theta_eI, &b.theta_eI}}};
  for (const auto& [name, ab] : columns) {
    EXPECT_TRUE(SameBits(*ab.first, *ab.second)) << "column " << name << " (" << ab.first->size()
                                                 << " vs " << ab.second->size() << " samples)";
  }
  const LoopSignals& s = want.final_signals;
  const LoopSignals& u = got.final_signals;
  const double fs[] = {s.nz,         s.q,        s.alpha,    s.eI,      s.eta,  s.eta_rate,
                       s.eta_hat,    s.u_bl,     s.u_c,      s.u_cmd,   s.nz_m, s.q_m,
                       s.lambda_hat, s.theta[0], s.theta[1], s.theta[2]};
  const double fu[] = {u.nz,         u.q,        u.alpha,    u.eI,      u.eta,  u.eta_rate,
                       u.eta_hat,    u.u_bl,     u.u_c,      u.u_cmd,   u.nz_m, u.q_m,
                       u.lambda_hat, u.theta[0], u.theta[1], u.theta[2]};
  EXPECT_EQ(std::memcmp(fs, fu, sizeof fs), 0) << "final_signals";
}

/// The instruction sets of the batched kernel this CPU runs (each is compared with the single
/// runs; a CPU without AVX2 or AVX-512 tests fewer).
std::vector<LanesIsa> AvailableIsas() {
  std::vector<LanesIsa> v = {LanesIsa::kGeneric};
  if (BestLanesIsa() != LanesIsa::kGeneric) v.push_back(LanesIsa::kAvx2);
  if (BestLanesIsa() == LanesIsa::kAvx512) v.push_back(LanesIsa::kAvx512);
  return v;
}
const char* IsaName(LanesIsa isa) {
  return isa == LanesIsa::kGeneric ? "generic" : isa == LanesIsa::kAvx2 ? "avx2" : "avx512";
}
/// The instruction sets of the single-run kernel this CPU runs (ResolveKernelIsa).
std::vector<LanesIsa> AvailableKernelIsas() {
  std::vector<LanesIsa> v = {LanesIsa::kGeneric};
  if (BestKernelIsa() == LanesIsa::kAvx512) v.push_back(LanesIsa::kAvx512);
  return v;
}
/// Options whose single-run kernel is x86-64's, the reference every other one is compared with.
SimOptions Generic(SimOptions opt) {
  opt.kernel_isa = LanesIsa::kGeneric;
  return opt;
}
/// Each single-run kernel of this CPU against `want`, x86-64's.
void CheckKernelIsas(const ClosedLoop& loop, const std::vector<double>& r, const SimOptions& opt,
                     const SimulationResult& want) {
  for (const LanesIsa isa : AvailableKernelIsas()) {
    SCOPED_TRACE(std::string("single-run kernel ") + IsaName(isa));
    SimOptions o = opt;
    o.kernel_isa = isa;
    ExpectSameResult(want, Simulate(loop, r, o));
  }
}

/// One lane: its case (gains), its true plant and delay, and its horizon.
struct LaneSpec {
  CaseConfig cfg;
  PlantParams truth;
  double tau;
  double horizon;
};

/// Ten lanes of `kind` that differ in their gains (a scale of the controller's genes), plant
/// coefficients, delay and horizon; lane 3 has a violently unstable plant (Ma = +2000 1/s^2,
/// its state overflows within 25 s), which diverges mid-run whatever the controller, lane 5 a
/// long pure delay and lane 7 one shorter than a step (0.4 dt: the delayed record's read at the
/// end of a step holds its newest sample), which keeps its kernel of 2, 4 or 8 lanes on
/// DelayLanes' general read. Ten, so that the last kernel of 4 lanes is part full (lanes 8 and
/// 9, one without and one with a delay of exactly 2 steps: the shortest that takes DelayLanes'
/// short read and reuses the end-of-step read; so do lanes 0-3 at width 4); CheckLanes runs a
/// part-full kernel of 8 lanes from six of them.
std::vector<LaneSpec> Lanes(ControllerKind kind, bool delays) {
  const CaseConfig base = PaperCase();
  const double scale[] = {1.0, 0.3, 3.0, 1.0, 2.0, 1.5, 0.5, 1.2, 0.8, 1.1};
  const double ma[] = {-0.484, -0.3, -0.8, 2000.0, -0.484, -0.6, -0.2, -0.484, -0.4, -0.5};
  const double lambda[] = {1.0, 0.6, 1.2, 1.0, 0.8, 1.0, 1.4, 0.9, 1.1, 0.7};
  const double tau[] = {0.0, 0.02, 0.05, 0.0, 0.0, 0.4, 0.01, 0.0004, 0.0, 0.002};
  const double horizon[] = {25.0, 25.0, 12.0, 25.0, 25.0, 25.0, 7.5, 20.0, 15.0, 25.0};
  std::vector<LaneSpec> lanes;
  for (int j = 0; j < 10; ++j) {
    CaseConfig cfg = base;
    if (!kind.desired()) {
      std::any& params = cfg.controllers.at(kind.id());
      for (const GeneDefault& g : Info(kind).genes) {
        double* gain = Info(kind).gain(&params, g.path);
        EXPECT_NE(gain, nullptr) << g.path;
        if (gain != nullptr) *gain *= scale[j];
      }
    }
    PlantParams truth = kind.desired() ? DesiredPlant(cfg) : cfg.plant;
    truth.coef.Ma = ma[j];
    truth.lambda = lambda[j];
    if (j == 2) truth.eta_bias = 0.002;
    lanes.push_back({cfg, truth, delays ? tau[j] : 0.0, horizon[j]});
  }
  return lanes;
}

/// Runs the lanes one by one (x86-64's single-run kernel, and each other one of this CPU) and in
/// batches of every width, and compares.
void CheckLanes(const std::vector<LaneSpec>& specs, ControllerKind kind, const SimOptions& opt,
                bool expect_divergence) {
  std::vector<ClosedLoop> loops;
  std::vector<std::vector<double>> commands;
  for (const LaneSpec& l : specs) {
    loops.emplace_back(l.cfg, kind, l.truth, l.tau);
    commands.push_back(l.cfg.command.Sample(l.cfg.sim.dt, StepsFor(l.horizon, l.cfg.sim.dt)));
  }
  std::vector<const ClosedLoop*> ptrs;
  std::vector<const std::vector<double>*> rs;
  std::vector<SimulationResult> single;
  int diverged_mid_run = 0, ok = 0;
  for (size_t j = 0; j < loops.size(); ++j) {
    ptrs.push_back(&loops[j]);
    rs.push_back(&commands[j]);
    single.push_back(Simulate(loops[j], commands[j], Generic(opt)));
    const SimulationResult& s = single.back();
    CheckKernelIsas(loops[j], commands[j], opt, s);
    if (!s.ok() && s.steps > 0 && s.steps + 1 < static_cast<int>(commands[j].size()))
      ++diverged_mid_run;
    if (s.ok()) ++ok;
  }
  // The test means something only if lanes of both kinds ran side by side.
  EXPECT_GE(ok, 1);
  if (expect_divergence) {
    EXPECT_GE(diverged_mid_run, 1);
  }
  // The lanes `pick` in batches of `width` on `isa`, each against its single run.
  auto check = [&](LanesIsa isa, int width, const std::vector<size_t>& pick) {
    SCOPED_TRACE(std::string(IsaName(isa)) + ", width " + std::to_string(width) + ", " +
                 std::to_string(pick.size()) + " lanes");
    SimOptions lanes_opt = opt;
    lanes_opt.lanes_isa = isa;
    std::vector<const ClosedLoop*> part;
    std::vector<const std::vector<double>*> part_r;
    for (const size_t j : pick) {
      part.push_back(ptrs[j]);
      part_r.push_back(rs[j]);
    }
    const std::vector<SimulationResult> batch = SimulateBatch(part, part_r, lanes_opt, width);
    ASSERT_EQ(batch.size(), part.size());
    for (size_t k = 0; k < part.size(); ++k) {
      SCOPED_TRACE("lane " + std::to_string(pick[k]) + ": " + single[pick[k]].Brief());
      ExpectSameResult(single[pick[k]], batch[k]);
    }
  };
  std::vector<size_t> all(loops.size());
  for (size_t j = 0; j < all.size(); ++j) all[j] = j;
  for (const LanesIsa isa : AvailableIsas()) {
    for (const int width : {1, 2, 4, 8}) check(isa, width, all);
    // An 8-lane kernel part full. At width 8 a chunk of at most 4 runs takes the 4-lane kernel,
    // so the ten lanes' tail of 2 no longer reaches it where all ten batch together (tau = 0,
    // or untied; with delays and tied, the untied six of them do). So six lanes run here, in
    // one kernel where they batch together, among them the unstable lane 3 and lanes 8 and 9
    // (DelayLanes' short read: no delay below 2 steps).
    check(isa, 8, {0, 1, 2, 3, 8, 9});
  }
}

/// The paper case with a second-order structural filter in the channel: order 7.
CaseConfig Order7Case() {
  return PaperCase(
      {"input.structural_filter.num=[1, 0.5]", "input.structural_filter.den=[0.01, 1.2, 1]"});
}

std::vector<ControllerKind> KindsAndDesired() {
  std::vector<ControllerKind> k = AllControllers();
  k.push_back(ControllerKind::kDesired);
  return k;
}

TEST(Batch, EveryLaneEqualsItsSingleRunBitForBit) {
  for (const ControllerKind kind : KindsAndDesired()) {
    for (const bool delays : {false, true}) {
      for (const bool tie : {true, false}) {
        SCOPED_TRACE(std::string(Name(kind)) + (delays ? ", with delays" : ", tau = 0") +
                     (tie ? "" : ", untied"));
        const std::vector<LaneSpec> specs = Lanes(kind, delays);
        SimOptions opt = OptionsFor(specs[0].cfg, Record::kAll);
        opt.tie_model_channel = tie;
        CheckLanes(specs, kind, opt, true);
      }
    }
  }
}

TEST(Batch, CostRecordAndNonFiniteDivergence) {
  // Record::kCost, and a lane that ends on a non-finite state (no |nz| limit: the unstable
  // lane's state overflows).
  for (const ControllerKind kind : AllControllers()) {
    SCOPED_TRACE(Name(kind));
    std::vector<LaneSpec> specs = Lanes(kind, true);
    SimOptions opt = OptionsFor(specs[0].cfg, Record::kCost);
    opt.divergence_nz = INFINITY;
    CheckLanes(specs, kind, opt, true);
    const ClosedLoop unstable(specs[3].cfg, kind, specs[3].truth, specs[3].tau);
    const SimulationResult run = Simulate(
        unstable, specs[3].cfg.command.Sample(specs[3].cfg.sim.dt, StepsFor(25.0, 1e-3)), opt);
    EXPECT_NE(run.message.find("non-finite"), std::string::npos) << run.Brief();
  }
}

TEST(Batch, KernelFormsAndDivergingGains) {
  // The forms a loop picks from its parameters (MRAC's scaled hedge, L1's literal predictor),
  // and lanes that diverge through their adaptive gains (Gamma = 1, wide projection).
  for (const ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1}) {
    for (const bool other_form : {false, true}) {
      SCOPED_TRACE(std::string(Name(kind)) + (other_form ? ", the other form" : ""));
      std::vector<LaneSpec> specs = Lanes(kind, true);
      for (int j = 0; j < static_cast<int>(specs.size()); ++j) {
        CaseConfig& cfg = specs[j].cfg;
        if (other_form) {
          ParamsOf<controllers::Mrac>(&cfg).hedge = 0.5;
          testing::L1Of(cfg).form = PredictorForm::kPredictor;
        }
        if (j == 1 || j == 4) {
          testing::MracOf(cfg).gamma = Eigen::Vector3d(1.0, 1.0, 1.0);
          testing::L1Of(cfg).adapt.gamma = Eigen::Vector3d(1.0, 1.0, 1.0);
          cfg.projection.theta_max = Eigen::Vector3d(1e3, 1e3, 1e3);
        }
      }
      CheckLanes(specs, kind, OptionsFor(specs[0].cfg, Record::kAll), true);
    }
  }
}

TEST(Batch, PiecewiseConstantLanesSampleAtTheirOwnPeriods) {
  // l1_pwc lanes with M = 1, 3, 10, 7 steps per sample side by side.
  const ControllerKind kind = ParseController("l1_pwc");
  std::vector<LaneSpec> specs = Lanes(kind, false);
  const double Ts[] = {0.001, 0.0025, 0.01, 0.007, 0.02, 0.004, 0.05, 0.003, 0.006, 0.015};
  for (int j = 0; j < static_cast<int>(specs.size()); ++j)
    ParamsOf<controllers::L1Pwc>(&specs[j].cfg).Ts = Ts[j];
  CheckLanes(specs, kind, OptionsFor(specs[0].cfg, Record::kAll), true);
}

TEST(Batch, MixedKindsAndOrdersGroupAndKeepTheirPlaces) {
  // Loops of different controllers, channel orders and delays in one call: each result at its
  // loop's place, equal to its single run.
  const CaseConfig cfg = PaperCase();
  const CaseConfig order7 = Order7Case();
  ASSERT_EQ(ClosedLoop(order7, ControllerKind::kMrac).channel().order(), 7);
  std::vector<ClosedLoop> loops;
  for (const ControllerKind kind : AllControllers()) {
    loops.emplace_back(cfg, kind);
    loops.emplace_back(order7, kind, order7.plant, 0.03);
    loops.emplace_back(cfg, kind, cfg.plant, 0.03);
  }
  const std::vector<double> r = cfg.command.Sample(cfg.sim.dt, StepsFor(10.0, cfg.sim.dt));
  std::vector<const ClosedLoop*> ptrs;
  for (const ClosedLoop& l : loops) ptrs.push_back(&l);
  const SimOptions opt = OptionsFor(cfg, Record::kAll);
  const std::vector<SimulationResult> batch = SimulateBatch(ptrs, r, opt, 4);
  ASSERT_EQ(batch.size(), loops.size());
  for (size_t i = 0; i < loops.size(); ++i) {
    SCOPED_TRACE("loop " + std::to_string(i));
    ExpectSameResult(Simulate(loops[i], r, Generic(opt)), batch[i]);
  }
}

TEST(Batch, SingleRunKernelsOfEveryOrderKeepTheBits) {
  // The AVX-512 single-run kernel against x86-64's for channel orders 5, 7 and 8 (8: the general
  // kernel, of no fixed order), every controller and the desired loop, tied and untied without
  // a pure delay, and with one. 10 s runs: every loop stays finite (MRAC without hedging, with
  // its default gains, diverges after 12 s of the tuning command), so whole runs are compared.
  if (BestKernelIsa() != LanesIsa::kAvx512) GTEST_SKIP() << "this CPU has no " << kAvx512Features;
  const CaseConfig order7 = Order7Case();
  const CaseConfig order8 = PaperCase({"input.structural_filter.num=[1, 0.5]",
                                       "input.structural_filter.den=[0.0001, 0.022, 1.21, 1]"});
  ASSERT_EQ(ClosedLoop(order7, ControllerKind::kMrac).channel().order(), 7);
  ASSERT_EQ(ClosedLoop(order8, ControllerKind::kMrac).channel().order(), 8);
  for (const CaseConfig& cfg : {PaperCase(), order7, order8}) {
    const std::vector<double> r = cfg.command.Sample(cfg.sim.dt, StepsFor(10.0, cfg.sim.dt));
    for (const ControllerKind kind : KindsAndDesired()) {
      const PlantParams truth = kind.desired() ? DesiredPlant(cfg) : cfg.plant;
      for (const double tau : {0.0, 0.03}) {
        // With a pure delay the kernel is the untied one either way.
        for (const bool tie :
             tau > 0.0 ? std::vector<bool>{true} : std::vector<bool>{true, false}) {
          const ClosedLoop loop(cfg, kind, truth, tau);
          SCOPED_TRACE(std::string(Name(kind)) + ", order " +
                       std::to_string(loop.channel().order()) + ", tau " + std::to_string(tau) +
                       (tie ? "" : ", untied"));
          SimOptions opt = OptionsFor(cfg, Record::kAll);
          opt.tie_model_channel = tie;
          const SimulationResult want = Simulate(loop, r, Generic(opt));
          EXPECT_TRUE(want.ok()) << want.Brief();
          CheckKernelIsas(loop, r, opt, want);
        }
      }
    }
  }
}

TEST(Batch, SingleRunKernelRefusesAnInstructionSetItHasNot) {
  const CaseConfig cfg = PaperCase();
  const ClosedLoop loop(cfg, ControllerKind::kMrac);
  const std::vector<double> r(11, 1.0);
  SimOptions opt = OptionsFor(cfg, Record::kNz);
  opt.kernel_isa = LanesIsa::kAvx2;
  EXPECT_THROW(Simulate(loop, r, opt), std::invalid_argument);
  opt.kernel_isa = LanesIsa::kAvx512;
  if (BestKernelIsa() == LanesIsa::kAvx512) {
    EXPECT_TRUE(Simulate(loop, r, opt).ok());
  } else {
    EXPECT_THROW(Simulate(loop, r, opt), std::invalid_argument);
  }
}

TEST(Batch, RefusesABadWidthOrMismatchedCommands) {
  const CaseConfig cfg = PaperCase();
  const ClosedLoop loop(cfg, ControllerKind::kMrac);
  const std::vector<double> r(11, 1.0);
  const SimOptions opt = OptionsFor(cfg, Record::kNz);
  EXPECT_THROW(SimulateBatch({&loop}, r, opt, 3), std::invalid_argument);
  EXPECT_THROW(SimulateBatch({&loop, &loop}, std::vector<const std::vector<double>*>{&r}, opt),
               std::invalid_argument);
  EXPECT_TRUE(SimulateBatch({}, r, opt).empty());
}

}  // namespace
}  // namespace adaptune
