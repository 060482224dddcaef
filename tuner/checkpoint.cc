#include "adaptune/tuner/checkpoint.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <optional>

#include "adaptune/tuner/rng.h"
#include "adaptune/tuner/state_json.h"
#include "adaptune/tuner/tune.h"
#include "adaptune/version.h"

namespace adaptune::tuner {

Json ExactNumber(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

double ReadExactNumber(const Json& j, const std::string& path) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "inf") return INFINITY;
    if (s == "-inf") return -INFINITY;
    if (s == "nan") return NAN;
  }
  throw ConfigError(path, path + ": expected a number, \"inf\", \"-inf\" or \"nan\"");
}

namespace state_json {

std::string Sub(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
std::string Index(const std::string& path, size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

void RequireKeys(const Json& j, const std::string& path, std::initializer_list<const char*> keys) {
  RequireThat(j.is_object(), path.empty() ? "checkpoint" : path, "expected an object");
  for (const char* k : keys) RequireThat(j.contains(k), Sub(path, k), "missing");
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known = known || it.key() == k;
    RequireThat(known, Sub(path, it.key()), "unknown key");
  }
}

Json Numbers(const std::vector<double>& v) {
  Json a = Json::array();
  for (double x : v) a.push_back(ExactNumber(x));
  return a;
}

std::vector<double> ReadNumbers(const Json& j, const std::string& path) {
  RequireThat(j.is_array(), path, "expected an array");
  std::vector<double> v;
  for (size_t i = 0; i < j.size(); ++i) v.push_back(ReadExactNumber(j[i], Index(path, i)));
  return v;
}

const std::string& ReadString(const Json& j, const std::string& path) {
  RequireThat(j.is_string(), path, "expected a string");
  return j.get_ref<const std::string&>();
}

std::int64_t ReadCount(const Json& v, const std::string& path, std::int64_t max) {
  auto out_of_range = [&](const std::string& value) {
    return ConfigError(
        path, path + " = " + value + " violates 0 <= " + path + " <= " + std::to_string(max));
  };
  if (v.is_number_unsigned()) {
    const std::uint64_t u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(max)) throw out_of_range(std::to_string(u));
    return static_cast<std::int64_t>(u);
  }
  if (v.is_number_integer()) {
    const std::int64_t i = v.get<std::int64_t>();
    if (i < 0 || i > max) throw out_of_range(std::to_string(i));
    return i;
  }
  throw ConfigError(path, path + ": expected a non-negative integer, got " + v.dump());
}

}  // namespace state_json

using namespace state_json;

namespace {

// Genes: finite JSON numbers only (no "inf"/"nan" encodings).
Genes ReadGeneValues(const Json& j, const std::string& path) {
  RequireThat(j.is_array(), path, "expected an array");
  Genes v;
  for (size_t i = 0; i < j.size(); ++i) {
    RequireThat(j[i].is_number() && std::isfinite(j[i].get<double>()), Index(path, i),
                "expected a finite number, got " + j[i].dump());
    v.push_back(j[i].get<double>());
  }
  return v;
}

constexpr std::int64_t kMaxEvaluations = 9007199254740992;

FitnessValue ReadFitness(const Json& j, const std::string& path) {
  RequireKeys(j, path, {"J", "violation", "extras", "error"});
  FitnessValue f;
  f.J = ReadExactNumber(j.at("J"), path + ".J");
  f.violation = ReadExactNumber(j.at("violation"), path + ".violation");
  f.extras = ReadNumbers(j.at("extras"), path + ".extras");
  f.error = ReadString(j.at("error"), path + ".error");
  return f;
}

Individual ReadIndividual(const Json& j, const std::string& path) {
  RequireKeys(j, path, {"x", "f"});
  return {ReadGeneValues(j.at("x"), path + ".x"), ReadFitness(j.at("f"), path + ".f")};
}

}  // namespace

Json ToJson(const FitnessValue& f) {
  return Json{{"J", ExactNumber(f.J)},
              {"violation", ExactNumber(f.violation)},
              {"extras", Numbers(f.extras)},
              {"error", f.error}};
}

Json ToJson(const Individual& ind) { return Json{{"x", Numbers(ind.x)}, {"f", ToJson(ind.f)}}; }

Json ToJson(const GenerationLog& g) {
  return Json{{"generation", g.generation},
              {"evaluations", g.evaluations},
              {"best", ToJson(g.best)},
              {"feasible_fraction", ExactNumber(g.feasible_fraction)},
              {"stall", g.stall}};
}

Json StateToJson(const GaState& s) {
  Json pop = Json::array();
  for (const auto& ind : s.population) pop.push_back(ToJson(ind));
  Json log = Json::array();
  for (const auto& g : s.log) log.push_back(ToJson(g));
  return Json{{"seed", s.seed},
              {"generation", s.generation},
              {"evaluations", s.evaluations},
              {"population", pop},
              {"rng_mt19937_64", s.rng},
              {"stall", s.stall},
              {"stall_reference", ToJson(s.stall_reference)},
              {"log", log},
              {"stop_reason", s.stop_reason}};
}

GaState StateFromJson(const Json& j, const std::string& path) {
  RequireKeys(j, path,
              {"seed", "generation", "evaluations", "population", "rng_mt19937_64", "stall",
               "stall_reference", "log", "stop_reason"});
  GaState s;
  s.seed = static_cast<std::uint64_t>(ReadCount(j.at("seed"), path + ".seed", kMaxSeed));
  s.generation = static_cast<int>(ReadCount(j.at("generation"), path + ".generation", kMaxCounter));
  s.evaluations = ReadCount(j.at("evaluations"), path + ".evaluations", kMaxEvaluations);
  const Json& pop = j.at("population");
  RequireThat(pop.is_array() && !pop.empty(), path + ".population", "expected a non-empty array");
  for (size_t i = 0; i < pop.size(); ++i)
    s.population.push_back(ReadIndividual(pop[i], Index(path + ".population", i)));
  s.rng = ReadString(j.at("rng_mt19937_64"), path + ".rng_mt19937_64");
  s.stall = static_cast<int>(ReadCount(j.at("stall"), path + ".stall", kMaxCounter));
  s.stall_reference = ReadFitness(j.at("stall_reference"), path + ".stall_reference");
  const Json& log = j.at("log");
  RequireThat(log.is_array(), path + ".log", "expected an array");
  for (size_t i = 0; i < log.size(); ++i) {
    const std::string p = Index(path + ".log", i);
    const Json& e = log[i];
    RequireKeys(e, p, {"generation", "evaluations", "best", "feasible_fraction", "stall"});
    GenerationLog g;
    g.generation = static_cast<int>(ReadCount(e.at("generation"), p + ".generation", kMaxCounter));
    g.evaluations = ReadCount(e.at("evaluations"), p + ".evaluations", kMaxEvaluations);
    g.best = ReadIndividual(e.at("best"), p + ".best");
    g.feasible_fraction = ReadExactNumber(e.at("feasible_fraction"), p + ".feasible_fraction");
    g.stall = static_cast<int>(ReadCount(e.at("stall"), p + ".stall", kMaxCounter));
    s.log.push_back(std::move(g));
  }
  s.stop_reason = ReadString(j.at("stop_reason"), path + ".stop_reason");
  return s;
}

std::string CheckpointChecksum(const Json& cp) {
  Json c = cp;
  if (c.is_object()) c.erase("checksum");
  const std::string text = c.dump();
  std::uint64_t h = 14695981039346656037ull;  // FNV-1a 64: offset basis and prime
  for (const char ch : text) {
    h ^= static_cast<unsigned char>(ch);
    h *= 1099511628211ull;
  }
  char buf[40];
  std::snprintf(buf, sizeof buf, "fnv1a64:%016" PRIx64, h);
  return buf;
}

void StampWriter(Json* cp) {
  (*cp)["version"] = kVersion;
  (*cp)["git_commit"] = kGitCommit;
}

CheckpointWriter ReadWriter(const Json& cp, const std::string& prefix) {
  CheckpointWriter w;
  for (auto [key, value] : {std::pair{"version", &w.version}, {"git_commit", &w.git_commit}}) {
    RequireThat(cp.contains(key) && cp.at(key).is_string(), prefix + key,
                "missing or not a string");
    *value = cp.at(key).get<std::string>();
  }
  RequireThat(w.version == kVersion, prefix + "version",
              "written by adaptune " + w.version + " (commit " + w.git_commit + "), this is " +
                  kVersion +
                  ": not resumed, for another version may compute differently (resume it with "
                  "that version, or rerun)");
  return w;
}

std::string CheckpointWriter::OtherCommitWarning() const {
  if (git_commit == kGitCommit) return "";
  return "the checkpoint was written by adaptune " + version + " of commit " + git_commit +
         ", this is commit " + kGitCommit + ": the result records it (timing.resumed_from)";
}

Json ToJson(const CheckpointWriter& w) {
  return Json{{"version", w.version}, {"git_commit", w.git_commit}};
}

Json SealCheckpoint(Json cp) {
  cp["checksum"] = CheckpointChecksum(cp);
  return cp;
}

namespace {

std::string Num(double v) {
  return std::isfinite(v) ? FormatNumber(v) : ExactNumber(v).get<std::string>();
}

// The problem and the GA options the state must fit: the tuning its config describes.
struct Frame {
  const Tuning& t;
  Bounds b;
  std::vector<std::string> names;
  size_t extras;
  const GaOptions& o;
};

// "<path> <rest>" unless `ok`: rest reads on from the field ("has 4 values", "= 3 lies ...").
void Need(bool ok, const std::string& path, const std::string& rest) {
  if (!ok) throw ConfigError(path, path + " " + rest);
}

void CheckGenes(const Genes& x, const std::string& path, const Frame& fr) {
  Need(static_cast<int>(x.size()) == fr.b.size(), path,
       "has " + std::to_string(x.size()) + " values, the problem has " +
           std::to_string(fr.b.size()) + " genes");
  for (size_t i = 0; i < x.size(); ++i)
    Need(x[i] >= fr.b.lower[i] && x[i] <= fr.b.upper[i], Index(path, i),
         "= " + Num(x[i]) + " lies outside the bounds [" + Num(fr.b.lower[i]) + ", " +
             Num(fr.b.upper[i]) + "] of gene " + fr.names[i]);
}

// What SafeFitness can produce: J finite or +inf, violation >= 0 or +inf (NaN becomes inf),
// the problem's extras; an evaluation that threw has J = violation = inf.
void CheckFitness(const FitnessValue& f, const std::string& path, const Frame& fr) {
  Need(std::isfinite(f.J) || f.J == INFINITY, path + ".J",
       "= " + Num(f.J) + ": J is a finite number or \"inf\"");
  Need(f.violation >= 0.0, path + ".violation",
       "= " + Num(f.violation) + ": violation is >= 0 or \"inf\"");
  Need(f.extras.size() == fr.extras, path + ".extras",
       "has " + std::to_string(f.extras.size()) + " values, the problem has " +
           std::to_string(fr.extras));
  if (!f.error.empty())
    Need(f.J == INFINITY && f.violation == INFINITY, path,
         "is a failed evaluation (error set) but J or violation is not \"inf\"");
}

void CheckIndividual(const Individual& ind, const std::string& path, const Frame& fr) {
  CheckGenes(ind.x, path + ".x", fr);
  CheckFitness(ind.f, path + ".f", fr);
}

void CheckState(const GaState& s, const Frame& fr) {
  const GaOptions& o = fr.o;
  const std::int64_t P = o.population, K = o.children_per_generation();
  Need(s.seed == o.seed, "state.seed",
       "= " + std::to_string(s.seed) +
           " differs from config.tuner.seed = " + std::to_string(o.seed));
  Need(s.generation <= o.max_generations, "state.generation",
       "= " + std::to_string(s.generation) +
           " violates state.generation <= config.tuner.max_generations (= " +
           std::to_string(o.max_generations) + ")");
  Need(static_cast<std::int64_t>(s.population.size()) == P, "state.population",
       "has " + std::to_string(s.population.size()) + " individuals, config.tuner.population is " +
           std::to_string(P));
  for (size_t i = 0; i < s.population.size(); ++i)
    CheckIndividual(s.population[i], Index("state.population", i), fr);
  auto evals_at = [&](std::int64_t g) { return P + g * K; };
  Need(s.evaluations == evals_at(s.generation), "state.evaluations",
       "= " + std::to_string(s.evaluations) +
           " violates state.evaluations = population + generation * children (= " +
           std::to_string(evals_at(s.generation)) + ")");
  if (o.max_evaluations > 0)
    Need(s.evaluations <= o.max_evaluations, "state.evaluations",
         "= " + std::to_string(s.evaluations) +
             " exceeds the GA's evaluation budget (tuner.max_evaluations: " +
             std::to_string(o.max_evaluations) + ")");
  auto check_stall = [&](int stall, int generation, const std::string& path) {
    Need(stall <= generation, path,
         "= " + std::to_string(stall) + " exceeds its generation " + std::to_string(generation));
    if (o.max_stall_generations > 0)
      Need(stall <= o.max_stall_generations, path,
           "= " + std::to_string(stall) +
               " violates stall <= config.tuner.max_stall_generations (= " +
               std::to_string(o.max_stall_generations) + ")");
  };
  check_stall(s.stall, s.generation, "state.stall");
  Need(s.log.size() == static_cast<size_t>(s.generation) + 1, "state.log",
       "has " + std::to_string(s.log.size()) + " entries, generations 0.." +
           std::to_string(s.generation) + " need " + std::to_string(s.generation + 1));
  for (size_t i = 0; i < s.log.size(); ++i) {
    const GenerationLog& g = s.log[i];
    const std::string p = Index("state.log", i);
    Need(g.generation == static_cast<int>(i), p + ".generation",
         "= " + std::to_string(g.generation) + ", expected " + std::to_string(i));
    Need(g.evaluations == evals_at(static_cast<std::int64_t>(i)), p + ".evaluations",
         "= " + std::to_string(g.evaluations) + ", expected " +
             std::to_string(evals_at(static_cast<std::int64_t>(i))));
    CheckIndividual(g.best, p + ".best", fr);
    const double k = std::round(g.feasible_fraction * static_cast<double>(P));
    Need(k >= 0 && k <= P && k / static_cast<double>(P) == g.feasible_fraction,
         p + ".feasible_fraction",
         "= " + Num(g.feasible_fraction) + " is not a fraction k / " + std::to_string(P));
    check_stall(g.stall, g.generation, p + ".stall");
    if (i == 0)
      Need(g.stall == 0, p + ".stall", "= " + std::to_string(g.stall) + ", expected 0");
    else
      Need(g.stall == 0 || g.stall == s.log[i - 1].stall + 1, p + ".stall",
           "= " + std::to_string(g.stall) + " follows " + std::to_string(s.log[i - 1].stall) +
               " (a stall count resets or grows by 1)");
  }
  const GenerationLog& last = s.log.back();
  Need(last.stall == s.stall, "state.stall",
       "= " + std::to_string(s.stall) + " differs from the log's " + std::to_string(last.stall));
  const std::vector<int> order = RankOrder(s.population);
  Need(last.best == s.population[order[0]], Index("state.log", s.log.size() - 1) + ".best",
       "is not the best individual of state.population");
  int feasible = 0;
  for (const auto& ind : s.population) feasible += ind.f.feasible();
  Need(last.feasible_fraction == static_cast<double>(feasible) / static_cast<double>(P),
       Index("state.log", s.log.size() - 1) + ".feasible_fraction",
       "= " + Num(last.feasible_fraction) + " but " + std::to_string(feasible) + " of " +
           std::to_string(P) + " individuals of state.population are feasible");
  Need(s.stall_reference == s.log[s.generation - s.stall].best.f, "state.stall_reference",
       "is not the best of generation " + std::to_string(s.generation - s.stall) +
           " (the last reset of the stall count)");
  {
    Rng rng(0);
    try {
      rng.SetState(s.rng);
    } catch (const std::invalid_argument&) {
      throw ConfigError("state.rng_mt19937_64",
                        "state.rng_mt19937_64 is not an mt19937_64 state (312 words and an index)");
    }
    Need(rng.State() == s.rng, "state.rng_mt19937_64",
         "is not an mt19937_64 state in the standard's text form");
  }
  Need(s.stop_reason.empty() || s.stop_reason == "max_generations" ||
           s.stop_reason == "max_stall_generations" || s.stop_reason == "max_evaluations" ||
           s.stop_reason == "max_time_s",
       "state.stop_reason",
       "= \"" + s.stop_reason +
           "\" is not one of \"\", max_generations, max_stall_generations, "
           "max_evaluations, max_time_s");
  // The seed: the initial population Ga::Initialize draws from it (the config's genes as
  // individual 0 when initial_from_config) must hold the log's generation-0 best; at
  // generation 0 it is the population and the RNG state.
  {
    Rng rng(o.seed);
    const int n = fr.b.size();
    std::vector<Genes> x(o.population, Genes(n));
    for (auto& g : x)
      for (int i = 0; i < n; ++i) g[i] = rng.Uniform(fr.b.lower[i], fr.b.upper[i]);
    if (fr.t.options().initial_from_config) x[0] = fr.t.problem().ConfigGenes();
    Need(std::find(x.begin(), x.end(), s.log[0].best.x) != x.end(), "state.log[0].best.x",
         "is not a point of the initial population drawn from tuner.seed = " +
             std::to_string(o.seed) + " (the seed or the genes were changed)");
    if (s.generation == 0) {
      for (size_t k = 0; k < x.size(); ++k)
        Need(s.population[k].x == x[k], Index("state.population", k) + ".x",
             "differs from the initial population drawn from tuner.seed = " +
                 std::to_string(o.seed));
      Need(s.rng == rng.State(), "state.rng_mt19937_64",
           "is not the state after the initial population of tuner.seed = " +
               std::to_string(o.seed));
    }
  }
}

// The deepest nesting of arrays and objects in a JSON text (outside strings). The serialiser
// that computes the checksum recurses per level: a file of a million '[' must be refused before.
int NestingDepth(const std::string& t) {
  int depth = 0, deepest = 0;
  bool in_string = false;
  for (size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

constexpr int kMaxDepth = 64;  // a checkpoint nests about 8 levels

ResumePoint ReadUnprefixed(const std::string& text) {
  RequireThat(NestingDepth(text) <= kMaxDepth, "checkpoint",
              "nests arrays and objects deeper than " + std::to_string(kMaxDepth) +
                  " levels: not a checkpoint (damaged)");
  Json cp;
  try {
    // Strictly: a duplicate key, a number beyond a double or invalid UTF-8 is refused too.
    cp = ParseJsonStrict(text, "checkpoint", "checkpoint");
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    throw ConfigError(e.path(), m.find("malformed JSON") == std::string::npos
                                    ? m
                                    : m + " (the file is truncated or damaged)");
  }
  RequireThat(cp.is_object(), "checkpoint",
              "expected a JSON object, got " + std::string(cp.type_name()));
  RequireThat(cp.contains("format") && cp.at("format").is_string(), "format",
              "missing or not a string: not a tune checkpoint");
  const std::string& format = cp.at("format").get_ref<const std::string&>();
  RequireThat(format != "adaptune-tune-checkpoint-1", "format",
              "adaptune-tune-checkpoint-1 was written by an older adaptune and has no checksum, "
              "so it cannot be verified: it is not resumed (rerun the tuning)");
  RequireThat(format != "adaptune-tune-checkpoint-2", "format",
              "adaptune-tune-checkpoint-2 was written by an older adaptune and does not say "
              "which version it was: it is not resumed (rerun the tuning)");
  RequireThat(format == kCheckpointFormat, "format",
              "\"" + format + "\" is not " + kCheckpointFormat);
  RequireThat(cp.contains("checksum") && cp.at("checksum").is_string(), "checksum",
              "missing or not a string");
  const std::string stored = cp.at("checksum").get<std::string>();
  const std::string computed = CheckpointChecksum(cp);
  RequireThat(stored == computed, "checksum",
              "stored " + stored + ", computed " + computed +
                  ": the checkpoint was modified or damaged after it was written; not resumed");
  RequireKeys(cp, "",
              {"format", "checksum", "version", "git_commit", "controller", "algorithm", "config",
               "state", "timing"});

  ResumePoint r;
  r.writer = ReadWriter(cp, "");
  r.kind = ParseController(ReadString(cp.at("controller"), "controller"), "controller");
  const auto tunable = TunableControllers();
  RequireThat(std::find(tunable.begin(), tunable.end(), r.kind) != tunable.end(), "controller",
              std::string("\"") + adaptune::Name(r.kind) + "\" is not a tunable controller");
  r.config = cp.at("config");
  RequireThat(r.config.is_object(), "config", "expected an object");
  RequireKeys(cp.at("timing"), "timing", {"elapsed_s"});
  const Json& el = cp.at("timing").at("elapsed_s");
  RequireThat(el.is_number() && std::isfinite(el.get<double>()) && el.get<double>() >= 0,
              "timing.elapsed_s", "expected a finite number >= 0, got " + el.dump());

  // The JSON types first (cheap), then the tuning they must fit.
  r.state = StateFromJson(cp.at("state"), "state");
  r.state.elapsed_s = el.get<double>();
  // The tuning the config describes (problem, bounds, options), as the writer built it.
  std::optional<Tuning> t;
  try {
    t.emplace(ParseConfig(r.config), r.kind, 1);
  } catch (const ConfigError& e) {
    throw ConfigError("config." + e.path(), "config: " + std::string(e.what()));
  } catch (const std::exception& e) {
    // The config came from the file: a case that cannot even be set up (its desired response
    // diverges, say) is a damaged checkpoint too, not a run-time failure.
    throw ConfigError("config",
                      "config: the tuning it describes cannot be set up: " + std::string(e.what()));
  }
  const std::string& algorithm = ReadString(cp.at("algorithm"), "algorithm");
  RequireThat(algorithm == Name(t->options().algorithm), "algorithm",
              "\"" + algorithm + "\" differs from config.tuner.algorithm = \"" +
                  Name(t->options().algorithm) + "\"");
  RequireThat(t->options().algorithm != Algorithm::kIsres, "algorithm",
              "an isres run has no checkpoint (NLopt keeps ISRES's population internal)");
  const Frame fr{*t, t->problem().Bounds(), t->problem().GeneNames(),
                 t->problem().ExtraNames().size(), t->ga_options()};
  CheckState(r.state, fr);
  return r;
}

}  // namespace

ResumePoint ReadCheckpoint(const std::string& text, const std::string& file) {
  try {
    return ReadUnprefixed(text);
  } catch (const ConfigError& e) {
    throw ConfigError(e.path(), file + ": " + e.what());
  }
}

namespace {
// ConfigError(path, message) unless `ok`: `message` is the whole line.
void Fail(bool ok, const std::string& path, const std::string& message) {
  if (!ok) throw ConfigError(path, message);
}
}  // namespace

void CheckResumable(const GaState& s, const Tuning& resumed, const std::string& file) {
  const GaOptions& o = resumed.ga_options();
  const int n = resumed.problem().Bounds().size();
  Fail(static_cast<int>(s.population.size()) == o.population, "state.population",
       file + ": state.population has " + std::to_string(s.population.size()) +
           " individuals, tuner.population is " + std::to_string(o.population));
  for (size_t i = 0; i < s.population.size(); ++i)
    Fail(static_cast<int>(s.population[i].x.size()) == n, Index("state.population", i),
         file + ": " + Index("state.population", i) + ".x has " +
             std::to_string(s.population[i].x.size()) + " values, the problem has " +
             std::to_string(n) + " genes");
  Fail(resumed.options().algorithm != Algorithm::kIsres, "--resume",
       "--resume: an isres run cannot be resumed (NLopt keeps ISRES's population internal)");
  Fail(s.generation <= o.max_generations, "--max-generations",
       file + ": state.generation = " + std::to_string(s.generation) +
           " exceeds tuner.max_generations = " + std::to_string(o.max_generations) +
           " of the resumed run (resume with --max-generations >= " + std::to_string(s.generation) +
           ")");
  Fail(o.max_evaluations == 0 || s.evaluations <= o.max_evaluations, "--max-evaluations",
       file + ": state.evaluations = " + std::to_string(s.evaluations) +
           " exceeds the resumed run's GA evaluation budget " + std::to_string(o.max_evaluations) +
           " (raise --max-evaluations)");
}

}  // namespace adaptune::tuner
