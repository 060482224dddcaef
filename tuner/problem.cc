#include "adaptune/tuner/problem.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

#include "adaptune/src/lanes.h"
#include "adaptune/src/simulate_in_tasks.h"

namespace adaptune::tuner {
namespace {

double OrInf(double v) { return std::isnan(v) ? std::numeric_limits<double>::infinity() : v; }

}  // namespace

bool DebBetter(const FitnessValue& a, const FitnessValue& b) {
  const double va = OrInf(a.violation), vb = OrInf(b.violation);
  const bool fa = va <= 0.0, fb = vb <= 0.0;
  if (fa != fb) return fa;
  if (fa) return OrInf(a.J) < OrInf(b.J);
  return va < vb;
}

std::vector<std::string> Problem::GeneNames() const {
  std::vector<std::string> names;
  for (int i = 0; i < Bounds().size(); ++i) names.push_back("x" + std::to_string(i));
  return names;
}

std::vector<FitnessValue> Problem::BatchFitness(const std::vector<Genes>& points) const {
  std::vector<FitnessValue> out;
  out.reserve(points.size());
  for (const Genes& x : points) out.push_back(Fitness(x));
  return out;
}

namespace {

FitnessValue NanToInf(FitnessValue f) {
  if (std::isnan(f.J)) f.J = std::numeric_limits<double>::infinity();
  if (std::isnan(f.violation)) f.violation = std::numeric_limits<double>::infinity();
  return f;
}

}  // namespace

std::vector<FitnessValue> SafeBatchFitness(const Problem& p, const std::vector<Genes>& points) {
  std::vector<FitnessValue> out;
  try {
    out = p.BatchFitness(points);
  } catch (...) {
    CountBatchFallback();
    out.clear();
    for (const Genes& x : points) out.push_back(SafeFitness(p, x));
    return out;
  }
  if (out.size() != points.size())
    throw std::logic_error(p.Name() + ": BatchFitness returned " + std::to_string(out.size()) +
                           " values for " + std::to_string(points.size()) + " points");
  for (FitnessValue& f : out) f = NanToInf(std::move(f));
  return out;
}

FitnessValue SafeFitness(const Problem& p, const Genes& genes) {
  try {
    return NanToInf(p.Fitness(genes));
  } catch (const std::exception& e) {
    FitnessValue f;
    f.error = e.what();
    f.extras.assign(p.ExtraNames().size(), std::numeric_limits<double>::quiet_NaN());
    return f;
  } catch (...) {
    FitnessValue f;
    f.error = "unknown exception";
    f.extras.assign(p.ExtraNames().size(), std::numeric_limits<double>::quiet_NaN());
    return f;
  }
}

std::vector<std::uint64_t> FitnessArchive::Key(const Genes& x) {
  std::vector<std::uint64_t> k(x.size());
  for (size_t i = 0; i < x.size(); ++i) k[i] = std::bit_cast<std::uint64_t>(x[i]);
  return k;
}

void FitnessArchive::Add(const Genes& x, const FitnessValue& f) {
  if (f.error.empty()) known_.emplace(Key(x), f);
}

const FitnessValue* FitnessArchive::Find(const Genes& x) const {
  const auto it = known_.find(Key(x));
  return it == known_.end() ? nullptr : &it->second;
}

std::vector<FitnessValue> FitnessArchive::Evaluate(const Problem& p, const BatchEvaluator& eval,
                                                   const std::vector<Genes>& points) {
  std::vector<FitnessValue> out(points.size());
  // Each point's source: -1 taken from the archive, else its index among the evaluated points.
  std::vector<long> source(points.size(), -1);
  std::map<std::vector<std::uint64_t>, long> fresh;  // genes evaluated in this batch
  std::vector<Genes> todo;
  for (size_t i = 0; i < points.size(); ++i) {
    if (const FitnessValue* f = Find(points[i])) {
      out[i] = *f;
      continue;
    }
    const auto [it, added] = fresh.emplace(Key(points[i]), static_cast<long>(todo.size()));
    if (added) todo.push_back(points[i]);
    source[i] = it->second;
  }
  const long reused = static_cast<long>(points.size() - todo.size());
  if (todo.empty()) {
    reused_ += reused;
    return out;
  }
  const std::vector<FitnessValue> f = eval(p, todo);
  if (f.size() != todo.size())
    throw std::logic_error("FitnessArchive: the evaluator gave " + std::to_string(f.size()) +
                           " values for " + std::to_string(todo.size()) + " points");
  // Counted once the batch is through, so that an evaluator that throws leaves them as they were.
  reused_ += reused;
  evaluated_ += static_cast<long>(todo.size());
  for (size_t i = 0; i < points.size(); ++i)
    if (source[i] >= 0) out[i] = f[source[i]];
  for (size_t k = 0; k < todo.size(); ++k) Add(todo[k], f[k]);
  return out;
}

std::vector<FitnessValue> BatchEvaluator::operator()(const Problem& p,
                                                     const std::vector<Genes>& points) const {
  if (remote_) {
    std::vector<std::string> items;
    items.reserve(points.size());
    for (const Genes& x : points) items.push_back(EncodeGenes(x));
    const std::vector<std::string> results = remote_(items);
    if (results.size() != points.size())
      throw std::runtime_error("a remote batch returned " + std::to_string(results.size()) +
                               " results for " + std::to_string(points.size()) + " points");
    std::vector<FitnessValue> out;
    out.reserve(points.size());
    for (const std::string& r : results) out.push_back(DecodeFitness(r));
    return out;
  }
  std::vector<FitnessValue> out(points.size());
  // Each task writes only its own slot; grain 1 because one point costs tens of ms. A Fitness
  // may itself run tasks (the tuning problem does), which the arena's threads share.
  auto body = [&] {
    if (p.HasBatchFitness() && points.size() > 1) {
      out = SafeBatchFitness(p, points);
      return;
    }
    if (threads_ == 1 || points.size() <= 1) {
      for (size_t i = 0; i < points.size(); ++i) out[i] = SafeFitness(p, points[i]);
      return;
    }
    oneapi::tbb::parallel_for(oneapi::tbb::blocked_range<size_t>(0, points.size(), 1),
                              [&](const oneapi::tbb::blocked_range<size_t>& r) {
                                for (size_t i = r.begin(); i != r.end(); ++i)
                                  out[i] = SafeFitness(p, points[i]);
                              });
  };
  if (threads_ <= 0) {
    body();
  } else {
    // Also for 1 thread: the arena keeps any task a Fitness starts on the caller's thread.
    oneapi::tbb::task_arena arena(threads_);
    arena.execute(body);
  }
  return out;
}

void ForEachGroup(size_t n, size_t size, const std::function<void(size_t, size_t)>& group) {
  if (size == 0) throw std::invalid_argument("ForEachGroup: size 0");
  oneapi::tbb::parallel_for(size_t{0}, (n + size - 1) / size,
                            [&](size_t g) { group(g * size, std::min(n, (g + 1) * size)); });
}

size_t BatchGroupSize() { return 3 * static_cast<size_t>(BestBatchWidth()); }

std::string EncodeGenes(const Genes& x) { return ByteWriter().PutDoubles(x).str(); }

Genes DecodeGenes(const std::string& bytes) {
  ByteReader r(bytes);
  Genes x = r.GetDoubles();
  if (!r.done()) throw std::runtime_error("a point's bytes are too long");
  return x;
}

std::string EncodeFitness(const FitnessValue& f) {
  return ByteWriter().Put(f.J).Put(f.violation).PutDoubles(f.extras).PutString(f.error).str();
}

FitnessValue DecodeFitness(const std::string& bytes) {
  ByteReader r(bytes);
  FitnessValue f;
  f.J = r.Get<double>();
  f.violation = r.Get<double>();
  f.extras = r.GetDoubles();
  f.error = r.GetString();
  if (!r.done()) throw std::runtime_error("a fitness' bytes are too long");
  return f;
}

}  // namespace adaptune::tuner
