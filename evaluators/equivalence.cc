#include "adaptune/evaluators/equivalence.h"

#include <algorithm>
#include <cmath>

#include "adaptune/src/closed_loop.h"
#include "adaptune/src/controllers/l1.h"
#include "adaptune/src/controllers/mrac.h"
#include "adaptune/src/simulator.h"

namespace adaptune {
namespace {

SimulationResult Run(const CaseConfig& cfg, ControllerKind kind, double horizon) {
  return Simulate(ClosedLoop(cfg, kind), cfg, cfg.command, horizon, Record::kAll);
}

CaseConfig MracBehindFilter(CaseConfig cfg, double k) {
  ParamsOf<controllers::Mrac>(&cfg).adapt = ParamsOf<controllers::L1>(cfg).adapt;
  cfg.input.structural_filter = TransferFunction{{k}, {1.0, k}};
  return cfg;
}

Json Diffs(const Trajectory& a, const Trajectory& b) {
  return Json{{"nz", MaxAbsDiff(a.nz, b.nz)},
              {"q", MaxAbsDiff(a.q, b.q)},
              {"eta", MaxAbsDiff(a.eta, b.eta)},
              {"nz_m", MaxAbsDiff(a.nz_m, b.nz_m)},
              {"theta_nz", MaxAbsDiff(a.theta_nz, b.theta_nz)},
              {"theta_eI", MaxAbsDiff(a.theta_eI, b.theta_eI)},
              {"lambda_hat", MaxAbsDiff(a.lambda_hat, b.lambda_hat)},
              {"u_c", MaxAbsDiff(a.u_c, b.u_c)}};
}

// The adaptation gains every check uses (the config's `equivalence` section): clearly active.
void Activate(CaseConfig* cfg, double gamma_lambda) {
  AdaptiveParams& a = ParamsOf<controllers::L1>(cfg).adapt;
  a.gamma = cfg->equivalence.gamma;
  a.gamma_lambda = gamma_lambda;
}

std::string GammaText(const CaseConfig& cfg) {
  const Eigen::Vector3d& g = cfg.equivalence.gamma;
  return "Gamma = diag(" + FormatNumber(g[0]) + ", " + FormatNumber(g[1]) + ", " +
         FormatNumber(g[2]) + ")";
}

}  // namespace

Json EquivalenceChecks(const CaseConfig& base, double horizon) {
  Json checks = Json::array();

  {  // 8.1: predictor form vs hedged reference form.
    CaseConfig cfg = base;
    Activate(&cfg, cfg.equivalence.gamma_lambda_forms);
    ParamsOf<controllers::L1>(&cfg).form = PredictorForm::kHedged;
    const auto hedged = Run(cfg, ControllerKind::kL1, horizon);
    ParamsOf<controllers::L1>(&cfg).form = PredictorForm::kPredictor;
    const auto predictor = Run(cfg, ControllerKind::kL1, horizon);
    const Json d = Diffs(hedged.traj, predictor.traj);
    const double worst = std::max({d["nz"].get<double>(), d["nz_m"].get<double>()});
    const bool ok =
        hedged.ok() && predictor.ok() && worst < 1e-10 && MaxAbs(hedged.traj.theta_nz) > 1e-5;
    checks.push_back(
        {{"id", "8.1"},
         {"claim",
          "L1 predictor form (eq. 22) and hedged reference form (eq. 21) give the same "
          "trajectories to round-off"},
         {"setup", "L1, " + GammaText(cfg) + ", gamma_lambda = " +
                       FormatNumber(cfg.equivalence.gamma_lambda_forms) + ", tuning command"},
         {"max_abs_difference", d},
         {"activity", {{"max_abs_theta_nz", MaxAbs(hedged.traj.theta_nz)}}},
         {"criterion", "max |nz difference| and max |nz_m difference| < 1e-10 g"},
         {"holds", ok}});
  }
  {  // 8.2: known effectiveness, L1 == MRAC behind k/(s+k).
    CaseConfig cfg = base;
    Activate(&cfg, 0.0);
    const auto l1 = Run(cfg, ControllerKind::kL1, horizon);
    const auto mrac = Run(MracBehindFilter(cfg, ParamsOf<controllers::L1>(cfg).k),
                          ControllerKind::kMrac, horizon);
    const Json d = Diffs(l1.traj, mrac.traj);
    const bool ok =
        l1.ok() && mrac.ok() && d["nz"].get<double>() < 1e-9 && MaxAbs(l1.traj.theta_nz) > 1e-5;
    checks.push_back(
        {{"id", "8.2"},
         {"claim",
          "known control effectiveness (gamma_lambda = 0): L1 with gain k equals MRAC "
          "with hedging behind the fixed filter k/(s+k)"},
         {"setup", GammaText(cfg) +
                       ", gamma_lambda = 0, k = l1.k; MRAC's real and modelled channel "
                       "preceded by k/(s+k)"},
         {"max_abs_difference", d},
         {"activity",
          {{"max_abs_theta_nz", MaxAbs(l1.traj.theta_nz)},
           {"k", ParamsOf<controllers::L1>(cfg).k}}},
         {"criterion", "max |nz difference| < 1e-9 g"},
         {"holds", ok}});
  }
  {  // 8.3: unknown effectiveness, they differ; L1 bandwidth lambda_hat k.
    CaseConfig cfg = base;
    cfg.plant.lambda = cfg.equivalence.plant_lambda;
    Activate(&cfg, cfg.equivalence.gamma_lambda_unknown);
    const auto l1 = Run(cfg, ControllerKind::kL1, horizon);
    const auto mrac = Run(MracBehindFilter(cfg, ParamsOf<controllers::L1>(cfg).k),
                          ControllerKind::kMrac, horizon);
    const Json d = Diffs(l1.traj, mrac.traj);
    const auto& u = l1.traj.u_cmd;
    const double dt = cfg.sim.dt;
    const double scale = MaxAbs(u);
    int checked = 0;
    const double k = ParamsOf<controllers::L1>(cfg).k;
    double worst_rel = 0.0;
    for (size_t i = 1; i + 1 < u.size(); ++i) {
      const double gap = u[i] - l1.traj.u_c[i];
      if (std::abs(gap) < 0.05 * scale) continue;
      const double bandwidth = -(u[i + 1] - u[i - 1]) / (2.0 * dt) / gap;
      worst_rel = std::max(worst_rel, std::abs(bandwidth - l1.traj.lambda_hat[i] * k) / k);
      ++checked;
    }
    const auto [lo, hi] = std::minmax_element(l1.traj.lambda_hat.begin(), l1.traj.lambda_hat.end());
    const bool ok = l1.ok() && mrac.ok() && (*hi - *lo) > 0.05 && d["nz"].get<double>() > 1e-4 &&
                    checked > 50 && worst_rel < 2e-3;
    checks.push_back(
        {{"id", "8.3"},
         {"claim",
          "unknown control effectiveness: L1 and MRAC behind k/(s+k) differ, and the L1 "
          "filter bandwidth is lambda_hat k, moving with the estimate"},
         {"setup", "plant.lambda = " + FormatNumber(cfg.equivalence.plant_lambda) + ", " +
                       GammaText(cfg) +
                       ", gamma_lambda = " + FormatNumber(cfg.equivalence.gamma_lambda_unknown)},
         {"max_abs_difference", d},
         {"activity",
          {{"lambda_hat_min", *lo},
           {"lambda_hat_max", *hi},
           {"k", ParamsOf<controllers::L1>(cfg).k}}},
         {"bandwidth_check",
          {{"samples", checked},
           {"max_relative_error", worst_rel},
           {"method",
            "central difference of u_L1 against -lambda_hat k (u_L1 - u_c), samples "
            "where |u_L1 - u_c| >= 5 % of max |u_L1|; error relative to k"}}},
         {"criterion",
          "nz differs by > 1e-4 g, lambda_hat moves by > 0.05, bandwidth within "
          "0.2 % of k on > 50 samples"},
         {"holds", ok}});
  }

  return checks;
}

}  // namespace adaptune
