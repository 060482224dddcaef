#include "adaptune/src/simulate_in_tasks.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/partitioner.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>

namespace adaptune {

void SimulateInTasks(const std::vector<const ClosedLoop*>& loops,
                     const std::vector<const std::vector<double>*>& r, const SimOptions& opt,
                     const std::function<void(size_t, SimulationResult&&)>& done) {
  if (r.size() != loops.size())
    throw std::invalid_argument("SimulateInTasks: " + std::to_string(loops.size()) + " loops and " +
                                std::to_string(r.size()) + " commands");
  const size_t width =
      static_cast<size_t>(LanesFor(BestBatchWidth(), ResolveLanesIsa(opt.lanes_isa)));
  // The loops that share a kernel, in the order of their first loop, cut into groups of width.
  std::vector<std::vector<size_t>> groups;
  std::vector<bool> taken(loops.size(), false);
  for (size_t i = 0; i < loops.size(); ++i) {
    if (taken[i]) continue;
    const LoopBase& first = loops[i]->impl();
    std::vector<size_t> same;
    for (size_t k = i; k < loops.size(); ++k)
      if (!taken[k] && first.BatchesWith(loops[k]->impl(), opt)) {
        taken[k] = true;
        same.push_back(k);
      }
    for (size_t b = 0; b < same.size(); b += width)
      groups.emplace_back(same.begin() + static_cast<long>(b),
                          same.begin() + static_cast<long>(std::min(same.size(), b + width)));
  }
  std::atomic<size_t> finished{0};
  // One group costs a full run's time (milliseconds): grain 1, one task each.
  oneapi::tbb::parallel_for(
      oneapi::tbb::blocked_range<size_t>(0, groups.size(), 1),
      [&](const oneapi::tbb::blocked_range<size_t>& range) {
        for (size_t g = range.begin(); g != range.end(); ++g) {
          std::vector<const ClosedLoop*> lanes;
          std::vector<const std::vector<double>*> lanes_r;
          for (size_t i : groups[g]) {
            lanes.push_back(loops[i]);
            lanes_r.push_back(r[i]);
          }
          std::vector<SimulationResult> runs =
              SimulateBatch(lanes, lanes_r, opt, static_cast<int>(width));
          for (size_t j = 0; j < runs.size(); ++j) done(groups[g][j], std::move(runs[j]));
          finished += runs.size();
        }
      },
      oneapi::tbb::simple_partitioner());
  // A cancelled task group (a sibling of the caller threw) skips tasks without an exception.
  if (finished.load() != loops.size())
    throw std::runtime_error("SimulateInTasks: cancelled after " + std::to_string(finished.load()) +
                             " of " + std::to_string(loops.size()) + " runs");
}

namespace {
std::atomic<std::uint64_t> batch_fallbacks{0};
}  // namespace

std::uint64_t BatchFallbacks() { return batch_fallbacks.load(); }
void CountBatchFallback() { ++batch_fallbacks; }

}  // namespace adaptune
