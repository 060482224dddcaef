#include "tuner/checkpoint.h"

#include <cmath>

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

namespace {

Json Numbers(const std::vector<double>& v) {
  Json a = Json::array();
  for (double x : v) a.push_back(ExactNumber(x));
  return a;
}

std::vector<double> ReadNumbers(const Json& j, const std::string& path) {
  RequireThat(j.is_array(), path, "expected an array");
  std::vector<double> v;
  for (size_t i = 0; i < j.size(); ++i)
    v.push_back(ReadExactNumber(j[i], path + "[" + std::to_string(i) + "]"));
  return v;
}

const Json& At(const Json& j, const std::string& key, const std::string& path) {
  RequireThat(j.is_object() && j.contains(key), path + "." + key, "missing in the checkpoint");
  return j.at(key);
}

long ReadLong(const Json& j, const std::string& key, const std::string& path) {
  const Json& v = At(j, key, path);
  RequireThat(v.is_number_integer(), path + "." + key, "expected an integer");
  return v.get<long>();
}

FitnessValue ReadFitness(const Json& j, const std::string& path) {
  FitnessValue f;
  f.J = ReadExactNumber(At(j, "J", path), path + ".J");
  f.violation = ReadExactNumber(At(j, "violation", path), path + ".violation");
  f.extras = ReadNumbers(At(j, "extras", path), path + ".extras");
  const Json& e = At(j, "error", path);
  RequireThat(e.is_string(), path + ".error", "expected a string");
  f.error = e.get<std::string>();
  return f;
}

Individual ReadIndividual(const Json& j, const std::string& path) {
  return {ReadNumbers(At(j, "x", path), path + ".x"), ReadFitness(At(j, "f", path), path + ".f")};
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
  return Json{{"generation", s.generation},
              {"evaluations", s.evaluations},
              {"population", pop},
              {"rng_mt19937_64", s.rng},
              {"stall", s.stall},
              {"stall_reference", ToJson(s.stall_reference)},
              {"log", log},
              {"stop_reason", s.stop_reason}};
}

GaState StateFromJson(const Json& j, const std::string& path) {
  RequireThat(j.is_object(), path, "expected an object");
  GaState s;
  s.generation = static_cast<int>(ReadLong(j, "generation", path));
  s.evaluations = ReadLong(j, "evaluations", path);
  const Json& pop = At(j, "population", path);
  RequireThat(pop.is_array() && !pop.empty(), path + ".population", "expected a non-empty array");
  for (size_t i = 0; i < pop.size(); ++i)
    s.population.push_back(ReadIndividual(pop[i], path + ".population[" + std::to_string(i) + "]"));
  const Json& rng = At(j, "rng_mt19937_64", path);
  RequireThat(rng.is_string(), path + ".rng_mt19937_64", "expected a string");
  s.rng = rng.get<std::string>();
  s.stall = static_cast<int>(ReadLong(j, "stall", path));
  s.stall_reference = ReadFitness(At(j, "stall_reference", path), path + ".stall_reference");
  const Json& log = At(j, "log", path);
  RequireThat(log.is_array(), path + ".log", "expected an array");
  for (size_t i = 0; i < log.size(); ++i) {
    const std::string p = path + ".log[" + std::to_string(i) + "]";
    GenerationLog g;
    g.generation = static_cast<int>(ReadLong(log[i], "generation", p));
    g.evaluations = ReadLong(log[i], "evaluations", p);
    g.best = ReadIndividual(At(log[i], "best", p), p + ".best");
    g.feasible_fraction = ReadExactNumber(At(log[i], "feasible_fraction", p), p);
    g.stall = static_cast<int>(ReadLong(log[i], "stall", p));
    s.log.push_back(std::move(g));
  }
  const Json& stop = At(j, "stop_reason", path);
  RequireThat(stop.is_string(), path + ".stop_reason", "expected a string");
  s.stop_reason = stop.get<std::string>();
  return s;
}

}  // namespace adaptune::tuner
