// The Python extension module adaptune._adaptune: the library functions behind the CLI's
// subcommands, bound with pybind11. The public API, its docstrings and the argument handling
// that is easier in Python (paths or Config objects, dict overrides) live in adaptune/__init__.py;
// this file keeps to one rule: the same library calls as the subcommand of the same name, so
// that a Python result and the CLI's files hold the same numbers.
//
// Long work (simulations, margin searches, tunings, maps) runs with the GIL released; the
// tuner's progress callback takes it back for the Python callback only.
#include <oneapi/tbb/task_arena.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "adaptune/evaluators/analytic_margins.h"
#include "adaptune/evaluators/robust_map.h"
#include "adaptune/evaluators/step_metrics.h"
#include "adaptune/evaluators/time_delay_margin.h"
#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/report/output.h"
#include "adaptune/src/config.h"
#include "adaptune/src/config_error.h"
#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/simulator.h"
#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/tune.h"
#include "adaptune/version.h"

namespace py = pybind11;

namespace adaptune::python {
namespace {

// A validated case and where it came from. Immutable: overrides make a new one.
struct Config {
  std::shared_ptr<const CaseConfig> cfg;
  std::string source;  // the file it was read from, or "<json>"
  std::vector<std::string> overrides;
};

// JSON -> Python: objects to dicts (key order kept), arrays to lists, numbers exactly.
py::object ToPython(const Json& j) {
  switch (j.type()) {
    case Json::value_t::null:
      return py::none();
    case Json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case Json::value_t::number_integer:
      return py::int_(j.get<std::int64_t>());
    case Json::value_t::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case Json::value_t::number_float:
      return py::float_(j.get<double>());
    case Json::value_t::string:
      return py::str(j.get<std::string>());
    case Json::value_t::array: {
      py::list l;
      for (const auto& v : j) l.append(ToPython(v));
      return l;
    }
    case Json::value_t::object: {
      py::dict d;
      for (const auto& [k, v] : j.items()) d[py::str(k)] = ToPython(v);
      return d;
    }
    default:
      return py::none();
  }
}

py::array_t<double> Array(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

// Runs `f` in a task arena of `threads` (0: oneTBB's default), as the CLI's --threads does.
template <class F>
auto InArena(int threads, F&& f) {
  if (threads < 0)
    throw ConfigError("threads", "threads = " + std::to_string(threads) +
                                     " violates threads >= 0 (0: all cores)");
  oneapi::tbb::task_arena arena(threads > 0 ? threads
                                            : oneapi::tbb::this_task_arena::max_concurrency());
  return arena.execute(std::forward<F>(f));
}

Config Load(const std::string& path, const std::vector<std::string>& overrides) {
  py::gil_scoped_release release;
  return {std::make_shared<const CaseConfig>(LoadConfig(path, overrides)), path, overrides};
}

Config WithOverrides(const Config& c, const std::vector<std::string>& overrides) {
  py::gil_scoped_release release;
  Json j = c.cfg->resolved;
  for (const auto& s : overrides) ApplyOverride(&j, s);
  std::vector<std::string> all = c.overrides;
  all.insert(all.end(), overrides.begin(), overrides.end());
  return {std::make_shared<const CaseConfig>(ParseConfig(j)), c.source, all};
}

Config FromJsonText(const std::string& text) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::parse_error& e) {
    throw ConfigError("<json>", std::string("config JSON does not parse: ") + e.what());
  }
  return {std::make_shared<const CaseConfig>(ParseConfig(j)), "<json>", {}};
}

py::list ControllerList() {
  py::list l;
  for (const ControllerInfo& c : Controllers()) {
    py::dict d;
    d["name"] = c.name;
    d["description"] = c.description;
    d["section"] = c.section;
    d["adaptive"] = c.adaptive;
    d["tunable"] = c.tunable();
    l.append(d);
  }
  return l;
}

// adaptune simulate: the same command, horizon and checks (app/cmd_simulate.cc); the columns of
// timeseries.csv as arrays, and summary.json's entries.
py::tuple Simulate(const Config& c, const std::string& controller, const std::string& command_arg,
                   std::optional<double> horizon_arg, int every) {
  const CaseConfig& cfg = *c.cfg;
  const ControllerKind kind = ParseController(controller, "controller");
  const CommandSpec command =
      command_arg.empty() ? cfg.command : ParseCommandArgument(command_arg, cfg.chirp);
  double horizon = cfg.sim.horizon;
  if (horizon_arg) horizon = *horizon_arg;
  if (command_arg == "chirp" && !horizon_arg) horizon = cfg.chirp.start + cfg.chirp.duration + 5.0;
  cfg.sim.CheckHorizon(horizon, horizon_arg              ? "horizon"
                                : command_arg == "chirp" ? "chirp.start + chirp.duration + 5 s"
                                                         : "sim.horizon");
  Require(every >= 1, "every", every, "every >= 1");
  SimulationResult run;
  DesiredResponse des;
  CostTerms cost;
  {
    py::gil_scoped_release release;
    const std::vector<double> r = command.Sample(cfg.sim.dt, StepsFor(horizon, cfg.sim.dt));
    des = ComputeDesired(cfg, r);
    const ClosedLoop loop(cfg, kind);
    run = Simulate(loop, r, OptionsFor(cfg, Record::kAll));
    if (!des.diverged) cost = TrackingCost(run, des, cfg.cost);
  }
  const Trajectory& tr = run.traj;
  const std::pair<const char*, const std::vector<double>*> columns[] = {
      {"t", &tr.t},
      {"r", &tr.r},
      {"nz", &tr.nz},
      {"q", &tr.q},
      {"alpha", &tr.alpha},
      {"eta", &tr.eta},
      {"eta_rate", &tr.eta_rate},
      {"u_cmd", &tr.u_cmd},
      {"eta_hat", &tr.eta_hat},
      {"nz_m", &tr.nz_m},
      {"q_m", &tr.q_m},
      {"nz_des", &des.nz},
      {"q_des", &des.q},
      {"lambda_hat", &tr.lambda_hat},
      {"theta_nz", &tr.theta_nz},
      {"theta_q", &tr.theta_q},
      {"theta_eI", &tr.theta_eI}};
  py::dict arrays;
  const size_t n = tr.size();
  const size_t rows = n == 0 ? 0 : (n - 1) / every + 1;
  for (const auto& [name, v] : columns) {
    py::array_t<double> a(static_cast<py::ssize_t>(rows));
    double* p = a.mutable_data();
    for (size_t i = 0, k = 0; i < n; i += every, ++k) p[k] = (*v)[i];
    arrays[name] = a;
  }
  const Json summary = SimulationSummary(cfg, kind, command, horizon, run, des, cost);
  return py::make_tuple(arrays, ToPython(summary));
}

// adaptune cost (app/cmd_cost.cc): TuningCost on the case's tuning command and horizon.
py::object Cost(const Config& c, const std::string& controller) {
  const ControllerKind kind = ParseController(controller, "controller");
  Json j;
  {
    py::gil_scoped_release release;
    j = ToJson(TuningCost(*c.cfg, kind));
  }
  j["controller"] = Name(kind);
  j["horizon_s"] = c.cfg->sim.horizon;
  return ToPython(j);
}

py::dict VerdictArrays(const std::vector<DelayVerdict>& tried) {
  std::vector<double> tau, first, last;
  py::array_t<bool> stable(static_cast<py::ssize_t>(tried.size())),
      diverged(static_cast<py::ssize_t>(tried.size()));
  for (size_t i = 0; i < tried.size(); ++i) {
    tau.push_back(tried[i].tau);
    first.push_back(tried[i].peak_first);
    last.push_back(tried[i].peak_last);
    stable.mutable_data()[i] = tried[i].stable;
    diverged.mutable_data()[i] = tried[i].diverged;
  }
  py::dict d;
  d["tau_s"] = Array(tau);
  d["stable"] = stable;
  d["diverged"] = diverged;
  d["peak_first_g"] = Array(first);
  d["peak_last_g"] = Array(last);
  return d;
}

// adaptune tdm (app/cmd_tdm.cc): the full search, or with `required` the tuner's check.
py::object TimeDelay(const Config& c, const std::string& controller, std::optional<double> required,
                     int threads) {
  const CaseConfig& cfg = *c.cfg;
  const ControllerKind kind = ParseController(controller, "controller");
  if (required)
    Require(std::isfinite(*required) && *required >= 0.0 && *required <= cfg.tdm.max_delay,
            "required", *required,
            "0 <= required <= tdm.max_delay = " + FormatNumber(cfg.tdm.max_delay));
  Json j;
  std::vector<DelayVerdict> tried;
  {
    py::gil_scoped_release release;
    if (required) {
      const TdmCheck r = InArena(threads, [&] { return CheckDelayMargin(cfg, kind, *required); });
      j = ToJson(r);
      j["margin_s"] = r.margin_s;
      tried = r.tried;
    } else {
      const TdmResult r = InArena(threads, [&] { return TimeDelayMargin(cfg, kind); });
      j = ToJson(r);
      // The number; time_delay_margin_s is tdm.json's form (">= 2" when at_least).
      j["margin_s"] = r.margin_s;
      tried = r.tried;
    }
  }
  j["controller"] = Name(kind);
  py::dict d = ToPython(j);
  d["tried"] = VerdictArrays(tried);
  return d;
}

py::object HqDelay(const Config& c, const std::string& controller, int threads) {
  const ControllerKind kind = ParseController(controller, "controller");
  Json j;
  {
    py::gil_scoped_release release;
    const HqDelayMargin h = InArena(threads, [&] { return HqDelayMargins(*c.cfg, kind); });
    j = ToJson(h);
    j["margin_s"] = h.MarginJson();
  }
  j["controller"] = Name(kind);
  return ToPython(j);
}

// adaptune margins (app/cmd_margins.cc) with python-control's stability_margins names first.
py::dict Margins(const Config& c, const std::string& controller, double omega_min, double omega_max,
                 int points_per_decade) {
  const ControllerKind kind = ParseController(controller, "controller");
  Require(omega_min > 0.0, "omega_min", omega_min, "omega_min > 0");
  Require(omega_max > omega_min, "omega_max", omega_max,
          "omega_max > omega_min = " + FormatNumber(omega_min));
  Require(points_per_decade >= 10, "points_per_decade", points_per_decade,
          "points_per_decade >= 10");
  MarginOptions grid;
  grid.omega_min = omega_min;
  grid.omega_max = omega_max;
  grid.points_per_decade = points_per_decade;
  const StateSpace loop = BrokenLoop(*c.cfg, kind, "controller");
  LoopMargins m;
  {
    py::gil_scoped_release release;
    m = ComputeMargins(loop, grid);
  }
  py::dict d;
  d["gm"] = std::pow(10.0, m.gain_margin_db / 20.0);  // a ratio, +inf without phase crossover
  d["pm"] = m.phase_margin_deg;
  d["sm"] = m.stability_margin;
  d["wpc"] = m.phase_crossover_rad_s;
  d["wgc"] = m.crossover_rad_s;
  d["wms"] = m.stability_margin_rad_s;
  d["gm_db"] = m.gain_margin_db;
  d["dm"] = m.time_delay_margin_s;
  d["wdm"] = m.delay_crossover_rad_s;
  d["closed_loop_stable"] = m.closed_loop_stable;
  d["controller"] = Name(kind);
  Json j = ToJson(m);
  d["gain_crossovers"] = ToPython(j["gain_crossovers"]);
  d["phase_crossovers"] = ToPython(j["phase_crossovers"]);
  d["closed_loop_poles"] = ToPython(j["closed_loop_poles"]);
  d["warnings"] = m.warnings;
  return d;
}

py::tuple Broken(const Config& c, const std::string& controller) {
  const StateSpace s = BrokenLoop(*c.cfg, ParseController(controller, "controller"), "controller");
  auto mat = [](const Eigen::MatrixXd& m) {
    py::array_t<double> a({m.rows(), m.cols()});
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      for (Eigen::Index k = 0; k < m.cols(); ++k) a.mutable_at(i, k) = m(i, k);
    return a;
  };
  return py::make_tuple(mat(s.A), mat(s.B), mat(s.C), mat(s.D));
}

py::dict StepInfoOf(const std::vector<double>& t, const std::vector<double>& y, double yfinal,
                    double threshold, double lo, double hi) {
  const StepInfo s = ComputeStepInfo(t, y, yfinal, threshold, lo, hi);
  py::dict d;
  d["RiseTime"] = s.rise_time;
  d["SettlingTime"] = s.settling_time;
  d["SettlingMin"] = s.settling_min;
  d["SettlingMax"] = s.settling_max;
  d["Overshoot"] = s.overshoot;
  d["Undershoot"] = s.undershoot;
  d["Peak"] = s.peak;
  d["PeakTime"] = s.peak_time;
  d["SteadyStateValue"] = s.steady_state_value;
  return d;
}

py::dict LogRow(const tuner::GenerationLog& g, int planned) {
  const tuner::FitnessValue& f = g.best.f;
  auto extra = [&](int i) {
    return f.extras.size() > static_cast<size_t>(i) ? f.extras[i] : std::nan("");
  };
  py::dict d;
  d["generation"] = g.generation;
  d["planned_generations"] = planned;
  d["evaluations"] = g.evaluations;
  d["best_J"] = f.J;
  d["best_violation_s"] = f.violation;
  d["best_feasible"] = f.feasible();
  d["best_constraint_margin_s"] = extra(tuner::TuningProblem::kMargin);
  d["best_genes"] = g.best.x;
  d["feasible_fraction"] = g.feasible_fraction;
  d["stall"] = g.stall;
  return d;
}

// adaptune tune (app/cmd_tune.cc): the search in an arena of `threads`, then the summary (the
// verification, the reported best's margins). The callback gets one dict per generation; a true
// return value, StopIteration, or any exception ends the run (the exception is re-raised).
py::object Tune(const Config& c, const std::string& controller,
                const std::vector<std::string>& tuner_sets, int threads, py::object progress) {
  Config tc = tuner_sets.empty() ? c : WithOverrides(c, tuner_sets);
  const CaseConfig& cfg = *tc.cfg;
  const ControllerKind kind = ParseController(controller, "controller");
  std::string tunable;
  for (ControllerKind k : TunableControllers())
    tunable += (tunable.empty() ? "" : ", ") + std::string(Name(k));
  RequireThat(Info(kind).tunable(), "controller",
              "controller = \"" + controller + "\" violates controller in {" + tunable + "}");
  if (threads < 0)
    throw ConfigError("threads", "threads = " + std::to_string(threads) + " violates threads >= 0");
  const int n = threads > 0 ? threads : oneapi::tbb::this_task_arena::max_concurrency();
  std::optional<py::error_already_set> raised;
  bool stopped_by_callback = false;
  Json result, history_csv, tuned;
  double search_s = 0.0, wall_s = 0.0;
  {
    py::gil_scoped_release release;
    const auto t0 = std::chrono::steady_clock::now();
    const tuner::Tuning tuning(cfg, kind, n);
    const int planned = tuning.PlannedGenerations();
    // Every generation: the Python callback (if any) and Python's pending signals (Ctrl-C).
    auto on_generation = [&](const std::vector<tuner::GenerationLog>& log, const tuner::GaState*) {
      py::gil_scoped_acquire acquire;
      try {
        if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        if (!progress.is_none()) {
          const py::object r = progress(LogRow(log.back(), planned));
          if (py::bool_(r)) {
            stopped_by_callback = true;
            throw tuner::StopTuning{};
          }
        }
      } catch (py::error_already_set& e) {
        if (e.matches(PyExc_StopIteration)) {
          stopped_by_callback = true;
        } else {
          raised = std::move(e);
        }
        throw tuner::StopTuning{};
      }
    };
    oneapi::tbb::task_arena arena(n);
    const tuner::TuneOutcome out = arena.execute([&] { return tuning.Run({}, on_generation); });
    search_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!raised) {
      const tuner::TuneSummary summary = arena.execute([&] { return tuning.Summarise(out); });
      result = tuning.Result(out, summary);
      tuned = tuning.TunedConfig(summary.best);
      history_csv = tuning.HistoryCsv(out.log);
    }
    wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (raised) throw std::move(*raised);
  py::dict d = ToPython(result);
  d["controller"] = Name(kind);
  d["stopped_by_callback"] = stopped_by_callback;
  d["history_csv"] = history_csv.get<std::string>();
  d["timing"] = ToPython(Json{{"wall_s", wall_s}, {"search_s", search_s}, {"threads", n}});
  d["tuned_config"] =
      Config{std::make_shared<const CaseConfig>(ParseConfig(tuned)), tc.source, tc.overrides};
  return d;
}

// adaptune map (app/cmd_map.cc): a named grid of map.grids, or axes in the CLI's form.
py::dict Map(const Config& c, std::optional<std::vector<std::string>> controllers_arg,
             const std::string& grid, const std::vector<std::string>& axis_specs, int threads) {
  const CaseConfig& cfg = *c.cfg;
  const MapParams p = ReadMapParams(cfg);
  std::vector<ControllerKind> controllers = p.controllers;
  if (controllers_arg) {
    std::string list;
    for (const auto& s : *controllers_arg) list += (list.empty() ? "" : ",") + s;
    controllers = ParseControllerList(list, "controllers");
  }
  RequireThat(axis_specs.empty() || grid.empty(), "grid", "cannot be combined with axes");
  std::vector<MapAxis> axes;
  std::string grid_name;
  if (!axis_specs.empty()) {
    for (const auto& s : axis_specs) axes.push_back(ParseAxisSpec(s));
    ValidateAxes(cfg, p, axes, "axes");
  } else {
    grid_name = grid.empty() ? p.default_grid : grid;
    std::string names;
    for (const auto& [name, g] : p.grids) names += (names.empty() ? "" : ", ") + name;
    RequireThat(p.grids.count(grid_name) == 1, "grid",
                "\"" + grid_name + "\" is not a grid of map.grids (" + names + ")");
    axes = p.grids.at(grid_name);
  }
  if (threads < 0)
    throw ConfigError("threads", "threads = " + std::to_string(threads) + " violates threads >= 0");
  MapResult m;
  {
    py::gil_scoped_release release;
    MapOptions mo;
    mo.threads = threads;
    m = EvaluateMap(cfg, p, axes, controllers, mo);
  }
  std::vector<py::ssize_t> shape;
  for (size_t s : m.shape()) shape.push_back(static_cast<py::ssize_t>(s));
  py::list jaxes;
  for (const MapAxis& a : m.axes) {
    py::dict ax;
    ax["path"] = a.path;
    ax["values"] = Array(a.values);
    jaxes.append(ax);
  }
  auto outcome = [&](const CellOutcome& o) {
    py::dict d = ToPython(ToJson(o));
    return d;
  };
  py::dict per;
  for (size_t k = 0; k < m.controllers.size(); ++k) {
    py::array_t<int> level(shape);
    py::array_t<bool> diverged(shape);
    py::array_t<double> os(shape), r80(shape), s5(shape), s1(shape);
    for (size_t i = 0; i < m.num_cells(); ++i) {
      const CellOutcome& o = m.outcomes[k][i];
      level.mutable_data()[i] = o.level;
      diverged.mutable_data()[i] = o.status == SimStatus::kDiverged;
      os.mutable_data()[i] = 100.0 * o.metrics.overshoot;  // map.csv's overshoot_pct
      r80.mutable_data()[i] = o.metrics.rise80_s;
      s5.mutable_data()[i] = o.metrics.settle5_s;
      s1.mutable_data()[i] = o.metrics.settle1_s;
    }
    const auto counts = m.LevelCounts(k);
    py::dict d;
    d["level"] = level;
    d["diverged"] = diverged;
    d["overshoot_pct"] = os;
    d["rise80_s"] = r80;
    d["settle5_s"] = s5;
    d["settle1_s"] = s1;
    d["level_counts"] = std::vector<size_t>(counts.begin(), counts.end());
    d["nominal"] = outcome(m.nominal[k]);
    per[Name(m.controllers[k])] = d;
  }
  py::dict d;
  d["grid"] = grid_name.empty() ? py::object(py::none()) : py::object(py::str(grid_name));
  d["axes"] = jaxes;
  d["shape"] = shape;
  d["controllers"] = per;
  d["desired"] = outcome(m.desired);
  d["scenario"] = ToPython(Json{{"step_time_s", p.step_time},
                                {"step_amplitude_g", p.step_amplitude},
                                {"horizon_s", p.horizon()},
                                {"pitch_break", p.pitch_break}});
  d["elapsed_s"] = m.elapsed_s;
  return d;
}

}  // namespace
}  // namespace adaptune::python

PYBIND11_MODULE(_adaptune, m) {
  using namespace adaptune;
  using namespace adaptune::python;
  m.doc() = "adaptune's C++ library (the public API is the adaptune package)";
  m.attr("__version__") = kVersion;
  m.attr("__git_commit__") = kGitCommit;

  // ConfigError -> adaptune.ConfigError (a ValueError) with the offending field in `.path`.
  static py::exception<ConfigError> config_error(m, "ConfigError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ConfigError& e) {
      py::object err = py::reinterpret_borrow<py::object>(config_error)(e.what());
      err.attr("path") = e.path();
      PyErr_SetObject(config_error.ptr(), err.ptr());
    }
  });

  py::class_<Config>(m, "Config")
      .def_property_readonly("source", [](const Config& c) { return c.source; })
      .def_property_readonly("overrides", [](const Config& c) { return c.overrides; })
      .def_property_readonly("json", [](const Config& c) { return ToPython(c.cfg->resolved); })
      .def("to_json_text", [](const Config& c) { return c.cfg->resolved.dump(2); })
      .def("with_overrides", &adaptune::python::WithOverrides, py::arg("overrides"))
      .def("__repr__", [](const Config& c) {
        std::string s = "adaptune.Config(source=" + py::repr(py::str(c.source)).cast<std::string>();
        if (!c.overrides.empty())
          s += ", overrides=" + py::repr(py::cast(c.overrides)).cast<std::string>();
        return s + ")";
      });

  m.def("load_config", &adaptune::python::Load, py::arg("path"), py::arg("overrides"));
  m.def("config_from_json", &adaptune::python::FromJsonText, py::arg("text"));
  m.def("controllers", &adaptune::python::ControllerList);
  m.def("simulate", &adaptune::python::Simulate, py::arg("config"), py::arg("controller"),
        py::arg("command"), py::arg("horizon"), py::arg("every"));
  m.def("cost", &adaptune::python::Cost, py::arg("config"), py::arg("controller"));
  m.def("time_delay_margin", &adaptune::python::TimeDelay, py::arg("config"), py::arg("controller"),
        py::arg("required"), py::arg("threads"));
  m.def("hq_delay_margin", &adaptune::python::HqDelay, py::arg("config"), py::arg("controller"),
        py::arg("threads"));
  m.def("margins", &adaptune::python::Margins, py::arg("config"), py::arg("controller"),
        py::arg("omega_min"), py::arg("omega_max"), py::arg("points_per_decade"));
  m.def("broken_loop", &adaptune::python::Broken, py::arg("config"), py::arg("controller"));
  m.def("step_info", &adaptune::python::StepInfoOf, py::arg("t"), py::arg("y"), py::arg("yfinal"),
        py::arg("settling_time_threshold"), py::arg("rise_time_low"), py::arg("rise_time_high"));
  m.def("tune", &adaptune::python::Tune, py::arg("config"), py::arg("controller"),
        py::arg("tuner_overrides"), py::arg("threads"), py::arg("progress"));
  m.def("map", &adaptune::python::Map, py::arg("config"), py::arg("controllers"), py::arg("grid"),
        py::arg("axes"), py::arg("threads"));
}
