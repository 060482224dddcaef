#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "adaptune/tuner/ga.h"

namespace adaptune::tuner {

/// What an NLopt run returns. `best` is the best of every point evaluated, by Deb's rules
/// (not NLopt's own pick, so that all algorithms are judged alike). `log` has one row per
/// `block` evaluations (a "generation" of the same size as the GA's population).
struct NloptOutcome {
  Individual best;
  long evaluations = 0;
  std::string stop_reason;  // max_evaluations, max_time_s, xtol, ... or "nlopt: <error>"
  std::vector<GenerationLog> log;
};

/// Called after each logged block with the row just added.
using NloptProgress = std::function<void(const GenerationLog&)>;

/// NLopt's GN_ISRES (Runarsson & Yao's improved stochastic ranking evolution strategy), which
/// takes the constraint natively: objective J, inequality violation <= 0. Serial (NLopt
/// evaluates one point at a time). Deterministic for a seed: nlopt::srand(seed) before the run.
/// @param start one point of the initial population (NLopt draws the others).
NloptOutcome RunIsres(const Problem& p, const Genes& start, int population, long max_evaluations,
                      double max_time_s, std::uint64_t seed, const NloptProgress& progress = {});

/// NLopt's LN_COBYLA from `start` (the best so far until a point beats it), with
/// initial steps `initial_step` times each gene's range and absolute x tolerance `xtol_abs`
/// (gene units). Log rows continue `log_from` (generation numbers and evaluation counts).
NloptOutcome PolishCobyla(const Problem& p, const Individual& start, long max_evaluations,
                          double initial_step, double xtol_abs, double max_time_s, int block,
                          const GenerationLog& log_from, const NloptProgress& progress = {});

}  // namespace adaptune::tuner
