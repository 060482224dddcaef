#include "adaptune/evaluators/tracking_cost.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace adaptune {

DesiredResponse ComputeDesired(const CaseConfig& cfg, const std::vector<double>& r) {
  const ClosedLoop loop = DesiredLoop(cfg);
  const SimOptions opt = OptionsFor(cfg, Record::kAll);
  const SimulationResult run = Simulate(loop, r, opt);
  DesiredResponse d;
  d.diverged = !run.ok();
  d.message = run.Brief();
  d.r = r;
  d.nz = run.traj.nz;
  d.q = run.traj.q;
  d.u = run.traj.u_cmd;
  d.alpha = run.traj.alpha;
  if (d.diverged)
    for (auto* v : {&d.nz, &d.q, &d.u, &d.alpha}) v->resize(r.size(), std::nan(""));
  const ShortPeriodPlant truth(cfg.plant);
  d.u_ideal.resize(d.u.size());
  for (size_t i = 0; i < d.u.size(); ++i) {
    d.u_ideal[i] = d.u[i] - truth.PitchBreak(d.alpha[i]) / cfg.design.Me;
    d.max_abs_u_ideal = std::max(d.max_abs_u_ideal, std::abs(d.u_ideal[i]));
  }
  return d;
}

DesiredResponse RequireDesired(const CaseConfig& cfg, const std::vector<double>& r) {
  DesiredResponse d = ComputeDesired(cfg, r);
  if (!d.diverged) return d;
  // The desired loop is linear: if the same command scaled to a peak of 1 g stays bounded, the
  // command is too large for sim.divergence_nz, and the baseline gains are not to blame.
  double peak_r = 0.0;
  for (double v : r) peak_r = std::max(peak_r, std::abs(v));
  if (std::isfinite(peak_r) && peak_r > 1.0) {
    std::vector<double> unit(r);
    for (double& v : unit) v /= peak_r;
    const DesiredResponse u = ComputeDesired(cfg, unit);
    if (!u.diverged) {
      double peak_nz = 0.0;
      for (double v : u.nz) peak_nz = std::max(peak_nz, std::abs(v));
      std::ostringstream os;
      os << "command: the desired loop's response to a command of peak " << FormatNumber(peak_r)
         << " g leaves sim.divergence_nz = " << FormatNumber(cfg.sim.divergence_nz)
         << " g (the same command scaled to 1 g peaks at " << FormatNumber(peak_nz)
         << " g): " << d.message;
      throw ConfigError("command", os.str());
    }
  }
  throw ConfigError("baseline.ky",
                    "baseline.ky: the desired loop (the baseline gains on the design plant) "
                    "diverges, so there is no response to track: " +
                        d.message);
}

CostTerms TrackingCost(const SimulationResult& run, const DesiredResponse& des,
                       const CostParams& w) {
  const size_t n = run.traj.nz.size();
  if (n > des.nz.size() || run.traj.u_cmd.size() != n)
    throw std::invalid_argument("run and desired response have different samples");
  CostTerms c;
  double emax = 0.0, e2 = 0.0, du2 = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double e = run.traj.nz[i] - des.nz[i];
    emax = std::max(emax, std::abs(e));
    e2 += e * e;
    const double du = run.traj.u_cmd[i] - des.u_ideal[i];
    du2 += du * du;
  }
  const double m = static_cast<double>(std::max<size_t>(n, 1));
  c.linf = w.w_inf * emax;
  c.rms = w.w_2 * std::sqrt(e2 / m);
  c.control = des.max_abs_u_ideal > 0.0 ? w.w_u * std::sqrt(du2 / m) / des.max_abs_u_ideal : 0.0;
  c.J = c.linf + c.rms + c.control;
  c.survived_s = run.t_end;
  if (!run.ok()) {
    c.diverged = true;
    const double T = (des.nz.size() - 1) * run.dt;
    c.J = w.diverged_penalty * (2.0 - std::clamp(run.t_end / T, 0.0, 1.0));
  }
  return c;
}

CostTerms TuningCost(const CaseConfig& cfg, ControllerKind kind, const DesiredResponse& des) {
  const ClosedLoop loop(cfg, kind);
  const SimOptions opt = OptionsFor(cfg, Record::kCost);
  return TrackingCost(Simulate(loop, des.r, opt), des, cfg.cost);
}

CostTerms TuningCost(const CaseConfig& cfg, ControllerKind kind) {
  const std::vector<double> r =
      cfg.command.Sample(cfg.sim.dt, StepsFor(cfg.sim.horizon, cfg.sim.dt));
  return TuningCost(cfg, kind, RequireDesired(cfg, r));
}

Json ToJson(const CostTerms& c) {
  return Json{{"J", c.J},
              {"terms", {{"linf", c.linf}, {"rms", c.rms}, {"control", c.control}}},
              {"diverged", c.diverged},
              {"survived_s", c.survived_s}};
}

Json SimulationSummary(const CaseConfig& cfg, ControllerKind kind, const CommandSpec& command,
                       double horizon, const SimulationResult& run, const DesiredResponse& des,
                       const CostTerms& cost) {
  const LoopSignals& f = run.final_signals;
  return Json{{"status", Name(run.status)},
              {"message", run.message},
              {"controller", Name(kind)},
              {"command", ToJson(command)},
              {"horizon_s", horizon},
              {"dt_s", cfg.sim.dt},
              {"steps", run.steps},
              {"t_end_s", run.t_end},
              {"final",
               {{"nz", f.nz},
                {"q", f.q},
                {"alpha", f.alpha},
                {"eta", f.eta},
                {"u_cmd", f.u_cmd},
                {"nz_m", f.nz_m},
                {"lambda_hat", f.lambda_hat},
                {"theta", {f.theta[0], f.theta[1], f.theta[2]}}}},
              {"desired", {{"status", des.diverged ? "diverged" : "ok"}, {"message", des.message}}},
              {"tracking_cost", des.diverged ? Json() : ToJson(cost)}};
}

}  // namespace adaptune
