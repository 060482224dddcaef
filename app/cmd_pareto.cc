// adaptune pareto: multi-objective tuning (NSGA-II) of the tracking cost J against the
// time-delay margin (and optionally the level-2 HQ delay margin), one front per controller,
// parallel, deterministic and resumable.
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/pareto.h"
#include "adaptune/tuner/tune.h"
#include "app/common.h"
#include "app/mpi.h"

namespace adaptune::cli {
namespace {

namespace fs = std::filesystem;
using tuner::Genes;
using tuner::MoIndividual;
using tuner::Nsga2State;
using tuner::ObjectiveKind;
using tuner::ParetoOptions;
using tuner::ParetoProblem;

// Flags that set `pareto.<key>` (parsed as JSON, so validation names the config field).
struct ParetoFlag {
  const char* flag;
  const char* key;
  const char* help;
  bool allowed_on_resume;
};
constexpr ParetoFlag kParetoFlags[] = {
    {"--seed", "seed", "master seed of every random draw", false},
    {"--population", "population", "population size (>= 4)", false},
    {"--max-generations", "max_generations", "generations after the initial population", true},
    {"--max-margin", "max_margin_s", "s, cap of the margin objectives", false},
    {"--screen-scan-step", "screen_scan_step",
     "s, scan step of the margin searches during the search (the final population is verified "
     "on tdm.scan_step)",
     false},
};
constexpr int kNumParetoFlags = sizeof(kParetoFlags) / sizeof(kParetoFlags[0]);

struct ParetoCliOptions {
  CaseOptions c;
  std::string controller = "mrac";
  std::string controllers;
  std::string out;
  std::string resume;
  std::vector<std::string> tuned;
  int threads = 0;
  CommonFlags f;
  std::string values[kNumParetoFlags];
  CLI::App* sub = nullptr;
};

// The constrained optimum of `tune` for one controller (its result.json).
struct TunedPoint {
  double J = 0.0;
  double margin_s = 0.0;
  bool margin_at_least = false;
  long evaluations = 0;
  std::string file;
};

std::map<ControllerKind, TunedPoint> ReadTuned(const std::vector<std::string>& specs) {
  std::map<ControllerKind, TunedPoint> out;
  for (const std::string& spec : specs) {
    const auto eq = spec.find('=');
    RequireThat(eq != std::string::npos && eq > 0, "--tuned",
                "\"" + spec + "\" is not CONTROLLER=PATH (PATH: tune's result.json or its DIR)");
    const ControllerKind k = ParseController(spec.substr(0, eq), "--tuned");
    std::string path = spec.substr(eq + 1);
    if (fs::is_directory(path)) path = (fs::path(path) / "result.json").string();
    const Json j = ParseJsonStrict(ReadInputFile(path, "--tuned"), "--tuned", path);
    RequireThat(j.is_object() && j.contains("controller") && j.contains("best") &&
                    j["best"].is_object() && j["best"].contains("J") &&
                    j["best"]["J"].is_number() && j["best"].contains("time_delay_margin_s"),
                "--tuned", path + " is not a result.json of adaptune tune");
    RequireThat(j.contains("format") && j["format"] == formats::kTuneResult, "--tuned",
                path + " has format " + (j.contains("format") ? j["format"].dump() : "(none)") +
                    ", not " + formats::kTuneResult);
    RequireThat(j["controller"] == Name(k), "--tuned",
                path + " is the result of " + j["controller"].dump() + ", not " + Name(k));
    TunedPoint t;
    t.J = j["best"]["J"].get<double>();
    if (j.contains("evaluations") && j["evaluations"].is_number_integer())
      t.evaluations = j["evaluations"].get<long>();
    t.file = path;
    const Json& m = j["best"]["time_delay_margin_s"];
    if (m.is_number()) {
      t.margin_s = m.get<double>();
    } else {
      RequireThat(m.is_string() && m.get<std::string>().rfind(">= ", 0) == 0, "--tuned",
                  path + ": best.time_delay_margin_s is neither a number nor \">= x\"");
      try {
        t.margin_s = std::stod(m.get<std::string>().substr(3));
      } catch (const std::exception&) {
        throw ConfigError("--tuned", "--tuned: " + path + ": best.time_delay_margin_s = " +
                                         m.dump() + " is not \">= x\" with a number x");
      }
      t.margin_at_least = true;
    }
    RequireThat(out.emplace(k, t).second, "--tuned", std::string(Name(k)) + " given twice");
  }
  return out;
}

// The command line that reproduces a point: its J (cost) and margins (tdm, with the cap), run
// in the output directory (config.json is the run's resolved config).
std::string PointCommand(const ParetoProblem& p, const Genes& x, double cap, int row) {
  std::string sets;
  const std::vector<double> v = p.tuning().Decode(x);
  for (size_t i = 0; i < v.size(); ++i)
    sets += " --set " + ShellQuote(p.tuning().tuned()[i].path + "=" + FormatNumber(v[i]));
  const std::string name = Name(p.tuning().kind());
  const std::string dir = "point-" + name + "-" + std::to_string(row);
  return "adaptune cost --config config.json --controller " + name + sets + " --out " + dir +
         " && adaptune tdm --config config.json --controller " + name + sets +
         " --set tdm.max_delay=" + FormatNumber(cap) + " --no-plot --out " + dir;
}

std::string Duration(double s) {
  char buf[32];
  if (s < 120)
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  else
    std::snprintf(buf, sizeof buf, "%.1f min", s / 60);
  return buf;
}

struct Front {
  ControllerKind kind;
  std::vector<int> members;  // indices into the final population, by ascending J
  std::vector<std::vector<double>> f;
  double hypervolume = 0.0;
};

int Run(const ParetoCliOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  auto now_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  };
  Require(o.threads >= 0, "--threads", o.threads, "--threads >= 0 (0: all cores)");
  const bool resuming = !o.resume.empty();
  // An error in a value a flag set names the flag as well as the config field.
  std::vector<FlagField> given;
  for (int i = 0; i < kNumParetoFlags; ++i)
    if (o.sub->count(kParetoFlags[i].flag))
      given.push_back(
          {kParetoFlags[i].flag, std::string("pareto.") + kParetoFlags[i].key, o.values[i]});
  Json config;
  std::vector<ControllerKind> kinds;
  std::vector<std::optional<Nsga2State>> states;
  double elapsed_before = 0.0;
  std::optional<tuner::CheckpointWriter> writer;  // of the checkpoint resumed from
  const std::string cp_path = (fs::path(resuming ? o.resume : o.out) / "checkpoint.json").string();
  if (resuming) {
    for (const char* f : {"--config", "--set", "--controller", "--controllers", "--out"})
      RequireThat(o.sub->count(f) == 0, f,
                  std::string(f) + " cannot be combined with --resume (the checkpoint fixes it)");
    std::optional<int> max_gen;
    for (int i = 0; i < kNumParetoFlags; ++i) {
      if (o.sub->count(kParetoFlags[i].flag) == 0) continue;
      RequireThat(kParetoFlags[i].allowed_on_resume, kParetoFlags[i].flag,
                  std::string(kParetoFlags[i].flag) +
                      " cannot be combined with --resume (only --max-generations and --threads "
                      "can)");
    }
    RequireThat(fs::exists(cp_path), "--resume", "no checkpoint.json in \"" + o.resume + "\"");
    if (o.sub->count("--max-generations")) {
      // Validated as the config field (integer, range) before it replaces the stored value.
      Json probe = Json::object();
      ApplyOverride(&probe, "max_generations=" + o.values[2]);
      const Json& v = probe["max_generations"];
      if (!(v.is_number_integer() && v.get<long long>() >= 0 && v.get<long long>() <= 1e9))
        throw ConfigError("--max-generations",
                          "--max-generations " + o.values[2] +
                              ": pareto.max_generations: expected an integer in [0, 1e9], got " +
                              v.dump());
      max_gen = static_cast<int>(v.get<long long>());
    }
    tuner::ParetoCheckpoint cp =
        tuner::ReadParetoCheckpoint(ReadInputFile(cp_path, "--resume"), cp_path, max_gen);
    config = std::move(cp.config);
    kinds = std::move(cp.controllers);
    states = std::move(cp.states);
    elapsed_before = cp.elapsed_s;
    writer = std::move(cp.writer);
    if (const std::string w = writer->OtherCommitWarning(); !w.empty())
      if (!mpi::IsWorker()) std::cerr << "adaptune pareto: warning: " << w << "\n";
  } else {
    config = ReadJsonFile(ConfigPath(o.c));
    for (const auto& s : o.c.sets) ApplyOverride(&config, s);
    try {
      for (const FlagField& f : given) ApplyOverride(&config, f.field + "=" + f.value);
    } catch (const ConfigError& e) {
      RethrowNamingFlag(e, given);
    }
    RequireThat(o.sub->count("--controller") == 0 || o.controllers.empty(), "--controllers",
                "give --controller X or --controllers a,b,..., not both");
    kinds = o.controllers.empty() ? std::vector<ControllerKind>{ParseController(o.controller)}
                                  : ParseControllers(o.controllers, "--controllers");
    const std::string field = o.controllers.empty() ? "--controller" : "--controllers";
    const auto list = TunableControllers();
    std::string tunable;
    for (ControllerKind k : list) tunable += (tunable.empty() ? "" : ", ") + std::string(Name(k));
    for (ControllerKind k : kinds)
      RequireThat(std::find(list.begin(), list.end(), k) != list.end(), field,
                  std::string(Name(k)) + " is not tunable; " + field + " in {" + tunable + "}");
    states.assign(kinds.size(), std::nullopt);
  }
  const CaseConfig cfg = [&] {
    try {
      CaseConfig parsed = ParseConfig(config);
      tuner::ReadParetoOptions(parsed);  // read again below
      return parsed;
    } catch (const ConfigError& e) {
      RethrowNamingFlag(e, given);
    }
  }();
  const ParetoOptions opt = tuner::ReadParetoOptions(cfg);
  const tuner::TunerOptions tuner_opt = tuner::ReadTunerOptions(cfg.tuner);
  const std::map<ControllerKind, TunedPoint> tuned = ReadTuned(o.tuned);
  // problems[c]: controller c's search, margins on the screen's scan; problems[K + c]: its
  // verification, the full search's scan (K controllers).
  const size_t K = kinds.size();
  std::vector<std::unique_ptr<ParetoProblem>> problems;
  std::vector<Genes> seeds(K);
  for (tuner::MarginScan scan : {tuner::MarginScan::kScreen, tuner::MarginScan::kFull})
    for (size_t c = 0; c < K; ++c)
      problems.push_back(
          std::make_unique<ParetoProblem>(cfg, kinds[c], tuner_opt.genes(kinds[c]), opt, scan));
  // The screen's scan visits a subset of the full one's delays; when it is the full one, the
  // search's values are the verified ones.
  const bool verify = problems[0]->scan_step() != problems[K]->scan_step();
  for (size_t c = 0; c < K; ++c) {
    if (!opt.initial_from_config) continue;
    const tuner::Bounds b = problems[c]->Bounds();
    const Genes g = problems[c]->tuning().ConfigGenes();
    for (size_t i = 0; i < g.size(); ++i)
      RequireThat(g[i] >= b.lower[i] && g[i] <= b.upper[i],
                  std::string("tuner.genes.") + Name(kinds[c]),
                  "gene " + problems[c]->tuning().tuned()[i].name +
                      ": the config's value lies outside the bounds; widen them or set "
                      "pareto.initial_from_config = false");
    seeds[c] = g;
  }
  for (const auto& [k, t] : tuned)
    RequireThat(std::find(kinds.begin(), kinds.end(), k) != kinds.end(), "--tuned",
                std::string(Name(k)) + " is not one of the controllers of this run");
  OutputDir out(resuming ? o.resume : o.out);
  const int threads = o.threads > 0 ? o.threads : oneapi::tbb::this_task_arena::max_concurrency();
  oneapi::tbb::task_arena arena(threads);
  // Under mpirun: the other ranks serve (problem index, point) items, problems[c] the search of
  // controller c and problems[K + c] its verification; rank 0 runs NSGA-II and hands each
  // controller's batches out (app/mpi.h).
  if (mpi::IsWorker())
    return mpi::Serve([&](const std::string& item) {
      ByteReader r(item);
      const auto c = r.Get<uint8_t>();
      if (c >= problems.size()) throw std::runtime_error("not a problem of this run");
      return arena.execute(
          [&] { return tuner::EvaluateEncoded(*problems[c], item.substr(sizeof(uint8_t))); });
    });
  const RemoteBatch distributor = mpi::Distributor();
  auto evaluator = [&](size_t c) {
    if (!distributor) return tuner::BatchEvaluator(threads);
    return tuner::BatchEvaluator(threads, [&distributor, c](const std::vector<std::string>& items) {
      std::vector<std::string> tagged;
      tagged.reserve(items.size());
      for (const auto& i : items) tagged.push_back(ByteWriter().Put<uint8_t>(c).str() + i);
      return distributor(tagged);
    });
  };
  out.Create();
  out.WriteJson("config.json", config);

  const tuner::Nsga2 nsga(opt.nsga);
  const int G = opt.nsga.max_generations;
  std::vector<double> search_s(kinds.size(), 0.0);

  auto history = [&] {
    std::ostringstream h;
    h << "controller,generation,evaluations,front_size\n";
    for (size_t c = 0; c < kinds.size(); ++c)
      if (states[c])
        for (const auto& g : states[c]->log)
          h << Name(kinds[c]) << ',' << g.generation << ',' << g.evaluations << ',' << g.front_size
            << "\n";
    return h.str();
  };
  auto checkpoint = [&](double elapsed) {
    tuner::ParetoCheckpoint cp{config, kinds, states, elapsed, {}};
    Json j = ToJson(cp);
    j["timing"] = {{"elapsed_s", elapsed}};
    out.WriteJson("checkpoint.json", tuner::SealCheckpoint(std::move(j)));
    out.WriteText("history.csv", history());
  };
  auto ref_min = [&] {  // the reference point in minimised objectives
    std::vector<double> r;
    for (size_t i = 0; i < opt.objectives.size(); ++i)
      r.push_back(opt.objectives[i] == ObjectiveKind::kJ ? opt.reference_point[i]
                                                         : -opt.reference_point[i]);
    return r;
  }();

  for (size_t c = 0; c < kinds.size(); ++c) {
    const ParetoProblem& p = *problems[c];
    const std::string what = std::string("[pareto ") + Name(kinds[c]) + "]";
    const double t0 = now_s();
    auto progress = [&](const Nsga2State& s) {
      states[c] = s;
      checkpoint(elapsed_before + now_s());
      if (o.f.quiet) return;
      std::vector<std::vector<double>> f;
      double mmin = 1e300, mmax = -1e300;
      for (int i : tuner::FirstFront(s.population)) {
        f.push_back(s.population[i].f);
        mmin = std::min(mmin, -s.population[i].f[1]);
        mmax = std::max(mmax, -s.population[i].f[1]);
      }
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "%s gen %d/%d | evals %ld | front %zu points, margin %.3f-%.3f s%s | "
                    "hypervolume %.6g | elapsed %s",
                    what.c_str(), s.generation, G, s.evaluations, f.size(), mmin, mmax,
                    verify ? " (screened)" : "", tuner::Hypervolume(f, ref_min),
                    Duration(elapsed_before + now_s()).c_str());
      std::cerr << buf << "\n";
    };
    const tuner::BatchEvaluator eval = evaluator(c);
    arena.execute([&] {
      if (!states[c]) {
        std::vector<Genes> s;
        if (opt.initial_from_config) s.push_back(seeds[c]);
        progress(nsga.Initialize(p, eval, s));
      }
      states[c] = nsga.Evolve(p, std::move(*states[c]), eval, progress);
    });
    search_s[c] = now_s() - t0;
  }
  checkpoint(elapsed_before + now_s());

  // The verification: every member of each final population again, its margins from the full
  // search (the same cost run, so the same J), which gives the fronts written below. A point the
  // screen rated too well (an instability between two screened delays) loses its place there.
  std::vector<std::vector<MoIndividual>> verified(K);
  std::vector<double> verify_s(K, 0.0);
  std::vector<size_t> verify_distinct(K, 0);
  for (size_t c = 0; c < K; ++c) {
    const double t0 = now_s();
    if (!verify) {
      verified[c] = states[c]->population;
      continue;
    }
    std::vector<Genes> xs;
    for (const MoIndividual& ind : states[c]->population) xs.push_back(ind.x);
    const tuner::BatchEvaluator eval = evaluator(K + c);
    // A final population may hold a point twice (a child equal to its parent survives beside
    // it): the archive searches it once.
    tuner::FitnessArchive once;
    arena.execute(
        [&] { verified[c] = tuner::EvaluateAll(*problems[K + c], eval, std::move(xs), &once); });
    verify_s[c] = now_s() - t0;
    verify_distinct[c] = static_cast<size_t>(once.evaluated());
    if (!o.f.quiet)
      std::cerr << "[pareto " << Name(kinds[c]) << "] verified the " << once.evaluated()
                << " distinct final points on the full "
                << FormatNumber(problems[K + c]->scan_step()) << " s scan in "
                << Duration(verify_s[c]) << "\n";
  }

  // The fronts.
  std::vector<std::string> gene_columns;
  for (const auto& p : problems)
    for (const auto& n : p->GeneNames())
      if (std::find(gene_columns.begin(), gene_columns.end(), n) == gene_columns.end())
        gene_columns.push_back(n);
  const bool hq = opt.has(ObjectiveKind::kHqDelayMargin);
  std::ostringstream csv;
  csv << "controller";
  for (const auto& n : gene_columns) csv << ',' << n;
  csv << ",J,time_delay_margin_s" << (hq ? ",hq_delay_margin_s" : "")
      << ",margin_at_cap,linf,rms,control,screened_time_delay_margin_s,command\n";
  Json fronts = Json::array();
  std::vector<Front> all;
  for (size_t c = 0; c < K; ++c) {
    const ParetoProblem& p = *problems[c];
    const Nsga2State& s = *states[c];
    const std::vector<MoIndividual>& pop = verified[c];
    Front fr;
    fr.kind = kinds[c];
    fr.members = tuner::FirstFront(pop);
    std::vector<double> J, margin;
    Json points = Json::array();
    int row = 0;
    for (int i : fr.members) {
      const MoIndividual& ind = pop[i];
      fr.f.push_back(ind.f);
      J.push_back(p.Natural(ind.f, 0));
      margin.push_back(p.Natural(ind.f, 1));
      const std::vector<double> v = p.tuning().Decode(ind.x);
      const std::vector<std::string> names = p.GeneNames();
      csv << Name(kinds[c]);
      for (const auto& n : gene_columns) {
        csv << ',';
        const auto it = std::find(names.begin(), names.end(), n);
        if (it != names.end()) csv << FormatNumber(v[it - names.begin()]);
      }
      csv << ',' << FormatNumber(J.back()) << ',' << FormatNumber(margin.back());
      if (hq) {
        const double h = p.Natural(ind.f, 2);
        csv << ',' << (h < 0 ? std::string("") : FormatNumber(h));
      }
      csv << ',' << (ind.extras[ParetoProblem::kMarginAtCap] > 0 ? 1 : 0) << ','
          << FormatNumber(ind.extras[ParetoProblem::kLinf]) << ','
          << FormatNumber(ind.extras[ParetoProblem::kRms]) << ','
          << FormatNumber(ind.extras[ParetoProblem::kControl]) << ','
          << FormatNumber(p.Natural(s.population[i].f, 1)) << ','
          << PointCommand(p, ind.x, opt.max_margin_s, row++) << "\n";
    }
    fr.hypervolume = tuner::Hypervolume(fr.f, ref_min);
    // What the verification changed: margins of the final population against the screen's, and
    // the screened front against the verified one.
    std::vector<std::vector<double>> screened_f;
    for (int i : tuner::FirstFront(s.population)) screened_f.push_back(s.population[i].f);
    int lower = 0, higher = 0;
    double largest_drop = 0.0;
    for (size_t i = 0; i < pop.size(); ++i) {
      const double d = p.Natural(s.population[i].f, 1) - p.Natural(pop[i].f, 1);
      if (d > 0) ++lower;
      if (d < 0) ++higher;
      if (d > largest_drop) largest_drop = d;
    }
    const Json verification{{"scan_step_s", problems[K + c]->scan_step()},
                            {"screen_scan_step_s", p.scan_step()},
                            {"verified", verify},
                            {"points_verified", verify ? pop.size() : 0},
                            {"distinct_points_verified", verify_distinct[c]},
                            {"margins_lower_than_screened", lower},
                            {"margins_higher_than_screened", higher},
                            {"largest_margin_drop_s", largest_drop},
                            {"screened_front_points", screened_f.size()},
                            {"screened_hypervolume", tuner::Hypervolume(screened_f, ref_min)}};
    Json at = Json::object();
    for (double m : opt.read_margins_s) {
      const auto b = tuner::BestJAtMargin(J, margin, m);
      at[FormatNumber(m)] = b ? Json(J[*b]) : Json(nullptr);
    }
    Json entry{{"controller", Name(kinds[c])},
               {"points", fr.members.size()},
               {"hypervolume", fr.hypervolume},
               {"evaluations", s.evaluations},
               {"evaluations_reused", s.reused},
               {"generations", s.generation},
               {"search_wall_s", search_s[c]},
               {"verification_wall_s", verify_s[c]},
               {"verification", verification},
               {"margin_span_s",
                {{"min", margin.empty() ? Json(nullptr)
                                        : Json(*std::min_element(margin.begin(), margin.end()))},
                 {"max", margin.empty() ? Json(nullptr)
                                        : Json(*std::max_element(margin.begin(), margin.end()))}}},
               {"best_J_at_margin_s", at},
               {"problem", p.Name()}};
    if (const auto t = tuned.find(kinds[c]); t != tuned.end()) {
      // Consistency with tune: the front's best J at margin >= the tuner's requirement
      // against the constrained optimum's J.
      const auto b = tuner::BestJAtMargin(J, margin, cfg.tdm.required);
      Json check{{"tune_result", t->second.file},
                 {"tune_J", t->second.J},
                 {"tune_time_delay_margin_s", t->second.margin_s},
                 {"tune_evaluations", t->second.evaluations},
                 {"front_evaluations", s.evaluations},
                 {"required_s", cfg.tdm.required}};
      if (b) {
        check["front_best_J"] = J[*b];
        check["front_best_margin_s"] = margin[*b];
        if (t->second.J > 0.0) {
          const double rel = (J[*b] - t->second.J) / t->second.J;
          check["relative_difference"] = rel;
          check["within_2_percent_or_better"] = rel <= 0.02;
        } else {
          // A tuned J of 0 (perfect tracking) has no relative difference; only J <= 0 matches.
          check["relative_difference"] = nullptr;
          check["within_2_percent_or_better"] = J[*b] <= t->second.J;
        }
      } else {
        check["front_best_J"] = nullptr;
        check["within_2_percent_or_better"] = false;
      }
      entry["consistency_with_tune"] = check;
    }
    fronts.push_back(entry);
    all.push_back(std::move(fr));
  }
  Json ref = Json::object();
  for (size_t i = 0; i < opt.objectives.size(); ++i)
    ref[tuner::Column(opt.objectives[i])] = opt.reference_point[i];
  Json res{{"objectives", ToJson(opt)["objectives"]},
           {"reference_point", ref},
           {"hypervolume_note",
            "area (volume) dominated by the front in (J, -margin[, -hq margin]) and bounded by "
            "the reference point; J in its own units, margins in s"},
           {"command_note",
            "each row's command reproduces its J (cost.json) and margins (tdm.json); run it in "
            "this directory (config.json is the run's resolved config)"},
           {"fronts", fronts},
           {"options", ToJson(opt)},
           {"provenance", Provenance(cfg)},
           {"timing",
            {{"elapsed_total_s", elapsed_before + now_s()},
             {"resumed", resuming},
             {"resumed_from", writer ? ToJson(*writer) : Json(nullptr)},
             {"threads", threads},
             {"ranks", mpi::Size()}}}};
  // Format 3: the fronts are the verified final populations' (format 2: the search's values on
  // the full scan), with `verification` per front and front.csv's screened margins. Format 2:
  // the invocation's wall time is timing.wall_time_s (format 1: timing.wall_s).
  StampResult(&res, formats::kParetoFront, now_s());
  out.WriteText("front.csv", csv.str());
  out.WriteJson("front.json", res);

  const bool plot = WillPlot(o.f.plot, "pareto");
  if (plot) {
    std::ostringstream g;
    const std::string png = out.Path("front.png"), svg = out.Path("front.svg");
    const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"};
    std::ostringstream body;
    body << "set datafile separator ','\nset grid\nset key top right\n"
         << "set xlabel 'time-delay margin (s)'\nset ylabel 'tracking cost J'\nset logscale y\n"
         << "set title "
         << GnuplotString("Trade-off: J against time-delay margin (NSGA-II, seed " +
                          std::to_string(opt.nsga.seed) + ")")
         << "\n";
    for (const auto& [k, t] : tuned)
      body << "$tuned_" << Name(k) << " << EOD\n"
           << FormatNumber(t.margin_s) << ',' << FormatNumber(t.J) << "\nEOD\n";
    body << "plot ";
    for (size_t c = 0; c < kinds.size(); ++c) {
      const std::string color = GnuplotString(colors[c % 5]);
      body
          << (c ? ", " : "") << GnuplotFile(out.Path("front.csv")) << " using (strcol(1) eq "
          << GnuplotString(Name(kinds[c]))
          << " ? column('time_delay_margin_s') : 1/0):'J' with linespoints lw 2 pt 7 ps 0.7 lc rgb "
          << color << " title " << GnuplotString(std::string(Name(kinds[c])) + " front");
      if (tuned.count(kinds[c]))
        body << ", $tuned_" << Name(kinds[c]) << " using 1:2 with points pt 9 ps 2.5 lc rgb "
             << color << " title "
             << GnuplotString(std::string(Name(kinds[c])) +
                              " tune optimum (margin >= " + FormatNumber(cfg.tdm.required) + " s)");
    }
    body << "\n";
    g << "set terminal pngcairo size 1100,750 font 'Sans,11'\nset output "
      << GnuplotFile(png + ".tmp") << "\n"
      << body.str() << "set terminal svg size 1100,750 font 'Sans,11' background '#ffffff'\n"
      << "set output " << GnuplotFile(svg + ".tmp") << "\nreplot\nunset output\n";
    RunGnuplot(g.str(), out.dir(), {png, svg});
  }

  for (const auto& e : fronts) {
    std::cout << e["controller"].get<std::string>() << ": " << e["points"] << " points, margin "
              << e["margin_span_s"]["min"].dump() << "-" << e["margin_span_s"]["max"].dump()
              << " s, hypervolume " << e["hypervolume"].dump() << ", best J at margin "
              << e["best_J_at_margin_s"].dump();
    if (e.contains("consistency_with_tune"))
      std::cout << "; vs tune: " << e["consistency_with_tune"].dump();
    std::cout << "\n";
  }
  std::cout << "wrote " << out.Path("front.csv") << ", " << out.Path("front.json")
            << (plot ? ", " + out.Path("front.png") + ", " + out.Path("front.svg") : "") << " in "
            << Duration(now_s()) << "\n";
  return 0;
}

}  // namespace

void RegisterPareto(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<ParetoCliOptions>();
  CLI::App* sub = app.add_subcommand(
      "pareto",
      "multi-objective tuning (NSGA-II): the front of J against the time-delay margin per "
      "controller");
  o->sub = sub;
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controller", o->controller, "a tunable controller")->capture_default_str();
  sub->add_option("--controllers", o->controllers,
                  "comma-separated tunable controllers, one front each (instead of --controller)")
      ->check(NonEmpty());
  sub->add_option("--out", o->out,
                  "REQUIRED unless --resume: output directory (front.csv, front.json, "
                  "front.png/.svg, history.csv, checkpoint.json, config.json)")
      ->type_name("DIR");
  sub->add_option("--resume", o->resume,
                  "continue the run whose checkpoint.json is in DIR (writes there)")
      ->type_name("DIR");
  sub->add_option("--tuned", o->tuned,
                  "CONTROLLER=PATH: tune's result.json (or its directory) for that controller, "
                  "marked on the figure and checked against the front (repeatable)");
  sub->add_option("--threads", o->threads,
                  "evaluation threads (0: all cores); results do not depend on it")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  AddCommonFlags(sub, &o->f, true, "front.png and front.svg", "progress lines");
  // Each flag's default is the config's pareto.<key>; --help shows the default case's.
  Json defaults;
  try {
    defaults = ReadJsonFile(DefaultConfigPath()).at("pareto");
  } catch (const std::exception&) {
  }
  for (int i = 0; i < kNumParetoFlags; ++i) {
    CLI::Option* opt =
        sub->add_option(kParetoFlags[i].flag, o->values[i],
                        std::string(kParetoFlags[i].help) + " (default: the config's pareto." +
                            kParetoFlags[i].key + ")");
    const std::string key = kParetoFlags[i].key;
    opt->type_name(key == "max_margin_s" || key == "screen_scan_step" ? "FLOAT" : "INT");
    if (defaults.is_object() && defaults.contains(kParetoFlags[i].key))
      opt->default_str(defaults.at(kParetoFlags[i].key).dump());
  }
  sub->callback([o, exit_code] {
    *exit_code = Guarded([o] {
      RequireThat(!o->out.empty() || !o->resume.empty(), "--out",
                  "an output directory is required (--out DIR, or --resume DIR)");
      return Run(*o);
    });
  });
}

}  // namespace adaptune::cli
