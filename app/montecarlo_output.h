#pragma once
// The files of a Monte Carlo study (cmd_montecarlo.cc), shared by `adaptune montecarlo` and
// `adaptune merge`.
#include <cstdint>
#include <string>
#include <vector>

#include "adaptune/evaluators/monte_carlo.h"
#include "adaptune/evaluators/robust_map.h"
#include "adaptune/report/output.h"
#include "adaptune/src/config.h"

namespace adaptune::cli {

/// The format name of the shard.json a `montecarlo --shard I/N` run writes (with its
/// samples.csv and config.json).
inline constexpr const char* kMonteCarloShardFormat = "adaptune.montecarlo-shard";

/// Writes config.json, samples.csv, summary.json (`timing` as its timing block, wall_time_s
/// `elapsed` added), the figures (when `plot` and gnuplot is there) and prints the summary
/// (`threads` 0: the rows come from merged shards). @returns the exit code (0).
int WriteMonteCarloResults(const OutputDir& out, const CaseConfig& cfg, const MapParams& map,
                           const MonteCarloParams& mc,
                           const std::vector<ControllerKind>& controllers, std::uint64_t seed,
                           long samples, const std::vector<DispersedResult>& rows, bool plot,
                           bool only, int threads, double elapsed, const Json& timing);

}  // namespace adaptune::cli
