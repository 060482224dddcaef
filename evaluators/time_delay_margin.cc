#include "evaluators/time_delay_margin.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/partitioner.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "evaluators/robust_map.h"
#include "src/simulator.h"

namespace adaptune {

PlantParams MarginPlant(const CaseConfig& cfg, ControllerKind kind) {
  if (kind == ControllerKind::kDesired) return DesiredPlant(cfg);
  PlantParams p = cfg.plant;
  p.pitch_break = cfg.tdm.pitch_break;
  return p;
}

std::vector<double> DelayGrid(double step, int n) {
  std::vector<double> taus(std::max(n, 0));
  for (int k = 0; k < n; ++k) taus[k] = std::round(k * step * 1e12) / 1e12;
  return taus;
}

namespace {

// The delays k * step, k = 0..ceil(required / step), the last one cut to `required`.
std::vector<double> GridUpTo(double required, double step) {
  const int kmax = static_cast<int>(std::ceil(required / step - 1e-9));
  std::vector<double> taus = DelayGrid(step, kmax + 1);
  for (double& t : taus) t = std::min(t, required);
  return taus;
}

// Sample indices [begin, end) of window `w` in a run of `n` + 1 samples; a window that ends at
// the horizon takes the last sample too.
std::pair<int, int> WindowSamples(const TimeWindow& w, double dt, int n) {
  const int begin = std::clamp(StepsFor(w.begin, dt), 0, n + 1);
  int end = StepsFor(w.end, dt);
  end = end >= n ? n + 1 : std::max(end, begin);
  return {begin, end};
}

double PeakAbs(const std::vector<double>& y, std::pair<int, int> range) {
  double peak = 0.0;
  for (int i = range.first; i < range.second; ++i) peak = std::max(peak, std::abs(y[i]));
  return peak;
}

}  // namespace

namespace {

// The verdict on a finished delayed run.
DelayVerdict Verdict(const CaseConfig& cfg, double tau, const SimulationResult& run) {
  DelayVerdict v;
  v.tau = tau;
  if (!run.ok()) {
    v.diverged = true;
    v.stable = false;
    return v;
  }
  const int n = static_cast<int>(run.traj.nz.size()) - 1;  // last sample index
  v.peak_first = PeakAbs(run.traj.nz, WindowSamples(cfg.tdm.first_window, cfg.sim.dt, n));
  v.peak_last = PeakAbs(run.traj.nz, WindowSamples(cfg.tdm.last_window, cfg.sim.dt, n));
  v.stable = v.peak_last < cfg.tdm.quiet_g || v.peak_last <= v.peak_first;
  return v;
}

}  // namespace

DelayVerdict CheckDelay(const CaseConfig& cfg, ControllerKind kind, double tau) {
  const ClosedLoop loop(cfg, kind, MarginPlant(cfg, kind), tau);
  return Verdict(cfg, tau, Simulate(loop, cfg, cfg.command, cfg.tdm.horizon, Record::kNz));
}

std::vector<DelayVerdict> CheckDelays(const CaseConfig& cfg, ControllerKind kind,
                                      const std::vector<double>& taus, bool stop_at_unstable) {
  std::vector<DelayVerdict> out;
  if (taus.empty()) return out;
  try {
    cfg.sim.CheckHorizon(cfg.tdm.horizon, "horizon");
    const PlantParams plant = MarginPlant(cfg, kind);
    std::vector<ClosedLoop> loops;
    loops.reserve(taus.size());
    for (double tau : taus) loops.emplace_back(cfg, kind, plant, tau);
    std::vector<const ClosedLoop*> lanes;
    for (const ClosedLoop& l : loops) lanes.push_back(&l);
    const std::vector<double> r =
        cfg.command.Sample(cfg.sim.dt, StepsFor(cfg.tdm.horizon, cfg.sim.dt));
    const std::vector<SimulationResult> runs =
        SimulateBatch(lanes, r, OptionsFor(cfg, Record::kNz));
    for (size_t i = 0; i < runs.size(); ++i) {
      out.push_back(Verdict(cfg, taus[i], runs[i]));
      if (stop_at_unstable && !out.back().stable) break;
    }
    return out;
  } catch (...) {
    // What the delays one by one throw, and where, is what the caller gets: run them so.
  }
  out.clear();
  for (double tau : taus) {
    out.push_back(CheckDelay(cfg, kind, tau));
    if (stop_at_unstable && !out.back().stable) break;
  }
  return out;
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

// An ordered scan with early stop: run(0), run(1), ... up to and including the first i whose
// result `stops`, exactly what a sequential loop with early exit returns. The runs are the
// tasks of a parallel_for with simple_partitioner and grain 1: the calling thread executes them
// in ascending order and skips every index past the first stop (a stopping result or an
// exception), so without an idle thread the work is that of the sequential loop. An idle thread
// of the arena (at the end of a tuner generation, say) steals the upper indices; what it runs
// past the first stop is dropped, its exceptions too, so the result and what is thrown never
// depend on the number of threads. With `stops` never true, every index runs (a strip).
template <class T, class Run, class Stops>
std::vector<T> OrderedScan(size_t n, const Run& run, const Stops& stops) {
  std::vector<std::optional<T>> got(n);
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
            got[i] = run(i);
            if (stops(*got[i])) stop_at(i);
          } catch (...) {
            failed[i] = std::current_exception();
            stop_at(i);
          }
        }
      },
      oneapi::tbb::simple_partitioner());
  const size_t end = std::min(first_stop.load() + 1, n);
  std::vector<T> out;
  out.reserve(end);
  for (size_t i = 0; i < end; ++i) {
    if (failed[i]) std::rethrow_exception(failed[i]);
    // Only a cancelled parallel_for (a sibling task of the caller threw) leaves a hole.
    if (!got[i]) throw std::runtime_error("delay scan cancelled");
    out.push_back(std::move(*got[i]));
  }
  return out;
}

// The delays in chunks of one register's lanes (BestBatchWidth()), each chunk one task of
// OrderedScan run by CheckDelays; a chunk stops at its first unstable delay and the scan at the
// first chunk that did. The verdicts are those of the sequential scan, one delay after the
// other, bit for bit: lanes compute what single runs compute, and what a chunk runs past the
// first unstable delay is dropped (at most width - 1 runs of speculation per scan).
std::vector<DelayVerdict> ChunkedScan(const CaseConfig& cfg, ControllerKind kind,
                                      const std::vector<double>& taus, bool stop_at_unstable) {
  const size_t width = static_cast<size_t>(BestBatchWidth());
  const size_t chunks = (taus.size() + width - 1) / width;
  const std::vector<std::vector<DelayVerdict>> parts = OrderedScan<std::vector<DelayVerdict>>(
      chunks,
      [&](size_t c) {
        const auto begin = taus.begin() + static_cast<long>(c * width);
        const auto end = taus.begin() + static_cast<long>(std::min(taus.size(), (c + 1) * width));
        return CheckDelays(cfg, kind, std::vector<double>(begin, end), stop_at_unstable);
      },
      [&](const std::vector<DelayVerdict>& v) { return stop_at_unstable && !v.back().stable; });
  std::vector<DelayVerdict> out;
  out.reserve(taus.size());
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

std::vector<DelayVerdict> Scan(const CaseConfig& cfg, ControllerKind kind,
                               const std::vector<double>& taus) {
  return ChunkedScan(cfg, kind, taus, true);
}

// The scan over taus (ascending, taus[0] = 0), then, if a delay failed, the bisection of the
// interval below it. Every verdict goes to `tried` in run order; returns the margin, or nullopt
// if every scanned delay was stable.
std::optional<double> ScanThenBisect(const CaseConfig& cfg, ControllerKind kind,
                                     const std::vector<double>& taus,
                                     std::vector<DelayVerdict>* tried) {
  *tried = Scan(cfg, kind, taus);
  if (tried->back().stable) return std::nullopt;
  const int k = static_cast<int>(tried->size()) - 1;
  return k == 0 ? 0.0 : Bisect(cfg, kind, taus[k - 1], taus[k], tried);
}

}  // namespace

TdmResult TimeDelayMargin(const CaseConfig& cfg, ControllerKind kind) {
  TdmResult res;
  const double step = cfg.tdm.scan_step;
  const int kmax = static_cast<int>(std::floor(cfg.tdm.max_delay / step + 1e-9));
  const std::vector<double> taus = DelayGrid(step, kmax + 1);
  if (const auto margin = ScanThenBisect(cfg, kind, taus, &res.tried)) {
    res.margin_s = *margin;
    return res;
  }
  res.margin_s = taus.back();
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
  const std::vector<double> taus = GridUpTo(required, step);
  if (const auto margin = ScanThenBisect(cfg, kind, taus, &res.tried)) {
    res.margin_s = *margin;
    res.satisfied = false;
    return res;
  }
  res.satisfied = true;
  res.margin_s = required;
  return res;
}

std::vector<double> ParseDelayStrip(const std::string& spec, double max_delay,
                                    const std::string& field) {
  const auto bad = [&](const std::string& why) {
    throw ConfigError(
        field, field + " \"" + spec + "\": " + why + " (expected MIN:MAX:N, e.g. 0:0.6:301)");
  };
  std::vector<std::string> parts;
  std::stringstream ss(spec);
  for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
  if (parts.size() != 3 || spec.back() == ':') bad("three fields separated by ':'");
  double v[2];
  for (int i = 0; i < 2; ++i) {
    size_t used = 0;
    try {
      v[i] = std::stod(parts[i], &used);
    } catch (const std::logic_error&) {
      used = 0;
    }
    if (used == 0 || used != parts[i].size() || !std::isfinite(v[i]))
      bad((i == 0 ? "MIN" : "MAX") + std::string(" is not a finite number"));
  }
  if (parts[2].empty() || parts[2].size() > 9 ||
      parts[2].find_first_not_of("0123456789") != std::string::npos)
    bad("N must be a whole number from 2 to " + std::to_string(kMaxStripPoints));
  const long n = std::stol(parts[2]);
  if (n < 2 || n > kMaxStripPoints)
    bad("N = " + parts[2] + " must lie in [2, " + std::to_string(kMaxStripPoints) + "]");
  if (v[0] < 0) bad("MIN must be >= 0");
  if (!(v[1] > v[0])) bad("MAX must be > MIN");
  if (v[1] > max_delay) bad("MAX must be <= tdm.max_delay = " + FormatNumber(max_delay));
  std::vector<double> taus(n);
  for (long i = 0; i < n; ++i)
    taus[i] = i + 1 == n ? v[1] : std::round((v[0] + (v[1] - v[0]) * i / (n - 1)) * 1e12) / 1e12;
  return taus;
}

std::vector<DelayVerdict> StabilityStrip(const CaseConfig& cfg, ControllerKind kind,
                                         const std::vector<double>& taus) {
  return ChunkedScan(cfg, kind, taus, false);
}

GridCheck CheckDelayGrid(const CaseConfig& cfg, ControllerKind kind, double required, double grid) {
  if (!(required >= 0.0) || !(grid > 0.0))
    throw std::invalid_argument("CheckDelayGrid: required = " + FormatNumber(required) +
                                " must be >= 0 and grid = " + FormatNumber(grid) + " > 0");
  GridCheck g;
  g.grid_s = grid;
  g.required_s = required;
  const std::vector<DelayVerdict> v = Scan(cfg, kind, GridUpTo(required, grid));
  g.runs = static_cast<int>(v.size());
  g.passed = v.back().stable;
  if (!g.passed) g.first_unstable_s = v.back().tau;
  return g;
}

HqDelayMargin HqDelayMargins(const CaseConfig& cfg, ControllerKind kind) {
  const MapParams p = ReadMapParams(cfg);
  PlantParams truth = MakeCell(cfg, p, {}, {}).truth;
  if (kind == ControllerKind::kDesired) truth = DesiredPlant(cfg);
  HqDelayMargin h;
  h.grid_s = cfg.tdm.hq_grid;
  const int kmax = static_cast<int>(std::floor(cfg.tdm.max_delay / h.grid_s + 1e-9));
  const std::vector<double> grid = DelayGrid(h.grid_s, kmax + 1);
  const std::vector<CellOutcome> runs = OrderedScan<CellOutcome>(
      grid.size(),
      [&](size_t i) {
        return EvaluateStep(cfg, p, ClosedLoop(cfg, kind, truth, grid[i]), p.step_amplitude);
      },
      [](const CellOutcome& c) { return c.level > 3; });
  for (size_t i = 0; i < runs.size(); ++i) {
    h.taus.push_back(grid[i]);
    h.levels.push_back(runs[i].level);
  }
  for (int L = 1; L <= 3; ++L) {
    size_t k = 0;
    while (k < h.levels.size() && h.levels[k] <= L) ++k;
    if (k == 0) continue;  // not even without delay
    h.margin_s[L - 1] = h.taus[k - 1];
    h.at_least[L - 1] = k == grid.size();
  }
  return h;
}

Json TdmResult::MarginJson() const {
  if (at_least) return ">= " + FormatNumber(margin_s);
  return margin_s;
}

Json TdmCheck::MarginJson() const {
  if (satisfied) return ">= " + FormatNumber(required);
  return margin_s;
}

Json HqDelayMargin::MarginJson() const {
  Json j = Json::object();
  for (int L = 1; L <= 3; ++L) {
    const std::string key = "level_" + std::to_string(L);
    if (!margin_s[L - 1])
      j[key] = nullptr;
    else if (at_least[L - 1])
      j[key] = ">= " + FormatNumber(*margin_s[L - 1]);
    else
      j[key] = *margin_s[L - 1];
  }
  return j;
}

Json ToJson(const DelayVerdict& v) {
  return Json{{"tau_s", v.tau},
              {"stable", v.stable},
              {"diverged", v.diverged},
              {"peak_first_g", v.peak_first},
              {"peak_last_g", v.peak_last}};
}

Json ToJson(const GridCheck& g) {
  return Json{{"grid_s", g.grid_s},
              {"required_s", g.required_s},
              {"passed", g.passed},
              {"runs", g.runs},
              {"first_unstable_s", g.first_unstable_s ? Json(*g.first_unstable_s) : Json(nullptr)}};
}

Json ToJson(const HqDelayMargin& h) {
  Json levels = Json::array();
  for (size_t i = 0; i < h.taus.size(); ++i)
    levels.push_back(Json{{"tau_s", h.taus[i]}, {"level", h.levels[i]}});
  return Json{{"hq_delay_margin_s", h.MarginJson()},
              {"grid_s", h.grid_s},
              {"simulations", h.simulations()},
              {"levels", levels}};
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
