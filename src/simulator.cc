#include "src/simulator.h"

#include <array>
#include <cmath>
#include <sstream>

namespace adaptune {

const char* Name(SimStatus s) { return s == SimStatus::kOk ? "ok" : "diverged"; }

std::string SimulationResult::Brief() const {
  std::ostringstream os;
  os << Name(status) << ": " << steps << " steps of " << dt << " s, t_end = " << t_end << " s";
  if (!message.empty()) os << " (" << message << ")";
  return os.str();
}

int StepsFor(double horizon, double dt) { return static_cast<int>(std::lround(horizon / dt)); }

SimulationResult Simulate(const ClosedLoop& loop, const std::vector<double>& r,
                          const SimOptions& opt) {
  return loop.impl().Run(r, opt);
}

SimulationResult Simulate(const ClosedLoop& loop, const CaseConfig& cfg, const CommandSpec& command,
                          double horizon, Record record) {
  const int steps = StepsFor(horizon, cfg.sim.dt);
  const SimOptions opt = OptionsFor(cfg, record);
  return Simulate(loop, command.Sample(cfg.sim.dt, steps), opt);
}

}  // namespace adaptune
