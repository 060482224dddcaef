#pragma once
#include <string>
#include <vector>

#include "adaptune/src/closed_loop.h"

namespace adaptune {

enum class SimStatus { kOk, kDiverged };

/// How much of a run to keep: everything, what the tracking cost needs, or only nz.
enum class Record { kAll, kCost, kNz };

/// max |v_i| (0 for an empty vector).
double MaxAbs(const std::vector<double>& v);
/// max |a_i - b_i|; infinity when the lengths differ.
double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b);

/// Sampled signals at every step boundary t_n = n dt (n = 0..N inclusive, or up to the last
/// finite sample of a diverged run).
struct Trajectory {
  std::vector<double> t, r, nz, q, alpha, eta, eta_rate, eta_hat, u_cmd, u_c, nz_m, q_m, lambda_hat,
      theta_nz, theta_q, theta_eI;
  size_t size() const { return nz.size(); }
};

/// The outcome of one closed-loop run, in the spirit of Ceres' Solver::Summary.
struct SimulationResult {
  SimStatus status = SimStatus::kOk;
  std::string message;
  double dt = 0.0;
  double t_end = 0.0;  // s, time of the last sample kept
  int steps = 0;       // integration steps taken
  Trajectory traj;
  LoopSignals final_signals;
  bool ok() const { return status == SimStatus::kOk; }
  std::string Brief() const;
};

const char* Name(SimStatus s);

struct SimOptions {
  double dt = 1e-3;
  double divergence_nz = 50.0;  // g
  Record record = Record::kAll;
  /// Without a pure delay the controllers' model of the channel is tied to the real channel
  /// (its states are the real channel's, bit for bit, so they are not integrated twice). false:
  /// integrate it on its own anyway; the same numbers, slower (a check of the tied kernel).
  bool tie_model_channel = true;
  /// The instruction set of SimulateBatch's lanes (the same bits with each; a test runs each).
  LanesIsa lanes_isa = LanesIsa::kBest;
  /// The instruction set of the single-run kernel (ResolveKernelIsa: kBest, kGeneric or
  /// kAvx512; the same bits with each; a test runs each).
  LanesIsa kernel_isa = LanesIsa::kBest;
};

/// The case's integration options (sim.dt, sim.divergence_nz), keeping `record`.
inline SimOptions OptionsFor(const CaseConfig& cfg, Record record) {
  SimOptions o;
  o.dt = cfg.sim.dt;
  o.divergence_nz = cfg.sim.divergence_nz;
  o.record = record;
  return o;
}

/// Fixed-step classical RK4 over the command samples `r` (r[n] held through step n, so the run
/// lasts (r.size() - 1) dt). u_cmd is evaluated from each stage's state; the pure delay reads
/// the record of u_cmd at step boundaries. After each step the adaptive parameters are
/// clipped. A non-finite state or |nz| > divergence_nz ends the run with status kDiverged.
SimulationResult Simulate(const ClosedLoop& loop, const std::vector<double>& r,
                          const SimOptions& options);

/// Runs every loops[i] over its command samples *r[i] (a run may have its own horizon) and
/// returns what Simulate(*loops[i], *r[i], options) returns, bit for bit, in loops' order: the
/// loops that share a kernel (LoopBase::BatchesWith: controller type and form, channel order 3..7,
/// tied or not) run `width` at a time in lockstep lanes (src/lanes.h), the others one by one. A
/// lane that diverges or finishes drops out; the others go on. width: 1 (one by one), 2, 4 or 8
/// (at most one register of the CPU's instruction set per kernel: LanesFor); 0: BestBatchWidth()
/// (8 with AVX-512, 4 with AVX2, else 2). Serial; the results do not depend on width or on how
/// the loops are grouped. @throws std::invalid_argument if r.size() != loops.size() or width is
/// not 0, 1, 2, 4 or 8, or options.lanes_isa or options.kernel_isa names an instruction set
/// this CPU (or that kernel) lacks.
std::vector<SimulationResult> SimulateBatch(const std::vector<const ClosedLoop*>& loops,
                                            const std::vector<const std::vector<double>*>& r,
                                            const SimOptions& options, int width = 0);
/// The same with one command for every loop.
std::vector<SimulationResult> SimulateBatch(const std::vector<const ClosedLoop*>& loops,
                                            const std::vector<double>& r, const SimOptions& options,
                                            int width = 0);

/// Number of steps for `horizon` seconds at `dt`.
int StepsFor(double horizon, double dt);

/// Convenience: sample `command` over `horizon` with the case's dt and run `loop`.
SimulationResult Simulate(const ClosedLoop& loop, const CaseConfig& cfg, const CommandSpec& command,
                          double horizon, Record record);

}  // namespace adaptune
