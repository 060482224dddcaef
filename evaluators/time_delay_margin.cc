#include "adaptune/evaluators/time_delay_margin.h"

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

#include "adaptune/evaluators/robust_map.h"
#include "adaptune/src/simulate_in_tasks.h"
#include "adaptune/src/simulator.h"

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

// Whether the bisection of (lo stable, hi unstable) needs another midpoint.
bool BisectionGoesOn(const CaseConfig& cfg, double lo, double hi) {
  return hi - lo > cfg.tdm.resolution * (1.0 + 1e-9);
}

// Bisects (lo stable, hi unstable) until hi - lo <= resolution; returns the stable end.
double Bisect(const CaseConfig& cfg, ControllerKind kind, double lo, double hi,
              std::vector<DelayVerdict>* tried) {
  while (BisectionGoesOn(cfg, lo, hi)) {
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

namespace {

// The full search's scan: every scan_step up to max_delay.
std::vector<double> FullScan(const CaseConfig& cfg) {
  const double step = cfg.tdm.scan_step;
  const int kmax = static_cast<int>(std::floor(cfg.tdm.max_delay / step + 1e-9));
  return DelayGrid(step, kmax + 1);
}

TdmResult FullResult(const std::vector<double>& taus, std::optional<double> margin,
                     std::vector<DelayVerdict> tried) {
  TdmResult res;
  res.tried = std::move(tried);
  res.margin_s = margin ? *margin : taus.back();
  res.at_least = !margin;
  return res;
}

TdmCheck CheckResult(double required, std::optional<double> margin,
                     std::vector<DelayVerdict> tried) {
  TdmCheck res;
  res.required = required;
  res.tried = std::move(tried);
  res.satisfied = !margin;
  res.margin_s = margin ? *margin : required;
  return res;
}

void CheckRequired(double required) {
  if (!(required >= 0.0))
    throw std::invalid_argument("CheckDelayMargin: required = " + FormatNumber(required) +
                                " must be >= 0");
}

// One case's search in ScanThenBisectAll: ScanThenBisect's state between rounds.
struct Search {
  std::vector<double> taus;  // the scan
  size_t next = 0;           // the next scan delay to run
  enum Phase { kScanning, kBisecting, kDone } phase = kScanning;
  double lo = 0.0, hi = 0.0;     // the bisection's interval (lo stable, hi unstable)
  std::optional<double> margin;  // set once a delay failed and the bisection ended
  std::vector<DelayVerdict> tried;
};

// Whether the cases' runs can share kernels: one step, divergence bound and horizon.
bool ShareRuns(const std::vector<CaseConfig>& cfgs) {
  for (const CaseConfig& c : cfgs)
    if (c.sim.dt != cfgs[0].sim.dt || c.sim.divergence_nz != cfgs[0].sim.divergence_nz ||
        c.tdm.horizon != cfgs[0].tdm.horizon)
      return false;
  return true;
}

// ScanThenBisect of every case at once, round by round (CheckDelayMargins): a case's verdicts,
// and what it concludes from them, are those of its own search, in its own order.
void ScanThenBisectAll(const std::vector<CaseConfig>& cfgs, ControllerKind kind,
                       std::vector<Search>* searches) {
  const size_t n = cfgs.size();
  const size_t width = static_cast<size_t>(BestBatchWidth());
  std::vector<PlantParams> plants;
  std::vector<std::vector<double>> r;
  for (const CaseConfig& cfg : cfgs) {
    cfg.sim.CheckHorizon(cfg.tdm.horizon, "horizon");
    plants.push_back(MarginPlant(cfg, kind));
    r.push_back(cfg.command.Sample(cfg.sim.dt, StepsFor(cfg.tdm.horizon, cfg.sim.dt)));
  }
  const SimOptions opt = OptionsFor(cfgs[0], Record::kNz);
  struct Job {
    size_t c;
    double tau;
  };
  for (;;) {
    std::vector<Job> jobs;
    for (size_t c = 0; c < n; ++c) {
      const Search& s = (*searches)[c];
      if (s.phase == Search::kScanning)
        for (size_t k = s.next; k < std::min(s.taus.size(), s.next + width); ++k)
          jobs.push_back({c, s.taus[k]});
      else if (s.phase == Search::kBisecting)
        jobs.push_back({c, 0.5 * (s.lo + s.hi)});
    }
    if (jobs.empty()) return;
    std::vector<ClosedLoop> loops;
    loops.reserve(jobs.size());
    std::vector<const ClosedLoop*> lanes;
    std::vector<const std::vector<double>*> lanes_r;
    for (const Job& j : jobs) {
      loops.emplace_back(cfgs[j.c], kind, plants[j.c], j.tau);
      lanes.push_back(&loops.back());
      lanes_r.push_back(&r[j.c]);
    }
    std::vector<DelayVerdict> verdicts(jobs.size());
    SimulateInTasks(lanes, lanes_r, opt, [&](size_t i, SimulationResult&& run) {
      verdicts[i] = Verdict(cfgs[jobs[i].c], jobs[i].tau, run);
    });
    // Each case's jobs are consecutive: its scan delays in order, or its one midpoint.
    for (size_t i = 0; i < jobs.size();) {
      const size_t c = jobs[i].c;
      Search& s = (*searches)[c];
      if (s.phase == Search::kBisecting) {
        const DelayVerdict& v = verdicts[i++];
        s.tried.push_back(v);
        (v.stable ? s.lo : s.hi) = v.tau;
      } else {
        bool failed = false;
        for (; i < jobs.size() && jobs[i].c == c; ++i) {
          if (failed) continue;  // past the first unstable delay: dropped
          s.tried.push_back(verdicts[i]);
          const size_t k = s.next++;
          if (verdicts[i].stable) continue;
          failed = true;
          if (k == 0) {
            s.margin = 0.0;
            s.phase = Search::kDone;
          } else {
            s.lo = s.taus[k - 1];
            s.hi = s.taus[k];
            s.phase = Search::kBisecting;
          }
        }
        if (!failed && s.next == s.taus.size()) s.phase = Search::kDone;  // all stable
      }
      if (s.phase == Search::kBisecting && !BisectionGoesOn(cfgs[c], s.lo, s.hi)) {
        s.margin = s.lo;
        s.phase = Search::kDone;
      }
    }
  }
}

// The searches of `cfgs` with the scans `taus(cfg)` at once, or nullopt if they are to be run
// one by one.
template <class Taus>
std::optional<std::vector<Search>> SearchAll(const std::vector<CaseConfig>& cfgs,
                                             ControllerKind kind, const Taus& taus) {
  if (cfgs.size() < 2 || !ShareRuns(cfgs)) return std::nullopt;
  std::vector<Search> searches(cfgs.size());
  for (size_t c = 0; c < cfgs.size(); ++c) searches[c].taus = taus(cfgs[c]);
  try {
    ScanThenBisectAll(cfgs, kind, &searches);
  } catch (...) {
    // What the searches one by one throw, and where, is what the caller gets: run them so.
    CountBatchFallback();
    return std::nullopt;
  }
  return searches;
}

}  // namespace

TdmResult TimeDelayMargin(const CaseConfig& cfg, ControllerKind kind) {
  const std::vector<double> taus = FullScan(cfg);
  std::vector<DelayVerdict> tried;
  const std::optional<double> margin = ScanThenBisect(cfg, kind, taus, &tried);
  return FullResult(taus, margin, std::move(tried));
}

TdmCheck CheckDelayMargin(const CaseConfig& cfg, ControllerKind kind, double required) {
  CheckRequired(required);
  std::vector<DelayVerdict> tried;
  const std::optional<double> margin =
      ScanThenBisect(cfg, kind, GridUpTo(required, cfg.tdm.scan_step), &tried);
  return CheckResult(required, margin, std::move(tried));
}

std::vector<TdmCheck> CheckDelayMargins(const std::vector<CaseConfig>& cfgs, ControllerKind kind,
                                        double required) {
  CheckRequired(required);
  std::vector<TdmCheck> out;
  if (auto all = SearchAll(
          cfgs, kind, [&](const CaseConfig& c) { return GridUpTo(required, c.tdm.scan_step); })) {
    for (Search& s : *all) out.push_back(CheckResult(required, s.margin, std::move(s.tried)));
    return out;
  }
  for (const CaseConfig& cfg : cfgs) out.push_back(CheckDelayMargin(cfg, kind, required));
  return out;
}

std::vector<TdmResult> TimeDelayMargins(const std::vector<CaseConfig>& cfgs, ControllerKind kind) {
  std::vector<TdmResult> out;
  if (auto all = SearchAll(cfgs, kind, FullScan)) {
    for (Search& s : *all) out.push_back(FullResult(s.taus, s.margin, std::move(s.tried)));
    return out;
  }
  for (const CaseConfig& cfg : cfgs) out.push_back(TimeDelayMargin(cfg, kind));
  return out;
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
  // The scan in chunks of one kernel's lanes (as ChunkedScan): a chunk ends at its first delay
  // worse than level 3, the scan at the first chunk that did; the outcomes are the sequential
  // scan's, bit for bit (EvaluateSteps).
  const size_t width = static_cast<size_t>(BestBatchWidth());
  auto worse = [](const CellOutcome& c) { return c.level > 3; };
  auto chunk = [&](size_t c) {
    const size_t begin = c * width, end = std::min(grid.size(), begin + width);
    std::vector<CellOutcome> out;
    try {
      std::vector<ClosedLoop> loops;
      loops.reserve(end - begin);
      std::vector<const ClosedLoop*> lanes;
      for (size_t i = begin; i < end; ++i) {
        loops.emplace_back(cfg, kind, truth, grid[i]);
        lanes.push_back(&loops.back());
      }
      out = EvaluateSteps(std::vector<const CaseConfig*>(lanes.size(), &cfg), p, lanes,
                          p.step_amplitude);
    } catch (...) {
      // What the delays one by one throw, and where, is what the caller gets: run them so.
      CountBatchFallback();
      out.clear();
      for (size_t i = begin; i < end; ++i) {
        out.push_back(
            EvaluateStep(cfg, p, ClosedLoop(cfg, kind, truth, grid[i]), p.step_amplitude));
        if (worse(out.back())) break;
      }
    }
    const auto first = std::find_if(out.begin(), out.end(), worse);
    if (first != out.end()) out.erase(first + 1, out.end());
    return out;
  };
  const std::vector<std::vector<CellOutcome>> parts = OrderedScan<std::vector<CellOutcome>>(
      (grid.size() + width - 1) / width, chunk,
      [&](const std::vector<CellOutcome>& v) { return worse(v.back()); });
  std::vector<CellOutcome> runs;
  for (const auto& part : parts) runs.insert(runs.end(), part.begin(), part.end());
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
