#include "adaptune/src/simulator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <typeinfo>

namespace adaptune {

double MaxAbs(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return INFINITY;
  double m = 0.0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

const char* Name(SimStatus s) { return s == SimStatus::kOk ? "ok" : "diverged"; }

std::string SimulationResult::Brief() const {
  std::ostringstream os;
  os << Name(status) << ": " << steps << " steps of " << dt << " s, t_end = " << t_end << " s";
  if (!message.empty()) os << " (" << message << ")";
  return os.str();
}

int StepsFor(double horizon, double dt) {
  const double n = std::round(horizon / dt);
  // The last line of defence (inputs are checked against sim.max_steps where they are read):
  // never a cast of a value an int cannot hold.
  if (!(n >= 0 && n <= std::numeric_limits<int>::max()))
    throw ConfigError("sim.dt", "a run of " + FormatNumber(horizon) + " s at sim.dt = " +
                                    FormatNumber(dt) + " s has no representable step count");
  return static_cast<int>(n);
}

SimulationResult Simulate(const ClosedLoop& loop, const std::vector<double>& r,
                          const SimOptions& opt) {
  return loop.impl().Run(r, opt);
}

void LoopBase::RunLanes(const LoopBase* const* loops, const std::vector<double>* const* r, int n,
                        int, const SimOptions& opt, SimulationResult* out) const {
  for (int i = 0; i < n; ++i) out[i] = loops[i]->Run(*r[i], opt);
}

bool LoopBase::Tied(const SimOptions& opt) const {
  return !(core().tau > 0.0) && opt.tie_model_channel;
}

bool LoopBase::BatchesWith(const LoopBase& other, const SimOptions& opt) const {
  return typeid(*this) == typeid(other) && core().channel.order() == other.core().channel.order() &&
         Tied(opt) == other.Tied(opt);
}

std::vector<SimulationResult> SimulateBatch(const std::vector<const ClosedLoop*>& loops,
                                            const std::vector<const std::vector<double>*>& r,
                                            const SimOptions& opt, int width) {
  if (r.size() != loops.size())
    throw std::invalid_argument("SimulateBatch: " + std::to_string(loops.size()) + " loops and " +
                                std::to_string(r.size()) + " commands");
  // Both instruction sets checked here, not only where a loop happens to need one.
  ResolveLanesIsa(opt.lanes_isa);
  ResolveKernelIsa(opt.kernel_isa);
  if (width == 0) width = BestBatchWidth();
  if (width != 1 && width != 2 && width != 4 && width != 8)
    throw std::invalid_argument("SimulateBatch: width " + std::to_string(width) +
                                " is not 0, 1, 2, 4 or 8");
  const int n = static_cast<int>(loops.size());
  std::vector<SimulationResult> out(n);
  // Groups of loops that share a kernel, in the order of their first loop; each group runs in
  // lanes, and its results go back to the loops' places.
  std::vector<bool> done(n, false);
  std::vector<const LoopBase*> group;
  std::vector<const std::vector<double>*> group_r;
  std::vector<int> index;
  std::vector<SimulationResult> group_out;
  for (int i = 0; i < n; ++i) {
    if (done[i]) continue;
    const LoopBase& first = loops[i]->impl();
    group.clear();
    group_r.clear();
    index.clear();
    for (int k = i; k < n; ++k) {
      if (done[k] || !first.BatchesWith(loops[k]->impl(), opt)) continue;
      done[k] = true;
      group.push_back(&loops[k]->impl());
      group_r.push_back(r[k]);
      index.push_back(k);
    }
    group_out.assign(group.size(), SimulationResult{});
    first.RunLanes(group.data(), group_r.data(), static_cast<int>(group.size()), width, opt,
                   group_out.data());
    for (size_t g = 0; g < group.size(); ++g) out[index[g]] = std::move(group_out[g]);
  }
  return out;
}

std::vector<SimulationResult> SimulateBatch(const std::vector<const ClosedLoop*>& loops,
                                            const std::vector<double>& r, const SimOptions& opt,
                                            int width) {
  return SimulateBatch(loops, std::vector<const std::vector<double>*>(loops.size(), &r), opt,
                       width);
}

SimulationResult Simulate(const ClosedLoop& loop, const CaseConfig& cfg, const CommandSpec& command,
                          double horizon, Record record) {
  cfg.sim.CheckHorizon(horizon, "horizon");
  const int steps = StepsFor(horizon, cfg.sim.dt);
  const SimOptions opt = OptionsFor(cfg, record);
  return Simulate(loop, command.Sample(cfg.sim.dt, steps), opt);
}

}  // namespace adaptune
