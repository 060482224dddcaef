#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "adaptune/src/simulator.h"

namespace adaptune {

/// SimulateBatch's runs with its kernels as tasks: the loops that share a kernel
/// (LoopBase::BatchesWith) are cut into groups of one kernel's lanes (BestBatchWidth(), at most
/// one register of options.lanes_isa), consecutive in loops' order, and every group is a oneTBB
/// task of the current arena. `done(i, result)` is called once for each loop i, from the task
/// that ran it, so calls for different i may be concurrent; the result is Simulate(*loops[i],
/// *r[i], options), bit for bit, whatever the number of threads. Used where many independent
/// runs are known at once (a tuner generation's cost runs and margin checks). An exception of a
/// run propagates (one of them, if several throw); `done` may have been called for others.
/// @throws std::runtime_error if the tasks were cancelled (a sibling task of the caller threw)
/// before every run was done.
void SimulateInTasks(const std::vector<const ClosedLoop*>& loops,
                     const std::vector<const std::vector<double>*>& r, const SimOptions& options,
                     const std::function<void(size_t, SimulationResult&&)>& done);

/// How many times, in this process, a batched evaluation (CheckDelayMargins, TimeDelayMargins,
/// a chunk of HqDelayMargins, EvaluatePointBatch, SafeBatchFitness) caught an exception and ran
/// its inputs one by one instead, so that what is thrown or recorded is the single runs'. A test
/// hook: it stays unchanged when the batched path did the work.
std::uint64_t BatchFallbacks();
/// Counts one fallback (the batched evaluations call it).
void CountBatchFallback();

}  // namespace adaptune
