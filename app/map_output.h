#pragma once
// The files of a map (cmd_map.cc), shared by `adaptune map` and `adaptune merge`.
#include <string>

#include "adaptune/evaluators/robust_map.h"
#include "adaptune/report/output.h"
#include "adaptune/src/config.h"

namespace adaptune::cli {

/// The file a `map --shard I/N` run writes into its --out, and its format name.
inline constexpr const char* kMapShardFile = "shard.json";
inline constexpr const char* kMapShardFormat = "adaptune.map-shard";

/// Writes config.json, map.csv, map.json (with `timing` as its timing block, wall_time_s
/// m.elapsed_s added), the figures (when `plot` and gnuplot is there) and prints the summary;
/// `threads_text` says in the summary how the runs were spread ("2 threads", "3 shards"). @returns
/// the exit code (0).
int WriteMapResults(const OutputDir& out, const CaseConfig& cfg, const MapParams& p,
                    const MapResult& m, const std::string& grid_name, bool plot, const Json& timing,
                    const std::string& threads_text);

/// Writes a shard (cells [m.cell_begin, m.cell_end) of the grid, the nominal cell and the
/// desired loop, every outcome losslessly) as shard.json, and config.json.
void WriteMapShard(const OutputDir& out, const CaseConfig& cfg, const std::string& grid_name,
                   const MapResult& m, size_t index, size_t count, const Json& timing);

}  // namespace adaptune::cli
