#pragma once
#include <array>
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "adaptune/evaluators/pitch_criteria.h"
#include "adaptune/evaluators/step_metrics.h"
#include "adaptune/src/closed_loop.h"
#include "adaptune/src/config.h"
#include "adaptune/src/remote_batch.h"
#include "adaptune/src/simulator.h"

namespace adaptune {

/// One axis of a robust-performance grid (docs/model.md section 14): a plant parameter, the step
/// amplitude or the pitch break, and the values it takes.
///
/// Paths: plant.Za, plant.Zq, plant.Ma, plant.Mq, plant.Ze, plant.Me, plant.lambda (the true
/// plant's field of that name), plant.pitch_break (values 0 = off, 1 = on) and step.amplitude
/// (g, the map's step command). A range `{min, max, points}` gives `points` equally spaced
/// values with the end points exact and the inner points rounded to 12 significant digits of
/// max(|min|, |max|), so that each value prints short and reads back bit-identically (a cell's
/// `--set plant.Ma=-0.775` then reproduces it exactly). An explicit list is used as given.
struct MapAxis {
  std::string path;
  std::vector<double> values;  // strictly increasing, at least 2
  bool range = false;          // given as {min, max, points} (else an explicit list)
  double min = 0.0, max = 0.0;
  int points = 0;
  /// The CLI form: `plant.Ma=-1:0.5:21` or `plant.lambda=0.5,1`.
  std::string Spec() const;
};

/// The axis paths a map understands, in the order listed above.
const std::vector<std::string>& MapAxisPaths();

/// Builds a range axis. `label` names the field in errors (`--axis plant.Ma`,
/// `map.grids.lambda[0]`). @throws ConfigError for an unknown path, points < 2 or min >= max.
MapAxis RangeAxis(const std::string& path, double min, double max, int points,
                  const std::string& label);
/// Builds a list axis. @throws ConfigError for an unknown path, fewer than 2 values or values
/// that are not strictly increasing.
MapAxis ListAxis(const std::string& path, const std::vector<double>& values,
                 const std::string& label);

/// Parses the CLI form `PATH=MIN:MAX:N` or `PATH=v1,v2,...` (plant.pitch_break also takes
/// false/true). @throws ConfigError naming `--axis` and the parameter.
MapAxis ParseAxisSpec(const std::string& spec);

/// Reads `{"path": P, "min": a, "max": b, "points": n}` or `{"path": P, "values": [...]}`.
MapAxis ReadAxis(JsonReader r);
Json ToJson(const MapAxis& a);

/// The `map` section of the config (configs/README.md): the scenario and the grids are the
/// case's (docs/model.md section 14, configs/paper.json) and must all be given; only the resource
/// cap `max_cells` and `controllers` (every registered controller) have defaults.
struct MapParams {
  double step_time = 0.0;       // s, time of the step
  double step_amplitude = 0.0;  // g
  double after_step = 0.0;      // s, the run lasts step_time + after_step
  bool pitch_break = false;     // applied to the truth plant of every cell
  /// Default: every registered controller, in registry order.
  std::vector<ControllerKind> controllers = AllControllers();
  std::map<std::string, std::vector<MapAxis>> grids;  // named grids
  std::string default_grid;
  long max_cells = 100000;  // guard against an accidental huge N-D grid
  /// Optional `map.criterion`: a handling-qualities criterion (evaluators/hq_criteria.h, the
  /// hq_criteria section) evaluated on every cell besides the step's Table 5 level.
  std::optional<HqCriterion> criterion;

  double horizon() const { return step_time + after_step; }
};

/// Reads and validates `cfg.map` (path "map"). @throws ConfigError naming the field (a missing
/// key included).
MapParams ReadMapParams(const CaseConfig& cfg);
Json ToJson(const MapParams& p);

/// Parses `baseline,mrac,l1` (`desired` is rejected: it ignores the truth plant).
/// @throws ConfigError naming `field`.
std::vector<ControllerKind> ParseControllerList(const std::string& list,
                                                const std::string& field = "--controllers");

/// Checks a set of axes against the case: no path twice, every value admissible for its field
/// (e.g. plant.lambda > 0, plant.Me != 0, step.amplitude != 0, pitch_break 0 or 1), and the
/// product of the axis sizes at most max_cells. @throws ConfigError naming the axis (`label`
/// prefix, e.g. `--axis` or `map.grids.lambda`).
void ValidateAxes(const CaseConfig& cfg, const MapParams& p, const std::vector<MapAxis>& axes,
                  const std::string& label);

/// What one cell of the grid is: the truth plant (cfg.plant with map.pitch_break, then every
/// axis value set), the step amplitude, and how to re-run it alone:
///   adaptune simulate --config <resolved config> --controller K --command <command>
///                     --horizon <horizon> --set <overrides[0]> --set <overrides[1]> ...
struct MapCell {
  std::vector<double> coords;  // one value per axis
  PlantParams truth;
  double amplitude = 1.0;              // g
  std::vector<std::string> overrides;  // `--set` assignments, e.g. "plant.Ma=-0.775"
  std::string command;                 // `--command` form, e.g. "steps:1=1"
};

/// The cell at `coords` (empty axes and coords: the nominal cell, the case's own plant).
MapCell MakeCell(const CaseConfig& cfg, const MapParams& p, const std::vector<MapAxis>& axes,
                 const std::vector<double>& coords);

/// The case's own value of each axis (cfg.plant's field, map.step_amplitude, map.pitch_break
/// as 0/1): where the nominal cell sits on the grid (it need not be a grid point).
std::vector<double> NominalCoordinates(const CaseConfig& cfg, const MapParams& p,
                                       const std::vector<MapAxis>& axes);

/// The outcome of one controller on one cell.
struct CellOutcome {
  SimStatus status = SimStatus::kOk;
  double t_end = 0.0;  // s, last sample (the horizon unless diverged)
  StepMetrics metrics;
  int level = 4;  // 1, 2, 3, or 4 for worse than level 3 (always 4 when diverged)
  /// With map.criterion: that criterion on the cell (its own run: the chirp, or the pulse).
  std::optional<CriterionOutcome> criterion;
  std::string Brief() const;
};

/// Runs `kind` on `cell`: ClosedLoop(cfg, kind, cell.truth, cfg.input.tau) on a step of
/// cell.amplitude at p.step_time over p.horizon(), metrics from t = step_time, level by
/// cfg.levels. The controllers keep their nominal design (cfg.design, gains) untouched.
CellOutcome EvaluateCell(const CaseConfig& cfg, const MapParams& p, ControllerKind kind,
                         const MapCell& cell);

/// Runs `loop` (any truth plant and pure delay) on the map's step of `amplitude` at
/// p.step_time over p.horizon(): metrics from t = step_time, level by cfg.levels. What
/// EvaluateCell does once it has built its loop; the HQ delay margin uses it with a delay.
CellOutcome EvaluateStep(const CaseConfig& cfg, const MapParams& p, const ClosedLoop& loop,
                         double amplitude);
/// EvaluateStep(*cfgs[i], p, *loops[i], amplitude) of every i, the same outcomes bit for bit,
/// the runs as lanes of the batched kernel (SimulateBatch). @throws std::invalid_argument if the
/// cases differ in sim.dt or sim.divergence_nz.
std::vector<CellOutcome> EvaluateSteps(const std::vector<const CaseConfig*>& cfgs,
                                       const MapParams& p,
                                       const std::vector<const ClosedLoop*>& loops,
                                       double amplitude);

/// A cell where an adaptive controller's level is worse (larger) than the baseline's.
struct Regression {
  ControllerKind controller;
  size_t cell;
  int level, baseline_level;
};

/// The whole grid. Cells are numbered row-major, the last axis varying fastest.
struct MapResult {
  std::vector<MapAxis> axes;
  std::vector<ControllerKind> controllers;
  std::vector<std::vector<CellOutcome>> outcomes;  // [controller][cell]
  std::vector<CellOutcome> nominal;                // [controller], on MakeCell(cfg, p, {}, {})
  CellOutcome desired;                             // the desired loop on the same step
  double elapsed_s = 0.0;
  int threads = 0;  // as requested (0: oneTBB's default)
  /// The cells that were run ([0, num_cells()) unless MapOptions asked for a shard).
  size_t cell_begin = 0, cell_end = 0;

  size_t num_cells() const;
  std::vector<size_t> shape() const;
  /// Axis indices of cell `k`.
  std::vector<size_t> Index(size_t k) const;
  std::vector<double> Coordinates(size_t k) const;
  /// Cells at level 1, 2, 3 and worse than 3 for controller `c` (they sum to num_cells()).
  std::array<size_t, 4> LevelCounts(size_t c) const;
  size_t Diverged(size_t c) const;
  /// Index of `kind` in controllers, or -1.
  int Find(ControllerKind kind) const;
  /// Every (adaptive controller, cell) whose level is worse than the baseline's on that cell;
  /// empty if the baseline was not mapped.
  std::vector<Regression> WorseThanBaseline() const;
  std::string Brief() const;
};

/// Progress report: runs done and total. Called from worker threads, so it must be
/// thread-safe; calls may arrive out of order.
using MapProgress = std::function<void(size_t done, size_t total)>;

struct MapOptions {
  int threads = 0;  // 0: oneTBB's default, 1: a serial loop, N: a task arena of N threads
  MapProgress progress;
  /// Only the cells [cell_begin, cell_end) of the grid are run (a shard, ShardRange); the
  /// others keep a default CellOutcome that is not a result. The nominal cell and the desired
  /// loop are always run. The default is the whole grid.
  size_t cell_begin = 0;
  size_t cell_end = static_cast<size_t>(-1);
  /// When given, the grid's runs are evaluated there (MPI ranks; items MapRunner::Task, each
  /// evaluated by MapRunner::RunTask on the same map); the nominal cell and the desired loop
  /// run here.
  RemoteBatch remote;
};

/// Shard `index` of `count` of `n` items (cells, samples) by index: the contiguous range
/// [index * n / count, (index + 1) * n / count). The shards partition [0, n); a shard may be
/// empty when count > n.
struct ShardRange {
  size_t begin = 0, end = 0;
};
ShardRange ShardOf(size_t n, size_t index, size_t count);
/// Parses `I/N` (0 <= I < N, 1 <= N <= 100000). @throws ConfigError naming `field`.
std::pair<size_t, size_t> ParseShardSpec(const std::string& spec, const std::string& field);

/// The shared read-only inputs of a map's runs (sample times, the step commands, the map
/// criterion's sections), built once; the runs are thread-safe. @throws ConfigError from
/// ValidateAxes, or for an invalid hq_criteria/frf section when map.criterion is set.
class MapRunner {
 public:
  MapRunner(const CaseConfig& cfg, const MapParams& p, const std::vector<MapAxis>& axes,
            const std::vector<ControllerKind>& controllers);
  size_t num_cells() const;
  /// `kind` on `cell` (EvaluateCell, and map.criterion when set).
  CellOutcome Run(ControllerKind kind, const MapCell& cell) const;
  /// controllers[controller] on grid cell k.
  CellOutcome RunCell(size_t controller, size_t k) const;
  /// controllers[controller] on grid cells k_begin..k_end-1, their step runs in the lanes of
  /// the batched kernel (SimulateBatch): each outcome is RunCell's, bit for bit.
  std::vector<CellOutcome> RunCells(size_t controller, size_t k_begin, size_t k_end) const;
  /// A grid run as a work item, and its evaluation (the outcome as ToExactJson text).
  static std::string Task(size_t controller, size_t k);
  std::string RunTask(const std::string& task) const;

 private:
  struct State;  // the inputs and what is built from them (robust_map.cc)
  /// map.criterion's outcome of `kind` on `cell` into out->criterion (when set).
  void AddCriterion(ControllerKind kind, const MapCell& cell, CellOutcome* out) const;
  std::shared_ptr<const State> s_;
};

/// Evaluates every controller on every cell (and the nominal cell, and the desired loop) in
/// parallel with oneTBB. Each run is independent and writes only its own slot, so the result
/// is bit-identical whatever the thread count. @throws ConfigError from ValidateAxes.
MapResult EvaluateMap(const CaseConfig& cfg, const MapParams& p, const std::vector<MapAxis>& axes,
                      const std::vector<ControllerKind>& controllers,
                      const MapOptions& options = {});

/// Outcome as JSON: status, metrics (null when never reached), level.
Json ToJson(const CellOutcome& c);

/// Every field of an outcome, losslessly (the doubles as JSON numbers of 17 significant digits,
/// which read back to the same bits; non-finite values as the strings "inf", "-inf", "nan"):
/// what a map shard stores so that merged shards give the unsharded result bit for bit.
Json ToExactJson(const CellOutcome& c);
/// The inverse of ToExactJson. @throws ConfigError naming `where` and the key on a malformed
/// record.
CellOutcome CellOutcomeFromExactJson(const Json& j, const std::string& where);

}  // namespace adaptune
