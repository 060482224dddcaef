#include "evaluators/time_delay_margin.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/partitioner.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <optional>
#include <stdexcept>

#include "src/simulator.h"

namespace adaptune {

PlantParams MarginPlant(const CaseConfig& cfg) {
  PlantParams p = cfg.plant;
  p.pitch_break = cfg.tdm.pitch_break;
  return p;
}

DelayVerdict CheckDelay(const CaseConfig& cfg, ControllerKind kind, double tau) {
  const ClosedLoop loop = kind == ControllerKind::kDesired
                              ? ClosedLoop(cfg, kind, DesiredPlant(cfg), tau)
                              : ClosedLoop(cfg, kind, MarginPlant(cfg), tau);
  const SimulationResult run = Simulate(loop, cfg, cfg.command, cfg.tdm.horizon, Record::kNz);
  DelayVerdict v;
  v.tau = tau;
  if (!run.ok()) {
    v.diverged = true;
    v.stable = false;
    return v;
  }
  const double dt = cfg.sim.dt;
  const int n = static_cast<int>(run.traj.nz.size()) - 1;  // last sample index
  const int w = StepsFor(cfg.tdm.window, dt);
  const int last_begin = n - w;
  const int prev_begin = n - 2 * w;
  for (int i = std::max(prev_begin, 0); i <= n; ++i) {
    const double a = std::abs(run.traj.nz[i]);
    if (i < last_begin)
      v.peak_previous = std::max(v.peak_previous, a);
    else
      v.peak_last = std::max(v.peak_last, a);
  }
  v.stable = v.peak_last < cfg.tdm.quiet_g || v.peak_last <= v.peak_previous;
  return v;
}

namespace {

// Bisects (lo stable, hi unstable) until hi - lo <= resolution; returns the stable end.
double Bisect(const CaseConfig& cfg, ControllerKind kind, double lo, double hi,
              std::vector<DelayVerdict>* tried) {
  while (hi - lo > cfg.tdm.resolution * (1.0 + 1e-9)) {
    const double mid = 0.5 * (lo + hi);
    tried->push_back(CheckDelay(cfg, kind, mid));
    if (tried->back().stable)
      lo = mid;
    else
      hi = mid;
  }
  return lo;
}

// The scan of a margin search: the verdicts at taus[0], taus[1], ... up to and including the
// first unstable one, exactly what a sequential loop with early exit returns. The runs are the
// tasks of a parallel_for with simple_partitioner and grain 1: the calling thread executes them
// in ascending order and skips every delay past the first stop (an unstable verdict or an
// exception), so without an idle thread the work is that of the sequential loop. An idle thread
// of the arena (at the end of a tuner generation, say) steals the upper delays; what it runs
// past the first stop is dropped, its exceptions too, so the result and what is thrown never
// depend on the number of threads.
std::vector<DelayVerdict> Scan(const CaseConfig& cfg, ControllerKind kind,
                               const std::vector<double>& taus) {
  const size_t n = taus.size();
  std::vector<std::optional<DelayVerdict>> got(n);
  std::vector<std::exception_ptr> failed(n);
  std::atomic<size_t> first_stop{n};  // only ever lowered, to an index that was run
  auto stop_at = [&](size_t i) {
    size_t seen = first_stop.load(std::memory_order_relaxed);
    while (i < seen && !first_stop.compare_exchange_weak(seen, i)) {
    }
  };
  oneapi::tbb::parallel_for(
      oneapi::tbb::blocked_range<size_t>(0, n, 1),
      [&](const oneapi::tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i != range.end(); ++i) {
          if (i > first_stop.load(std::memory_order_relaxed)) return;
          try {
            got[i] = CheckDelay(cfg, kind, taus[i]);
            if (!got[i]->stable) stop_at(i);
          } catch (...) {
            failed[i] = std::current_exception();
            stop_at(i);
          }
        }
      },
      oneapi::tbb::simple_partitioner());
  const size_t end = std::min(first_stop.load() + 1, n);
  std::vector<DelayVerdict> out;
  out.reserve(end);
  for (size_t i = 0; i < end; ++i) {
    if (failed[i]) std::rethrow_exception(failed[i]);
    // Only a cancelled parallel_for (a sibling task of the caller threw) leaves a hole.
    if (!got[i]) throw std::runtime_error("margin scan cancelled");
    out.push_back(*got[i]);
  }
  return out;
}

// The scan over taus[k] = k step (the last one possibly cut short), then, if a delay failed, the
// bisection of the interval below it. Every verdict goes to `tried` in run order; returns the
// margin, or nullopt if every scanned delay was stable.
std::optional<double> ScanThenBisect(const CaseConfig& cfg, ControllerKind kind,
                                     const std::vector<double>& taus, double step,
                                     std::vector<DelayVerdict>* tried) {
  *tried = Scan(cfg, kind, taus);
  if (tried->back().stable) return std::nullopt;
  const int k = static_cast<int>(tried->size()) - 1;
  return k == 0 ? 0.0 : Bisect(cfg, kind, (k - 1) * step, taus[k], tried);
}

}  // namespace

TdmResult TimeDelayMargin(const CaseConfig& cfg, ControllerKind kind) {
  TdmResult res;
  const double step = cfg.tdm.scan_step;
  const int kmax = static_cast<int>(std::floor(cfg.tdm.max_delay / step + 1e-9));
  std::vector<double> taus;
  for (int k = 0; k <= kmax; ++k) taus.push_back(k * step);
  if (const auto margin = ScanThenBisect(cfg, kind, taus, step, &res.tried)) {
    res.margin_s = *margin;
    return res;
  }
  res.margin_s = kmax * step;
  res.at_least = true;
  return res;
}

TdmCheck CheckDelayMargin(const CaseConfig& cfg, ControllerKind kind, double required) {
  TdmCheck res;
  res.required = required;
  const double step = cfg.tdm.scan_step;
  if (!(required >= 0.0))
    throw std::invalid_argument("CheckDelayMargin: required = " + FormatNumber(required) +
                                " must be >= 0");
  const int kmax = static_cast<int>(std::ceil(required / step - 1e-9));
  std::vector<double> taus;
  for (int k = 0; k <= kmax; ++k) taus.push_back(std::min(k * step, required));
  if (const auto margin = ScanThenBisect(cfg, kind, taus, step, &res.tried)) {
    res.margin_s = *margin;
    res.satisfied = false;
    return res;
  }
  res.satisfied = true;
  res.margin_s = required;
  return res;
}

Json TdmResult::MarginJson() const {
  if (at_least) return ">= " + FormatNumber(margin_s);
  return margin_s;
}

Json TdmCheck::MarginJson() const {
  if (satisfied) return ">= " + FormatNumber(required);
  return margin_s;
}

Json ToJson(const DelayVerdict& v) {
  return Json{{"tau_s", v.tau},
              {"stable", v.stable},
              {"diverged", v.diverged},
              {"peak_previous_g", v.peak_previous},
              {"peak_last_g", v.peak_last}};
}

Json ToJson(const TdmResult& r) {
  Json tried = Json::array();
  for (const auto& v : r.tried) tried.push_back(ToJson(v));
  return Json{{"time_delay_margin_s", r.MarginJson()},
              {"at_least", r.at_least},
              {"simulations", r.simulations()},
              {"tried", tried}};
}

Json ToJson(const TdmCheck& c) {
  Json tried = Json::array();
  for (const auto& v : c.tried) tried.push_back(ToJson(v));
  return Json{{"time_delay_margin_s", c.MarginJson()},
              {"required_s", c.required},
              {"satisfied", c.satisfied},
              {"simulations", c.simulations()},
              {"tried", tried}};
}

}  // namespace adaptune
