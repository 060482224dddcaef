#include "adaptune/tuner/nsga2.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/ga.h"
#include "adaptune/tuner/rng.h"
#include "adaptune/tuner/state_json.h"

namespace adaptune::tuner {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
double OrInf(double v) { return std::isnan(v) ? kInf : v; }

}  // namespace

std::vector<MultiObjectiveProblem::Value> MultiObjectiveProblem::EvaluateBatch(
    const std::vector<Genes>& points) const {
  std::vector<Value> out;
  out.reserve(points.size());
  for (const Genes& x : points) out.push_back(Evaluate(x));
  return out;
}

std::vector<std::string> MultiObjectiveProblem::GeneNames() const {
  std::vector<std::string> names;
  for (int i = 0; i < Bounds().size(); ++i) names.push_back("x" + std::to_string(i));
  return names;
}

void Nsga2Options::Validate(const std::string& prefix) const {
  auto f = [&](const char* key) { return prefix + "." + key; };
  Require(population >= 4, f("population"), population, f("population") + " >= 4");
  Require(max_generations >= 0, f("max_generations"), max_generations,
          f("max_generations") + " >= 0");
  Require(crossover_probability >= 0 && crossover_probability <= 1, f("crossover_probability"),
          crossover_probability, "0 <= " + f("crossover_probability") + " <= 1");
  Require(sbx_eta >= 0 && std::isfinite(sbx_eta), f("sbx_eta"), sbx_eta,
          f("sbx_eta") + " >= 0 and finite");
  Require(mutation_eta >= 0 && std::isfinite(mutation_eta), f("mutation_eta"), mutation_eta,
          f("mutation_eta") + " >= 0 and finite");
  Require(mutation_probability >= 0 && mutation_probability <= 1, f("mutation_probability"),
          mutation_probability, "0 <= " + f("mutation_probability") + " <= 1");
}

bool Dominates(const std::vector<double>& a, const std::vector<double>& b) {
  bool better = false;
  for (size_t i = 0; i < a.size(); ++i) {
    const double x = OrInf(a[i]), y = OrInf(b[i]);
    if (x > y) return false;
    if (x < y) better = true;
  }
  return better;
}

std::vector<std::vector<int>> NonDominatedFronts(const std::vector<std::vector<double>>& f) {
  const int n = static_cast<int>(f.size());
  std::vector<std::vector<int>> dominated(n);  // S_p: the points p dominates
  std::vector<int> count(n, 0);                // n_p: how many dominate p
  for (int p = 0; p < n; ++p)
    for (int q = p + 1; q < n; ++q) {
      if (Dominates(f[p], f[q])) {
        dominated[p].push_back(q);
        ++count[q];
      } else if (Dominates(f[q], f[p])) {
        dominated[q].push_back(p);
        ++count[p];
      }
    }
  std::vector<std::vector<int>> fronts;
  std::vector<int> current;
  for (int p = 0; p < n; ++p)
    if (count[p] == 0) current.push_back(p);
  while (!current.empty()) {
    std::vector<int> next;
    for (int p : current)
      for (int q : dominated[p])
        if (--count[q] == 0) next.push_back(q);
    std::sort(next.begin(), next.end());
    fronts.push_back(std::move(current));
    current = std::move(next);
  }
  return fronts;
}

std::vector<double> CrowdingDistance(const std::vector<std::vector<double>>& f,
                                     const std::vector<int>& front) {
  const size_t n = front.size();
  std::vector<double> d(n, 0.0);
  if (n == 0) return d;
  const size_t m = f[front[0]].size();
  std::vector<size_t> order(n);
  for (size_t k = 0; k < m; ++k) {
    std::iota(order.begin(), order.end(), size_t{0});
    auto val = [&](size_t i) { return OrInf(f[front[i]][k]); };
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return val(a) < val(b) || (val(a) == val(b) && front[a] < front[b]);
    });
    const double lo = val(order.front()), hi = val(order.back());
    d[order.front()] = kInf;
    d[order.back()] = kInf;
    if (!(hi > lo) || !std::isfinite(hi - lo)) continue;
    for (size_t i = 1; i + 1 < n; ++i)
      if (std::isfinite(d[order[i]]))
        d[order[i]] += (val(order[i + 1]) - val(order[i - 1])) / (hi - lo);
  }
  return d;
}

namespace {

// HSO: the points (each strictly below ref in every objective) sorted by the last objective;
// between consecutive values of it, the slab's volume is that of the points below it in the
// other objectives.
double HvRecursive(std::vector<std::vector<double>> pts, const std::vector<double>& ref) {
  const size_t d = ref.size();
  if (pts.empty()) return 0.0;
  if (d == 1) {
    double lo = ref[0];
    for (const auto& p : pts) lo = std::min(lo, p[0]);
    return ref[0] - lo;
  }
  if (d == 2) {
    std::sort(pts.begin(), pts.end());
    double hv = 0.0, y = ref[1];
    for (const auto& p : pts)
      if (p[1] < y) {
        hv += (ref[0] - p[0]) * (y - p[1]);
        y = p[1];
      }
    return hv;
  }
  std::sort(pts.begin(), pts.end(),
            [&](const auto& a, const auto& b) { return a[d - 1] < b[d - 1]; });
  const std::vector<double> sub_ref(ref.begin(), ref.end() - 1);
  double hv = 0.0;
  std::vector<std::vector<double>> below;
  for (size_t i = 0; i < pts.size(); ++i) {
    below.emplace_back(pts[i].begin(), pts[i].end() - 1);
    const double top = i + 1 < pts.size() ? pts[i + 1][d - 1] : ref[d - 1];
    if (top > pts[i][d - 1]) hv += HvRecursive(below, sub_ref) * (top - pts[i][d - 1]);
  }
  return hv;
}

}  // namespace

double Hypervolume(const std::vector<std::vector<double>>& points, const std::vector<double>& ref) {
  std::vector<std::vector<double>> pts;
  for (const auto& p : points) {
    if (p.size() != ref.size()) throw std::invalid_argument("Hypervolume: dimension mismatch");
    bool inside = true;
    for (size_t i = 0; i < p.size(); ++i) inside = inside && OrInf(p[i]) < ref[i];
    if (inside) pts.push_back(p);
  }
  return HvRecursive(std::move(pts), ref);
}

double Igd(const std::vector<std::vector<double>>& points,
           const std::vector<std::vector<double>>& reference) {
  if (points.empty() || reference.empty()) return kInf;
  double sum = 0.0;
  for (const auto& r : reference) {
    double best = kInf;
    for (const auto& p : points) {
      double s = 0.0;
      for (size_t i = 0; i < r.size(); ++i) s += (p[i] - r[i]) * (p[i] - r[i]);
      best = std::min(best, s);
    }
    sum += std::sqrt(best);
  }
  return sum / static_cast<double>(reference.size());
}

namespace {

std::vector<std::vector<double>> ObjectivesOf(const std::vector<MoIndividual>& pop) {
  std::vector<std::vector<double>> f;
  f.reserve(pop.size());
  for (const auto& ind : pop) f.push_back(ind.f);
  return f;
}

// Rank (front number) and crowding distance of every member.
struct Ranked {
  std::vector<int> rank;
  std::vector<double> crowding;
  std::vector<std::vector<int>> fronts;
};
Ranked RankAndCrowd(const std::vector<MoIndividual>& pop) {
  const auto f = ObjectivesOf(pop);
  Ranked r;
  r.fronts = NonDominatedFronts(f);
  r.rank.assign(pop.size(), 0);
  r.crowding.assign(pop.size(), 0.0);
  for (size_t k = 0; k < r.fronts.size(); ++k) {
    const std::vector<double> d = CrowdingDistance(f, r.fronts[k]);
    for (size_t i = 0; i < r.fronts[k].size(); ++i) {
      r.rank[r.fronts[k][i]] = static_cast<int>(k);
      r.crowding[r.fronts[k][i]] = d[i];
    }
  }
  return r;
}

// Simulated binary crossover with bounds, two children (Deb's reference code, as pagmo's
// nsga2::sbx_crossover_impl): each gene crossed with probability 1/2 unless the parents agree
// on it; which child gets which offspring value is a coin flip.
void Sbx(const Genes& p1, const Genes& p2, const Bounds& bd, double eta, Rng* rng, Genes* c1,
         Genes* c2) {
  *c1 = p1;
  *c2 = p2;
  for (size_t i = 0; i < p1.size(); ++i) {
    if (!rng->Bernoulli(0.5)) continue;
    if (std::abs(p1[i] - p2[i]) <= 1e-14) continue;
    const double y1 = std::min(p1[i], p2[i]), y2 = std::max(p1[i], p2[i]);
    const double lo = bd.lower[i], hi = bd.upper[i];
    const double u = rng->Uniform01();
    auto betaq = [&](double beta) { return SbxSpread(u, beta, eta); };
    double a = 0.5 * ((y1 + y2) - betaq(1.0 + 2.0 * (y1 - lo) / (y2 - y1)) * (y2 - y1));
    double b = 0.5 * ((y1 + y2) + betaq(1.0 + 2.0 * (hi - y2) / (y2 - y1)) * (y2 - y1));
    a = std::clamp(a, lo, hi);
    b = std::clamp(b, lo, hi);
    if (rng->Bernoulli(0.5)) std::swap(a, b);
    (*c1)[i] = a;
    (*c2)[i] = b;
  }
}

// Deb's bounded polynomial mutation of each gene with probability `pm`.
void Mutate(Genes* g, const Bounds& bd, double eta, double pm, Rng* rng) {
  for (size_t i = 0; i < g->size(); ++i) {
    if (!rng->Bernoulli(pm)) continue;
    (*g)[i] = PolynomialMutation((*g)[i], bd.lower[i], bd.upper[i], eta, rng);
  }
}

// The packed form of a point's values: the objectives then the extras in FitnessValue::extras
// (J = violation = 0).
FitnessValue PackedValue(std::vector<double> objectives, const std::vector<double>& extras) {
  FitnessValue f;
  f.J = 0.0;
  f.violation = 0.0;
  f.extras = std::move(objectives);
  f.extras.insert(f.extras.end(), extras.begin(), extras.end());
  return f;
}

// Adapter onto the single-objective interface, so that the batch goes through BatchEvaluator
// (its arena, its per-point exception handling), each value in PackedValue's form.
class Packed final : public Problem {
 public:
  explicit Packed(const MultiObjectiveProblem& p)
      : p_(p), m_(p.ObjectiveNames().size()), e_(p.ExtraNames().size()) {}
  FitnessValue Fitness(const Genes& genes) const override { return Pack(p_.Evaluate(genes)); }
  std::vector<FitnessValue> BatchFitness(const std::vector<Genes>& points) const override {
    std::vector<MultiObjectiveProblem::Value> v = p_.EvaluateBatch(points);
    if (v.size() != points.size())
      throw std::logic_error(p_.Name() + ": EvaluateBatch gave a wrong number of values");
    std::vector<FitnessValue> out;
    out.reserve(v.size());
    for (auto& one : v) out.push_back(Pack(std::move(one)));
    return out;
  }
  bool HasBatchFitness() const override { return p_.HasEvaluateBatch(); }
  tuner::Bounds Bounds() const override { return p_.Bounds(); }
  std::string Name() const override { return p_.Name(); }
  std::vector<std::string> ExtraNames() const override {
    std::vector<std::string> n = p_.ObjectiveNames();
    for (const auto& e : p_.ExtraNames()) n.push_back(e);
    return n;
  }

 private:
  FitnessValue Pack(MultiObjectiveProblem::Value v) const {
    if (v.objectives.size() != m_ || v.extras.size() != e_)
      throw std::logic_error(p_.Name() + ": wrong number of objectives or extras");
    return PackedValue(std::move(v.objectives), v.extras);
  }

  const MultiObjectiveProblem& p_;
  size_t m_, e_;
};

void Log(Nsga2State* s) {
  s->log.push_back({s->generation, s->evaluations,
                    static_cast<int>(NonDominatedFronts(ObjectivesOf(s->population))[0].size())});
}

void CheckGenes(const Genes& g, const Bounds& bd, const std::string& what) {
  if (static_cast<int>(g.size()) != bd.size())
    throw std::invalid_argument(what + " has " + std::to_string(g.size()) + " genes, the problem " +
                                std::to_string(bd.size()));
  for (int i = 0; i < bd.size(); ++i)
    if (!(g[i] >= bd.lower[i] && g[i] <= bd.upper[i]))
      throw std::invalid_argument(what + " lies outside the bounds in gene " + std::to_string(i));
}

}  // namespace

std::string EvaluateEncoded(const MultiObjectiveProblem& p, const std::string& genes) {
  return EncodeFitness(SafeFitness(Packed(p), DecodeGenes(genes)));
}

std::vector<MoIndividual> EvaluateAll(const MultiObjectiveProblem& p, const BatchEvaluator& eval,
                                      std::vector<Genes> points, FitnessArchive* archive) {
  const Packed packed(p);
  const std::vector<FitnessValue> f =
      archive ? archive->Evaluate(packed, eval, points) : eval(packed, points);
  const size_t m = p.ObjectiveNames().size(), e = p.ExtraNames().size();
  std::vector<MoIndividual> out(points.size());
  for (size_t k = 0; k < points.size(); ++k) {
    MoIndividual& ind = out[k];
    ind.x = std::move(points[k]);
    ind.error = f[k].error;
    if (!ind.error.empty() || f[k].extras.size() != m + e) {
      ind.f.assign(m, kInf);
      ind.extras.assign(e, std::numeric_limits<double>::quiet_NaN());
      if (ind.error.empty()) ind.error = "wrong number of values";
      continue;
    }
    ind.f.assign(f[k].extras.begin(), f[k].extras.begin() + m);
    for (double& v : ind.f) v = OrInf(v);
    ind.extras.assign(f[k].extras.begin() + m, f[k].extras.end());
  }
  return out;
}

std::vector<int> FirstFront(const std::vector<MoIndividual>& pop) {
  const auto f = ObjectivesOf(pop);
  std::vector<int> front = NonDominatedFronts(f)[0];
  std::vector<int> out;
  for (int i : front) {
    bool dup = false;
    for (int j : out) dup = dup || f[i] == f[j];
    if (!dup) out.push_back(i);
  }
  std::stable_sort(out.begin(), out.end(),
                   [&](int a, int b) { return OrInf(f[a][0]) < OrInf(f[b][0]); });
  return out;
}

Nsga2::Nsga2(Nsga2Options options) : options_(std::move(options)) { options_.Validate(); }

Nsga2State Nsga2::Initialize(const MultiObjectiveProblem& p, const BatchEvaluator& eval,
                             const std::vector<Genes>& seeds) const {
  const Bounds bd = p.Bounds();
  const int n = bd.size();
  const int P = options_.population;
  if (static_cast<int>(seeds.size()) > P)
    throw std::invalid_argument("more seed points than the population");
  Rng rng(options_.seed);
  std::vector<Genes> x(P, Genes(n));
  // Every point is drawn, seeded or not, so that seeding does not shift the other draws.
  for (auto& g : x)
    for (int i = 0; i < n; ++i) g[i] = rng.Uniform(bd.lower[i], bd.upper[i]);
  for (size_t s = 0; s < seeds.size(); ++s) {
    CheckGenes(seeds[s], bd, "seed point " + std::to_string(s));
    x[s] = seeds[s];
  }
  const auto t0 = std::chrono::steady_clock::now();
  Nsga2State s;
  s.seed = options_.seed;
  s.population = EvaluateAll(p, eval, std::move(x));
  s.evaluations = P;
  s.rng = rng.State();
  Log(&s);
  s.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

Nsga2State Nsga2::Evolve(const MultiObjectiveProblem& p, Nsga2State s, const BatchEvaluator& eval,
                         const Callback& after_generation) const {
  const Nsga2Options& o = options_;
  const Bounds bd = p.Bounds();
  const int P = o.population;
  if (static_cast<int>(s.population.size()) != P)
    throw std::invalid_argument("population size " + std::to_string(s.population.size()) +
                                " differs from " + std::to_string(P));
  for (const auto& ind : s.population) CheckGenes(ind.x, bd, "an individual");
  Rng rng(0);
  rng.SetState(s.rng);
  // Every point evaluated in this call, from the population it starts with, in Packed's form:
  // a child that repeats one gets its stored values, the bits an evaluation gives (EvaluateAll's
  // NaN-to-inf is idempotent; a member with an error is not kept).
  FitnessArchive archive;
  for (const auto& ind : s.population) {
    FitnessValue f = PackedValue(ind.f, ind.extras);
    f.error = ind.error;
    archive.Add(ind.x, f);
  }
  const long reused_before = s.reused;
  const auto start = std::chrono::steady_clock::now();
  const double elapsed_before = s.elapsed_s;
  while (s.generation < o.max_generations) {
    const Ranked r = RankAndCrowd(s.population);
    // Crowded comparison: lower rank, then larger crowding distance, then the first drawn.
    auto tournament = [&]() -> const Genes& {
      const auto a = static_cast<int>(rng.Below(P)), b = static_cast<int>(rng.Below(P));
      const bool b_wins =
          r.rank[b] < r.rank[a] || (r.rank[b] == r.rank[a] && r.crowding[b] > r.crowding[a]);
      return s.population[b_wins ? b : a].x;
    };
    std::vector<Genes> kids;
    kids.reserve(P + 1);
    while (static_cast<int>(kids.size()) < P) {
      const Genes& a = tournament();
      const Genes& b = tournament();
      Genes c1 = a, c2 = b;
      if (rng.Bernoulli(o.crossover_probability)) Sbx(a, b, bd, o.sbx_eta, &rng, &c1, &c2);
      Mutate(&c1, bd, o.mutation_eta, o.mutation_probability, &rng);
      Mutate(&c2, bd, o.mutation_eta, o.mutation_probability, &rng);
      kids.push_back(std::move(c1));
      kids.push_back(std::move(c2));
    }
    kids.resize(P);
    // The only parallel part: every draw of this generation has been made.
    std::vector<MoIndividual> merged = s.population;
    for (auto& k : EvaluateAll(p, eval, std::move(kids), &archive)) merged.push_back(std::move(k));
    s.reused = reused_before + archive.reused();
    // Elitist survival: whole fronts while they fit, then the last one by crowding distance
    // (descending, ties by index).
    const Ranked m = RankAndCrowd(merged);
    std::vector<int> keep;
    for (const auto& front : m.fronts) {
      if (keep.size() + front.size() <= static_cast<size_t>(P)) {
        keep.insert(keep.end(), front.begin(), front.end());
        continue;
      }
      std::vector<int> last = front;
      std::stable_sort(last.begin(), last.end(),
                       [&](int a, int b) { return m.crowding[a] > m.crowding[b]; });
      last.resize(P - keep.size());
      keep.insert(keep.end(), last.begin(), last.end());
      break;
    }
    std::vector<MoIndividual> next;
    next.reserve(P);
    for (int i : keep) next.push_back(std::move(merged[i]));
    s.population = std::move(next);
    s.evaluations += P;
    s.generation += 1;
    s.rng = rng.State();
    Log(&s);
    s.elapsed_s = elapsed_before +
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (after_generation) after_generation(s);
  }
  return s;
}

// ---- state as JSON ----

using namespace state_json;

Json ToJson(const Nsga2State& s) {
  Json pop = Json::array();
  for (const auto& ind : s.population)
    pop.push_back(Json{{"x", Numbers(ind.x)},
                       {"f", Numbers(ind.f)},
                       {"extras", Numbers(ind.extras)},
                       {"error", ind.error}});
  Json log = Json::array();
  for (const auto& g : s.log)
    log.push_back(Json{{"generation", g.generation},
                       {"evaluations", g.evaluations},
                       {"front_size", g.front_size}});
  return Json{{"seed", s.seed},
              {"generation", s.generation},
              {"evaluations", s.evaluations},
              {"population", pop},
              {"rng", s.rng},
              {"log", log}};
}

Nsga2State Nsga2StateFromJson(const Json& j, const std::string& path) {
  RequireKeys(j, path, {"seed", "generation", "evaluations", "population", "rng", "log"});
  Nsga2State s;
  s.seed = static_cast<std::uint64_t>(ReadCount(j.at("seed"), Sub(path, "seed"), kMaxSeed));
  s.generation =
      static_cast<int>(ReadCount(j.at("generation"), Sub(path, "generation"), kMaxCounter));
  s.evaluations = ReadCount(j.at("evaluations"), Sub(path, "evaluations"), kMaxSeed);
  s.rng = ReadString(j.at("rng"), Sub(path, "rng"));
  const Json& pop = j.at("population");
  RequireThat(pop.is_array(), Sub(path, "population"), "expected an array");
  for (size_t i = 0; i < pop.size(); ++i) {
    const std::string ip = Index(Sub(path, "population"), i);
    RequireKeys(pop[i], ip, {"x", "f", "extras", "error"});
    MoIndividual ind;
    ind.x = ReadNumbers(pop[i].at("x"), ip + ".x");
    for (size_t k = 0; k < ind.x.size(); ++k)
      RequireThat(std::isfinite(ind.x[k]), Index(ip + ".x", k), "expected a finite number");
    ind.f = ReadNumbers(pop[i].at("f"), ip + ".f");
    for (size_t k = 0; k < ind.f.size(); ++k)
      RequireThat(!std::isnan(ind.f[k]), Index(ip + ".f", k), "expected a number or \"inf\"");
    ind.extras = ReadNumbers(pop[i].at("extras"), ip + ".extras");
    ind.error = ReadString(pop[i].at("error"), ip + ".error");
    s.population.push_back(std::move(ind));
  }
  const Json& log = j.at("log");
  RequireThat(log.is_array(), Sub(path, "log"), "expected an array");
  for (size_t i = 0; i < log.size(); ++i) {
    const std::string lp = Index(Sub(path, "log"), i);
    RequireKeys(log[i], lp, {"generation", "evaluations", "front_size"});
    Nsga2Log g;
    g.generation =
        static_cast<int>(ReadCount(log[i].at("generation"), lp + ".generation", kMaxCounter));
    g.evaluations = ReadCount(log[i].at("evaluations"), lp + ".evaluations", kMaxSeed);
    g.front_size =
        static_cast<int>(ReadCount(log[i].at("front_size"), lp + ".front_size", kMaxCounter));
    s.log.push_back(g);
  }
  return s;
}

void CheckState(const Nsga2State& s, const MultiObjectiveProblem& p, const Nsga2Options& o,
                const std::string& path) {
  const Bounds bd = p.Bounds();
  const size_t m = p.ObjectiveNames().size(), e = p.ExtraNames().size();
  RequireThat(s.seed == o.seed, Sub(path, "seed"),
              "is " + std::to_string(s.seed) + ", the run's seed is " + std::to_string(o.seed));
  RequireThat(static_cast<int>(s.population.size()) == o.population, Sub(path, "population"),
              "has " + std::to_string(s.population.size()) + " members, the population is " +
                  std::to_string(o.population));
  for (size_t i = 0; i < s.population.size(); ++i) {
    const MoIndividual& ind = s.population[i];
    const std::string ip = Index(Sub(path, "population"), i);
    RequireThat(
        static_cast<int>(ind.x.size()) == bd.size(), ip + ".x",
        "has " + std::to_string(ind.x.size()) + " genes, the problem " + std::to_string(bd.size()));
    for (int k = 0; k < bd.size(); ++k)
      RequireThat(ind.x[k] >= bd.lower[k] && ind.x[k] <= bd.upper[k], Index(ip + ".x", k),
                  "lies outside the bounds [" + FormatNumber(bd.lower[k]) + ", " +
                      FormatNumber(bd.upper[k]) + "]");
    RequireThat(ind.f.size() == m, ip + ".f", "expected " + std::to_string(m) + " objectives");
    RequireThat(ind.extras.size() == e, ip + ".extras",
                "expected " + std::to_string(e) + " extras");
  }
  RequireThat(s.generation <= o.max_generations, Sub(path, "generation"),
              "is " + std::to_string(s.generation) + ", above the run's max_generations " +
                  std::to_string(o.max_generations));
  RequireThat(s.evaluations == static_cast<long>(o.population) * (s.generation + 1L),
              Sub(path, "evaluations"), "is not population * (generation + 1)");
  RequireThat(s.log.size() == static_cast<size_t>(s.generation) + 1, Sub(path, "log"),
              "expected one entry per generation");
  for (size_t i = 0; i < s.log.size(); ++i)
    RequireThat(
        s.log[i].generation == static_cast<int>(i) &&
            s.log[i].evaluations == static_cast<long>(o.population) * static_cast<long>(i + 1),
        Index(Sub(path, "log"), i), "counters inconsistent with its position");
  try {
    Rng r(0);
    r.SetState(s.rng);
  } catch (const std::exception&) {
    throw ConfigError(Sub(path, "rng"), Sub(path, "rng") + ": not an mt19937_64 state");
  }
}

}  // namespace adaptune::tuner
