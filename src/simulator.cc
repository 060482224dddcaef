#include "src/simulator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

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

SimulationResult Simulate(const ClosedLoop& loop, const CaseConfig& cfg, const CommandSpec& command,
                          double horizon, Record record) {
  cfg.sim.CheckHorizon(horizon, "horizon");
  const int steps = StepsFor(horizon, cfg.sim.dt);
  const SimOptions opt = OptionsFor(cfg, record);
  return Simulate(loop, command.Sample(cfg.sim.dt, steps), opt);
}

}  // namespace adaptune
