// adaptune merge: combines the shards of a `map --shard I/N` run (one directory each, in any
// order) into the result of the unsharded run.
#include <filesystem>
#include <iostream>
#include <optional>
#include <set>
#include <sstream>

#include "adaptune/evaluators/robust_map.h"
#include "adaptune/report/montecarlo_io.h"
#include "app/common.h"
#include "app/map_output.h"
#include "app/montecarlo_output.h"

namespace adaptune::cli {
namespace {

namespace fs = std::filesystem;

struct MergeOptions {
  std::vector<std::string> in;
  std::string out;
  CommonFlags f;
};

// One shard as read from its directory.
struct Shard {
  std::string dir;
  Json j;
  std::string kind;  // the format name: a map's or a Monte Carlo study's shard
  size_t index = 0, count = 0;
};

// A ConfigError in RequireThat's form, "path: message".
[[noreturn]] void Bad(const std::string& path, const std::string& message) {
  throw ConfigError(path, path + ": " + message);
}

// Names the first key whose values differ between two JSON objects (or "" when equal), so
// that a refusal says what differs (a plant coefficient, the program version, ...).
std::string FirstDifference(const Json& a, const Json& b, const std::string& path) {
  if (a == b) return "";
  if (a.is_object() && b.is_object()) {
    for (const auto& [k, v] : a.items()) {
      if (!b.contains(k)) return path + "." + k;
      const std::string d = FirstDifference(v, b.at(k), path + "." + k);
      if (!d.empty()) return d;
    }
    for (const auto& [k, v] : b.items())
      if (!a.contains(k)) return path + "." + k;
  }
  if (a.is_array() && b.is_array() && a.size() == b.size()) {
    for (size_t i = 0; i < a.size(); ++i) {
      const std::string d = FirstDifference(a[i], b[i], path + "[" + std::to_string(i) + "]");
      if (!d.empty()) return d;
    }
  }
  return path;
}

const Json& Key(const Json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) Bad(where + "." + key, "missing");
  return j.at(key);
}

bool Flag(const Json& j, const char* key, const std::string& where) {
  const Json& v = Key(j, key, where);
  if (!v.is_boolean()) Bad(where + "." + key, "expected true or false");
  return v.get<bool>();
}

double Seconds(const Json& j, const char* key, const std::string& where) {
  const Json& v = Key(j, key, where);
  if (!v.is_number()) Bad(where + "." + key, "expected a number");
  return v.get<double>();
}

// The controllers of a shard, comma-joined for ParseControllerList.
std::string ControllerNames(const Json& j, const std::string& where) {
  const Json& v = Key(j, "controllers", where);
  if (!v.is_array()) Bad(where + ".controllers", "expected an array of names");
  std::string names;
  for (size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_string())
      Bad(where + ".controllers[" + std::to_string(i) + "]", "expected a controller name");
    names += (names.empty() ? "" : ",") + v[i].get<std::string>();
  }
  return names;
}

size_t Count(const Json& j, const char* key, const std::string& where) {
  const Json& v = Key(j, key, where);
  if (!v.is_number_unsigned()) Bad(where + "." + key, "expected a whole number");
  return v.get<size_t>();
}

Shard ReadShard(const std::string& dir) {
  const std::string file = (fs::path(dir) / kMapShardFile).string();
  RequireThat(fs::is_regular_file(file), "--in",
              "\"" + dir + "\" has no " + kMapShardFile +
                  " (not a `map --shard I/N` or `montecarlo --shard I/N` output)");
  Shard s;
  s.dir = dir;
  s.j = ReadJsonFile(file);
  const Json& format = Key(s.j, "format", file);
  const Json& name = Key(format, "name", file + ".format");
  RequireThat(
      name == kMapShardFormat || name == kMonteCarloShardFormat, file + ".format.name",
      "expected \"" + std::string(kMapShardFormat) + "\" or \"" + kMonteCarloShardFormat + "\"");
  s.kind = name.get<std::string>();
  RequireThat(Key(format, "version", file + ".format") == 1, file + ".format.version",
              "this program reads version 1");
  const Json& shard = Key(s.j, "shard", file);
  s.index = Count(shard, "index", file + ".shard");
  s.count = Count(shard, "count", file + ".shard");
  RequireThat(s.count >= 1 && s.index < s.count, file + ".shard",
              "index must be in [0, count - 1]");
  return s;
}

// Monte Carlo shards: their samples.csv rows, read back exactly, joined in sample order.
int MergeMonteCarlo(const MergeOptions& o, const OutputDir& out,
                    const std::vector<const Shard*>& by_index) {
  const Shard& first = *by_index.front();
  const std::string where0 = first.dir + "/" + kMapShardFile;
  const size_t count = first.count;
  const Json& prov = Key(first.j, "provenance", where0);
  const CaseConfig cfg = ParseConfig(Key(prov, "config", where0 + ".provenance"));
  const MapParams map = ReadMapParams(cfg);
  MonteCarloParams mc = ReadMonteCarloParams(cfg);
  if (Flag(first.j, "tuning_command", where0)) mc.tuning_command = true;
  const std::vector<ControllerKind> controllers =
      ParseControllerList(ControllerNames(first.j, where0), where0 + " controllers");
  const Json& jseed = Key(first.j, "seed", where0);
  RequireThat(jseed.is_number_unsigned(), where0 + ".seed", "expected a whole number");
  const std::uint64_t seed = jseed.get<std::uint64_t>();
  const size_t samples = Count(Key(first.j, "shard", where0), "samples", where0 + ".shard");
  std::vector<DispersedResult> rows;
  double elapsed = 0.0;
  size_t runs = 0;
  for (const Shard* s : by_index) {
    const std::string where = s->dir + "/" + kMapShardFile;
    const Json& js = Key(s->j, "shard", where);
    const ShardRange r = ShardOf(samples, s->index, count);
    RequireThat(Count(js, "samples", where + ".shard") == samples &&
                    (r.begin == r.end || (Count(js, "sample_begin", where + ".shard") == r.begin &&
                                          Count(js, "sample_end", where + ".shard") == r.end)),
                where + ".shard",
                "samples do not match shard " + std::to_string(s->index) + " of " +
                    std::to_string(count) + " of " + std::to_string(samples) + " samples");
    const std::string csv = (fs::path(s->dir) / "samples.csv").string();
    const MonteCarloRun run{cfg,
                            map,
                            mc,
                            controllers,
                            seed,
                            static_cast<long>(samples),
                            (fs::path(s->dir) / "config.json").string()};
    std::vector<DispersedResult> part = ParseSamplesCsv(run, ReadInputFile(csv, "--in"), csv);
    RequireThat(part.size() == r.end - r.begin, csv,
                std::to_string(part.size()) + " rows, expected " + std::to_string(r.end - r.begin));
    for (size_t i = 0; i < part.size(); ++i)
      RequireThat(part[i].index == r.begin + i, csv,
                  "row " + std::to_string(i + 1) + " is sample " + std::to_string(part[i].index) +
                      ", expected " + std::to_string(r.begin + i));
    rows.insert(rows.end(), std::make_move_iterator(part.begin()),
                std::make_move_iterator(part.end()));
    const Json& timing = Key(s->j, "timing", where);
    elapsed += Seconds(timing, "wall_time_s", where + ".timing");
    runs += Count(timing, "runs", where + ".timing");
  }
  const Json timing = {
      {"threads", Key(Key(first.j, "timing", where0), "threads", where0 + ".timing")},
      {"runs", runs},
      {"shards", count},
      {"merged", "wall_time_s is the sum over the shards"}};
  if (!o.f.quiet)
    std::cerr << "merge: " << count << " shards of a " << samples << "-sample Monte Carlo study, "
              << controllers.size() << " controllers\n";
  return WriteMonteCarloResults(out, cfg, map, mc, controllers, seed, static_cast<long>(samples),
                                rows, o.f.plot, false, 0, elapsed, timing);
}

int RunMergeChecked(const MergeOptions& o) {
  RequireThat(!o.in.empty(), "--in", "no shard directory given");
  OutputDir out(o.out);
  // The merged result goes to a directory of its own: written into a shard, it would mix with
  // that shard's files.
  for (const auto& dir : o.in) {
    std::error_code ec;
    const fs::path a = fs::weakly_canonical(o.out, ec), b = fs::weakly_canonical(dir, ec);
    RequireThat(a != b, "--out",
                "\"" + o.out + "\" is one of the --in shards (" + dir +
                    "): merge into a directory of its own");
  }
  std::vector<Shard> shards;
  for (const auto& dir : o.in) shards.push_back(ReadShard(dir));
  // Same program, same config, same grid and controllers, same number of shards.
  const Shard& first = shards.front();
  const size_t count = first.count;
  for (const Shard& s : shards) {
    RequireThat(s.count == count, "--in",
                "\"" + s.dir + "\" is shard " + std::to_string(s.index) + " of " +
                    std::to_string(s.count) + ", \"" + first.dir + "\" one of " +
                    std::to_string(count));
    RequireThat(s.kind == first.kind, "--in",
                "\"" + s.dir + "\" is a " + s.kind + ", \"" + first.dir + "\" a " + first.kind);
    const bool is_map = first.kind == kMapShardFormat;
    const std::vector<const char*> keys =
        is_map ? std::vector<const char*>{"provenance",  "grid",    "axes",
                                          "controllers", "desired", "nominal"}
               : std::vector<const char*>{"provenance", "seed", "controllers", "tuning_command"};
    for (const char* key : keys) {
      const std::string d =
          FirstDifference(Key(first.j, key, first.dir), Key(s.j, key, s.dir), key);
      RequireThat(d.empty(), "--in",
                  "\"" + s.dir + "\" and \"" + first.dir +
                      "\" are shards of different runs: they differ in " + d +
                      (std::string(key) == "provenance" ? " (program version or config)" : ""));
    }
  }
  std::vector<const Shard*> by_index(count, nullptr);
  for (const Shard& s : shards) {
    if (by_index[s.index] != nullptr)
      Bad("--in", "shard " + std::to_string(s.index) + " given twice (\"" + by_index[s.index]->dir +
                      "\" and \"" + s.dir + "\")");
    by_index[s.index] = &s;
  }
  std::string missing;
  size_t n_missing = 0;
  for (size_t i = 0; i < count; ++i)
    if (!by_index[i] && n_missing++ < 20)
      missing += (missing.empty() ? "" : ", ") + std::to_string(i);
  RequireThat(n_missing == 0, "--in",
              std::to_string(n_missing) + " of " + std::to_string(count) +
                  " shards missing: " + missing + (n_missing > 20 ? ", ..." : ""));

  if (first.kind == kMonteCarloShardFormat) return MergeMonteCarlo(o, out, by_index);

  // The case and the grid, as the shards ran them.
  const std::string where0 = first.dir + "/" + kMapShardFile;
  const Json& prov = Key(first.j, "provenance", where0);
  const CaseConfig cfg = ParseConfig(Key(prov, "config", where0 + ".provenance"));
  const MapParams p = ReadMapParams(cfg);
  MapResult m;
  const Json& jaxes = Key(first.j, "axes", where0);
  RequireThat(jaxes.is_array(), where0 + ".axes", "expected an array");
  // Each axis from its CLI form, which rebuilds the same values (checked).
  for (size_t i = 0; i < jaxes.size(); ++i) {
    const std::string at = where0 + ".axes[" + std::to_string(i) + "]";
    const Json& spec = Key(jaxes[i], "spec", at);
    RequireThat(spec.is_string(), at + ".spec", "expected a string");
    m.axes.push_back(ParseAxisSpec(spec.get<std::string>()));
    RequireThat(ToJson(m.axes.back()) == jaxes[i], at, "does not rebuild from its spec");
  }
  m.controllers = ParseControllerList(ControllerNames(first.j, where0), where0 + " controllers");
  const size_t ncell = m.num_cells();
  m.outcomes.assign(m.controllers.size(), std::vector<CellOutcome>(ncell));
  m.cell_begin = 0;
  m.cell_end = ncell;
  size_t shard_runs = 0;
  for (const Shard* s : by_index) {
    const std::string where = s->dir + "/" + kMapShardFile;
    const Json& js = Key(s->j, "shard", where);
    const ShardRange r = ShardOf(ncell, s->index, count);
    RequireThat(Count(js, "num_cells", where + ".shard") == ncell &&
                    Count(js, "cell_begin", where + ".shard") == r.begin &&
                    Count(js, "cell_end", where + ".shard") == r.end,
                where + ".shard",
                "cells do not match shard " + std::to_string(s->index) + " of " +
                    std::to_string(count) + " of a " + std::to_string(ncell) + "-cell grid");
    const Json& outcomes = Key(s->j, "outcomes", where);
    for (size_t c = 0; c < m.controllers.size(); ++c) {
      const std::string name = Name(m.controllers[c]);
      const Json& cells = Key(outcomes, name.c_str(), where + ".outcomes");
      RequireThat(cells.is_array() && cells.size() == r.end - r.begin, where + ".outcomes." + name,
                  "expected " + std::to_string(r.end - r.begin) + " outcomes");
      for (size_t k = r.begin; k < r.end; ++k)
        m.outcomes[c][k] =
            CellOutcomeFromExactJson(cells[k - r.begin], where + ".outcomes." + name + "[" +
                                                             std::to_string(k - r.begin) + "]");
    }
    const Json& timing = Key(s->j, "timing", where);
    m.elapsed_s += Seconds(timing, "wall_time_s", where + ".timing");
    shard_runs += Count(timing, "runs", where + ".timing");
  }
  for (size_t c = 0; c < m.controllers.size(); ++c) {
    const std::string name = Name(m.controllers[c]);
    m.nominal.push_back(CellOutcomeFromExactJson(
        Key(Key(first.j, "nominal", where0), name.c_str(), where0 + ".nominal"),
        where0 + ".nominal." + name));
  }
  m.desired = CellOutcomeFromExactJson(Key(first.j, "desired", where0), where0 + ".desired");
  const Json& grid = Key(first.j, "grid", where0);
  const std::string grid_name = grid.is_string() ? grid.get<std::string>() : "";
  // The timing of a merged map: the shards' run time summed (their wall times may overlap),
  // the runs of the unsharded map, and what the shards ran (each runs the nominal cell and the
  // desired loop once more).
  const Json timing = {
      {"threads", Key(Key(first.j, "timing", where0), "threads", where0 + ".timing")},
      {"runs", ncell * m.controllers.size() + m.controllers.size() + 1},
      {"shards", count},
      {"shard_runs", shard_runs},
      {"merged", "wall_time_s is the sum over the shards"}};
  if (!o.f.quiet)
    std::cerr << "merge: " << count << " shards of a " << ncell << "-cell map, "
              << m.controllers.size() << " controllers\n";
  return WriteMapResults(
      out, cfg, p, m, grid_name, o.f.plot, timing,
      std::to_string(count) + (count == 1 ? " shard" : " shards") + ", time summed over them");
}

// Every file merge reads is input: a JSON value of the wrong type that the checks above did not
// name is still bad input (exit 2), never an internal error.
int RunMerge(const MergeOptions& o) {
  try {
    return RunMergeChecked(o);
  } catch (const nlohmann::json::exception& e) {
    throw ConfigError("--in", std::string("--in: a shard's file is malformed (") + e.what() + ")");
  }
}

}  // namespace

void RegisterMerge(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<MergeOptions>();
  CLI::App* sub = app.add_subcommand(
      "merge",
      "combine the shards of `map --shard I/N` or `montecarlo --shard I/N` into the unsharded "
      "result");
  sub->add_option("--in", o->in, "the shards' output directories (all N, any order)")
      ->required()
      ->type_name("DIR ...");
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  AddCommonFlags(sub, &o->f, true, "the map's figures, drawn from the merged outcomes",
                 "summary line of what is merged");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return RunMerge(*o); }); });
}

}  // namespace adaptune::cli
