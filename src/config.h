#pragma once
#include <any>
#include <array>
#include <string>
#include <vector>

#include "adaptune/src/adaptive.h"
#include "adaptune/src/baseline.h"
#include "adaptune/src/command.h"
#include "adaptune/src/input_channel.h"
#include "adaptune/src/json_reader.h"
#include "adaptune/src/plant.h"

namespace adaptune {

/// Fixed-step RK4 settings (docs/model.md section 9).
struct SimParams {
  double dt = 1e-3;             // s
  double horizon = 25.0;        // s, the tuning scenario's length
  double divergence_nz = 50.0;  // g; |nz| above this ends a run as diverged
  /// Resource cap: the most integration steps of one run (optional key sim.max_steps).
  long max_steps = 10'000'000;

  /// @throws ConfigError(field) unless `horizon` (s) is finite, positive, at least 10 dt and at
  /// most max_steps steps of dt; the message names the cap and how to raise it.
  void CheckHorizon(double horizon, const std::string& field) const;
};

/// Tracking-cost weights (docs/model.md section 11).
struct CostParams {
  double w_inf = 1.0;
  double w_2 = 1.0;
  double w_u = 1.0;
  double diverged_penalty = 1e6;  // J = penalty (2 - t_end/T): 2x at t = 0, 1x at the horizon
};

/// Table 5 bounds of one handling-quality level (strict inequalities).
struct LevelBound {
  double overshoot;  // fraction
  double rise80_s;
  double settle5_s;
  double settle1_s;
};

/// A time window [begin, end) of a run, in s. The last sample of a run (t = horizon) belongs
/// to a window that ends at the horizon, so that adjacent windows share no sample.
struct TimeWindow {
  double begin = 0.0;  // s
  double end = 0.0;    // s
};

/// Time-delay margin search (docs/model.md section 12, version 2). A delayed run of the tuning
/// command is stable iff it did not diverge and the peak |nz| over last_window is below
/// quiet_g or no larger than the peak over first_window. Version 1 is horizon 36,
/// first_window [16, 26], last_window [26, 36], scan_step 0.05.
struct TdmParams {
  double horizon = 60.0;                // s
  TimeWindow first_window{20.0, 30.0};  // s, after the command's transient
  TimeWindow last_window{50.0, 60.0};   // s, 30 s later
  double quiet_g = 1e-3;                // g, a last window below this is stable
  double scan_step = 0.01;              // s
  double resolution = 0.002;            // s, bisection stops at this width
  double max_delay = 2.0;               // s, margins beyond are reported as ">= max_delay"
  double required = 0.3;                // s, the tuning constraint
  bool pitch_break = false;             // plant for the margin: nominal, no pitch break
  double hq_grid = 0.01;                // s, delay grid of the handling-qualities margin
};

/// The settings of the paper's three equivalence checks (docs/model.md section 8): adaptation
/// gains that make the laws clearly active, as the checks need.
struct EquivalenceParams {
  Eigen::Vector3d gamma{2e-6, 1e-6, 1e-6};  // diag(Gamma) of L1 (and of MRAC behind the filter)
  double gamma_lambda_forms = 0.5;          // 8.1: predictor vs hedged form
  double gamma_lambda_unknown = 50.0;       // 8.3: unknown control effectiveness
  double plant_lambda = 0.5;                // 8.3: the true control effectiveness
};

/// The whole resolved case. Every number of the paper case lives in configs/paper.json; this
/// struct is its validated image. Sections owned by other subcommands (tuner, map, frf,
/// report) are kept as JSON and validated where they are used.
struct CaseConfig {
  PlantParams plant;               // the true aircraft
  ShortPeriodCoefficients design;  // the controllers' nominal model (A_M, P, desired loop)
  InputChannelParams input;
  BaselineParams baseline;
  Eigen::Matrix3d Q0 = Eigen::Matrix3d::Identity();
  /// The parsed config section of every registered controller, by registry index (std::any
  /// of that controller's Params; empty for a controller without a section). Read them with
  /// ParamsOf<C>(cfg) (src/controllers/registry.h).
  std::vector<std::any> controllers;
  ProjectionParams projection;
  SimParams sim;
  CommandSpec command;  // the tuning command
  ChirpParams chirp;
  CostParams cost;
  std::array<LevelBound, 3> levels{{{0.10, 4, 6, 10}, {0.20, 6, 8, 12}, {0.30, 8, 10, 14}}};
  TdmParams tdm;
  EquivalenceParams equivalence;
  Json tuner = Json::object();
  Json map = Json::object();
  Json frf = Json::object();
  Json report = Json::object();
  // Optional (the pareto subcommand requires it).
  Json pareto = Json::object();
  Json hq_criteria = Json::object();  // optional section (evaluators/hq_criteria.h); {} if absent
  Json montecarlo = Json::object();   // optional section (evaluators/monte_carlo.h); {} if absent
  Json resolved;                      // the JSON this was parsed from, after every override
};

/// Validates `j` and builds the case. @throws ConfigError naming the JSON path.
CaseConfig ParseConfig(const Json& j);

/// Applies `PATH=JSON` overrides (dotted paths, `a.b[2]` for array elements). The path must
/// exist but for its last key, which may be new in an existing object (an optional key; the
/// section's reader refuses an unknown one); a value that is not JSON is taken as a string.
/// @throws ConfigError naming the path.
void ApplyOverride(Json* j, const std::string& assignment);
/// Sets the value at a dotted path (which must exist). @throws ConfigError.
void SetPath(Json* j, const std::string& dotted, const Json& value);
/// The value at a dotted path. @throws ConfigError if it does not exist.
const Json& GetPath(const Json& j, const std::string& dotted);

/// Reads a JSON file. @throws ConfigError with the file name and parser message.
Json ReadJsonFile(const std::string& path);

/// ReadJsonFile + overrides + ParseConfig.
CaseConfig LoadConfig(const std::string& path, const std::vector<std::string>& overrides = {});

/// Serialises the parsed case (not just the input JSON) for results files.
Json ToJson(const CaseConfig& c);

}  // namespace adaptune
