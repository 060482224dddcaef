#include "adaptune/tuner/ga.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "adaptune/tuner/rng.h"

namespace adaptune::tuner {

int GaOptions::elite_count() const {
  // The small offset keeps 0.05 * 20 = 1.0000000000000002 from becoming 2.
  return static_cast<int>(std::ceil(elite_fraction * population - 1e-9));
}

int GaOptions::crossover_count() const {
  return static_cast<int>(std::lround(crossover_fraction * children_per_generation()));
}

void GaOptions::Validate(const std::string& prefix) const {
  auto f = [&](const char* key) { return prefix + "." + key; };
  Require(population >= 4, f("population"), population, f("population") + " >= 4");
  Require(max_generations >= 0, f("max_generations"), max_generations,
          f("max_generations") + " >= 0");
  Require(max_stall_generations >= 0, f("max_stall_generations"), max_stall_generations,
          f("max_stall_generations") + " >= 0");
  Require(function_tolerance >= 0, f("function_tolerance"), function_tolerance,
          f("function_tolerance") + " >= 0");
  Require(max_evaluations == 0 || max_evaluations >= population, f("max_evaluations"),
          max_evaluations,
          f("max_evaluations") + " = 0 (no budget) or >= " + f("population") + " (" +
              std::to_string(population) + ")");
  Require(max_time_s >= 0, f("max_time_s"), max_time_s, f("max_time_s") + " >= 0");
  Require(elite_fraction >= 0 && elite_fraction < 1, f("elite_fraction"), elite_fraction,
          "0 <= " + f("elite_fraction") + " < 1");
  Require(elite_count() < population, f("elite_fraction"), elite_fraction,
          "ceil(" + f("elite_fraction") + " * " + f("population") + ") < " + f("population"));
  Require(crossover_fraction >= 0 && crossover_fraction <= 1, f("crossover_fraction"),
          crossover_fraction, "0 <= " + f("crossover_fraction") + " <= 1");
  Require(tournament_size >= 1 && tournament_size <= population, f("tournament_size"),
          tournament_size, "1 <= " + f("tournament_size") + " <= " + f("population"));
  Require(sbx_eta >= 0, f("sbx_eta"), sbx_eta, f("sbx_eta") + " >= 0");
  Require(heuristic_ratio > 0, f("heuristic_ratio"), heuristic_ratio,
          f("heuristic_ratio") + " > 0");
  Require(mutation_eta >= 0, f("mutation_eta"), mutation_eta, f("mutation_eta") + " >= 0");
  Require(mutation_probability >= 0 && mutation_probability <= 1, f("mutation_probability"),
          mutation_probability, "0 <= " + f("mutation_probability") + " <= 1");
}

namespace {

int ReadInt(JsonReader& r, const std::string& key, double lo, double hi) {
  const double v = r.Number(key);
  RequireThat(std::floor(v) == v, r.PathOf(key), "expected an integer, got " + FormatNumber(v));
  // The value goes in as a double: casting one out of range (1e300) would be undefined.
  Require(v >= lo && v <= hi, r.PathOf(key), v,
          FormatNumber(lo) + " <= " + r.PathOf(key) + " <= " + FormatNumber(hi));
  return static_cast<int>(v);
}

}  // namespace

GaOptions ReadGaOptions(JsonReader& r) {
  GaOptions o;
  o.population = ReadInt(r, "population", 0, 1e6);
  o.max_generations = ReadInt(r, "max_generations", 0, 1e9);
  o.max_stall_generations = ReadInt(r, "max_stall_generations", 0, 1e9);
  o.function_tolerance = r.Number("function_tolerance");
  o.max_evaluations = ReadInt(r, "max_evaluations", 0, 2e9);
  o.max_time_s = r.Number("max_time_s");
  {
    // Seeds are integers in [0, 2^53], the integers a JSON reader that holds numbers as
    // doubles reads back exactly. An integer written in the file is checked exactly
    // (9007199254740993 must not be rounded to 2^53), before any conversion.
    const Json& raw = r.Raw("seed");
    constexpr std::uint64_t kMaxSeed = std::uint64_t{1} << 53;
    if (raw.is_number_unsigned() || raw.is_number_integer()) {
      const bool ok = raw.is_number_unsigned() ? raw.get<std::uint64_t>() <= kMaxSeed
                                               : raw.get<std::int64_t>() >= 0;
      RequireThat(ok, r.PathOf("seed"), "expected an integer in [0, 2^53], got " + raw.dump());
      o.seed = raw.get<std::uint64_t>();
    } else {
      const double s = r.Number("seed");
      RequireThat(std::floor(s) == s && s >= 0 && s <= 9007199254740992.0, r.PathOf("seed"),
                  "expected an integer in [0, 2^53], got " + FormatNumber(s));
      o.seed = static_cast<std::uint64_t>(s);
    }
  }
  o.elite_fraction = r.Number("elite_fraction");
  o.crossover_fraction = r.Number("crossover_fraction");
  o.tournament_size = ReadInt(r, "tournament_size", 0, 1e6);
  {
    const std::string c = r.Choice("crossover", {"sbx", "scattered", "heuristic"});
    o.crossover = c == "sbx"         ? CrossoverKind::kSbx
                  : c == "scattered" ? CrossoverKind::kScattered
                                     : CrossoverKind::kHeuristic;
  }
  o.sbx_eta = r.Number("sbx_eta");
  o.heuristic_ratio = r.Number("heuristic_ratio");
  o.mutation = r.Choice("mutation", {"polynomial", "uniform"}) == "polynomial"
                   ? MutationKind::kPolynomial
                   : MutationKind::kUniform;
  o.mutation_eta = r.Number("mutation_eta");
  o.mutation_probability = r.Number("mutation_probability");
  o.Validate(r.path());
  return o;
}

const char* Name(CrossoverKind k) {
  switch (k) {
    case CrossoverKind::kSbx:
      return "sbx";
    case CrossoverKind::kScattered:
      return "scattered";
    case CrossoverKind::kHeuristic:
      return "heuristic";
  }
  return "?";
}
const char* Name(MutationKind k) {
  return k == MutationKind::kPolynomial ? "polynomial" : "uniform";
}

Json ToJson(const GaOptions& o) {
  return Json{{"population", o.population},
              {"max_generations", o.max_generations},
              {"max_stall_generations", o.max_stall_generations},
              {"function_tolerance", o.function_tolerance},
              {"max_evaluations", o.max_evaluations},
              {"max_time_s", o.max_time_s},
              {"seed", o.seed},
              {"elite_fraction", o.elite_fraction},
              {"crossover_fraction", o.crossover_fraction},
              {"tournament_size", o.tournament_size},
              {"crossover", Name(o.crossover)},
              {"sbx_eta", o.sbx_eta},
              {"heuristic_ratio", o.heuristic_ratio},
              {"mutation", Name(o.mutation)},
              {"mutation_eta", o.mutation_eta},
              {"mutation_probability", o.mutation_probability},
              {"elite_count", o.elite_count()},
              {"crossover_children", o.crossover_count()},
              {"mutation_children", o.children_per_generation() - o.crossover_count()}};
}

std::vector<int> RankOrder(const std::vector<Individual>& pop) {
  std::vector<int> idx(pop.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(),
                   [&](int a, int b) { return DebBetter(pop[a].f, pop[b].f); });
  return idx;
}

bool SignificantlyBetter(const FitnessValue& now, const FitnessValue& ref, double tol) {
  if (!DebBetter(now, ref)) return false;
  if (now.feasible() != ref.feasible()) return true;  // became feasible
  if (now.feasible()) return ref.J - now.J > tol * std::max(1.0, std::abs(ref.J));
  return ref.violation - now.violation > tol * std::max(1.0, ref.violation);
}

namespace {

// Simulated binary crossover with bounds (Deb & Agrawal 1995, as in Deb's NSGA-II code): each
// gene is crossed with probability 1/2; the child takes one of the two offspring values.
Genes Sbx(const Genes& a, const Genes& b, const Bounds& bd, double eta, Rng* rng) {
  Genes c = a;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!rng->Bernoulli(0.5)) continue;
    const double y1 = std::min(a[i], b[i]), y2 = std::max(a[i], b[i]);
    const double lo = bd.lower[i], hi = bd.upper[i];
    const double u = rng->Uniform01();
    const bool second = rng->Bernoulli(0.5);
    if (y2 - y1 <= 1e-14 * std::max(1.0, hi - lo)) {
      c[i] = second ? b[i] : a[i];
      continue;
    }
    auto betaq = [&](double beta) { return SbxSpread(u, beta, eta); };
    const double c1 = 0.5 * ((y1 + y2) - betaq(1.0 + 2.0 * (y1 - lo) / (y2 - y1)) * (y2 - y1));
    const double c2 = 0.5 * ((y1 + y2) + betaq(1.0 + 2.0 * (hi - y2) / (y2 - y1)) * (y2 - y1));
    c[i] = std::clamp(second ? c2 : c1, lo, hi);
  }
  return c;
}

// MATLAB's crossoverscattered: each gene from either parent with probability 1/2.
Genes Scattered(const Genes& a, const Genes& b, Rng* rng) {
  Genes c = a;
  for (size_t i = 0; i < a.size(); ++i)
    if (rng->Bernoulli(0.5)) c[i] = b[i];
  return c;
}

// MATLAB's crossoverheuristic: from the worse parent past the better one,
// child = worse + ratio (better - worse), clipped to the bounds. It moves along the line
// through the parents, which finds the thin feasible regions that axis-wise operators miss.
Genes Heuristic(const Genes& better, const Genes& worse, const Bounds& bd, double ratio) {
  Genes c(better.size());
  for (size_t i = 0; i < c.size(); ++i)
    c[i] = std::clamp(worse[i] + ratio * (better[i] - worse[i]), bd.lower[i], bd.upper[i]);
  return c;
}

}  // namespace

double SbxSpread(double u, double beta, double eta) {
  const double alpha = 2.0 - std::pow(beta, -(eta + 1.0));
  return u <= 1.0 / alpha ? std::pow(u * alpha, 1.0 / (eta + 1.0))
                          : std::pow(1.0 / (2.0 - u * alpha), 1.0 / (eta + 1.0));
}

double PolynomialMutation(double y, double lo, double hi, double eta, Rng* rng) {
  const double range = hi - lo;
  if (range <= 0) return y;
  const double d1 = (y - lo) / range, d2 = (hi - y) / range;
  const double u = rng->Uniform01();
  const double p = 1.0 / (eta + 1.0);
  double dq;
  if (u < 0.5) {
    const double v = 2.0 * u + (1.0 - 2.0 * u) * std::pow(1.0 - d1, eta + 1.0);
    dq = std::pow(v, p) - 1.0;
  } else {
    const double v = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * std::pow(1.0 - d2, eta + 1.0);
    dq = 1.0 - std::pow(v, p);
  }
  return std::clamp(y + dq * range, lo, hi);
}

Ga::Ga(GaOptions options) : options_(std::move(options)) { options_.Validate(); }

GaState Ga::Initialize(const Problem& p, const BatchEvaluator& eval,
                       const std::vector<Genes>& seeds) const {
  const Bounds bd = p.Bounds();
  const int n = bd.size();
  if (static_cast<int>(seeds.size()) > options_.population)
    throw std::invalid_argument("more seed points than the population");
  Rng rng(options_.seed);
  std::vector<Genes> x(options_.population, Genes(n));
  // Every point is drawn, seeded or not, so that seeding does not shift the other draws.
  for (auto& g : x)
    for (int i = 0; i < n; ++i) g[i] = rng.Uniform(bd.lower[i], bd.upper[i]);
  for (size_t s = 0; s < seeds.size(); ++s) {
    if (static_cast<int>(seeds[s].size()) != n)
      throw std::invalid_argument("seed point of the wrong size");
    for (int i = 0; i < n; ++i)
      if (!(seeds[s][i] >= bd.lower[i] && seeds[s][i] <= bd.upper[i]))
        throw std::invalid_argument("seed point outside the bounds in gene " + p.GeneNames()[i]);
    x[s] = seeds[s];
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<FitnessValue> f = eval(p, x);
  GaState s;
  s.seed = options_.seed;
  for (int k = 0; k < options_.population; ++k) s.population.push_back({x[k], f[k]});
  s.evaluations = options_.population;
  s.rng = rng.State();
  const std::vector<int> order = RankOrder(s.population);
  s.stall_reference = s.population[order[0]].f;
  int feasible = 0;
  for (const auto& ind : s.population) feasible += ind.f.feasible();
  s.log.push_back({0, s.evaluations, s.population[order[0]],
                   static_cast<double>(feasible) / options_.population, 0});
  s.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

std::string Ga::StopReason(const GaState& s, double elapsed_s) const {
  const GaOptions& o = options_;
  if (s.generation >= o.max_generations) return "max_generations";
  if (o.max_stall_generations > 0 && s.stall >= o.max_stall_generations)
    return "max_stall_generations";
  if (o.max_evaluations > 0 && s.evaluations + o.children_per_generation() > o.max_evaluations)
    return "max_evaluations";
  if (o.max_time_s > 0 && elapsed_s >= o.max_time_s) return "max_time_s";
  return "";
}

GaState Ga::Evolve(const Problem& p, GaState s, const BatchEvaluator& eval,
                   const Callback& after_generation) const {
  const GaOptions& o = options_;
  const Bounds bd = p.Bounds();
  const int n = bd.size();
  const int P = o.population;
  if (static_cast<int>(s.population.size()) != P)
    throw std::invalid_argument("population size " + std::to_string(s.population.size()) +
                                " differs from tuner.population = " + std::to_string(P));
  // The operators index genes by the bounds' size: a shorter vector would be read past its end.
  for (const auto& ind : s.population)
    if (static_cast<int>(ind.x.size()) != n)
      throw std::invalid_argument("an individual has " + std::to_string(ind.x.size()) +
                                  " genes, the problem has " + std::to_string(n));
  const int E = o.elite_count(), C = o.crossover_count(), M = P - E - C;
  Rng rng(0);
  rng.SetState(s.rng);
  // Every individual evaluated in this call, from the population it starts with: a child that
  // repeats one gets its stored fitness (the same bits an evaluation gives).
  FitnessArchive archive;
  for (const auto& ind : s.population) archive.Add(ind.x, ind.f);
  const long reused_before = s.reused;
  const auto start = std::chrono::steady_clock::now();
  const double elapsed_before = s.elapsed_s;
  auto elapsed = [&] {
    return elapsed_before +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  for (;;) {
    s.stop_reason = StopReason(s, elapsed());
    if (!s.stop_reason.empty()) return s;

    const std::vector<int> order = RankOrder(s.population);
    // Tournament: the best of `tournament_size` ranks drawn with replacement; the population
    // is ranked, so the winner is the smallest rank drawn.
    auto tournament = [&]() -> std::uint64_t {
      std::uint64_t best = rng.Below(P);
      for (int t = 1; t < o.tournament_size; ++t) best = std::min(best, rng.Below(P));
      return best;
    };
    auto genes = [&](std::uint64_t rank) -> const Genes& { return s.population[order[rank]].x; };
    std::vector<Genes> kids;
    kids.reserve(P - E);
    for (int c = 0; c < C; ++c) {
      const std::uint64_t ra = tournament(), rb = tournament();
      const Genes& a = genes(ra);
      const Genes& b = genes(rb);
      switch (o.crossover) {
        case CrossoverKind::kSbx:
          kids.push_back(Sbx(a, b, bd, o.sbx_eta, &rng));
          break;
        case CrossoverKind::kScattered:
          kids.push_back(Scattered(a, b, &rng));
          break;
        case CrossoverKind::kHeuristic:
          // Lower rank = better by Deb's rules.
          kids.push_back(ra <= rb ? Heuristic(a, b, bd, o.heuristic_ratio)
                                  : Heuristic(b, a, bd, o.heuristic_ratio));
          break;
      }
    }
    for (int m = 0; m < M; ++m) {
      Genes g = genes(tournament());
      const std::uint64_t forced = rng.Below(n);
      for (int i = 0; i < n; ++i) {
        const bool mutate = rng.Bernoulli(o.mutation_probability) || i == static_cast<int>(forced);
        if (!mutate) continue;
        g[i] = o.mutation == MutationKind::kPolynomial
                   ? PolynomialMutation(g[i], bd.lower[i], bd.upper[i], o.mutation_eta, &rng)
                   : rng.Uniform(bd.lower[i], bd.upper[i]);
      }
      kids.push_back(std::move(g));
    }
    // The only parallel part: every draw for this generation has been made.
    const std::vector<FitnessValue> f = archive.Evaluate(p, eval, kids);
    s.reused = reused_before + archive.reused();

    std::vector<Individual> next;
    next.reserve(P);
    for (int e = 0; e < E; ++e) next.push_back(s.population[order[e]]);  // stored fitness
    for (size_t k = 0; k < kids.size(); ++k) next.push_back({std::move(kids[k]), f[k]});
    s.population = std::move(next);
    s.evaluations += static_cast<long>(f.size());
    s.generation += 1;
    s.rng = rng.State();

    const std::vector<int> now = RankOrder(s.population);
    const FitnessValue& best = s.population[now[0]].f;
    if (SignificantlyBetter(best, s.stall_reference, o.function_tolerance)) {
      s.stall = 0;
      s.stall_reference = best;
    } else {
      s.stall += 1;
    }
    int feasible = 0;
    for (const auto& ind : s.population) feasible += ind.f.feasible();
    s.log.push_back({s.generation, s.evaluations, s.population[now[0]],
                     static_cast<double>(feasible) / P, s.stall});
    s.elapsed_s = elapsed();
    if (after_generation) after_generation(s);
  }
}

}  // namespace adaptune::tuner
