#include "src/simulator.h"

#include <array>
#include <cmath>
#include <sstream>

namespace adaptune {

const char* Name(SimStatus s) { return s == SimStatus::kOk ? "ok" : "diverged"; }

std::string SimulationResult::Brief() const {
  std::ostringstream os;
  os << Name(status) << ": " << steps << " steps of " << dt << " s, t_end = " << t_end << " s";
  if (!message.empty()) os << " (" << message << ")";
  return os.str();
}

int StepsFor(double horizon, double dt) { return static_cast<int>(std::lround(horizon / dt)); }

namespace {

void Reserve(Trajectory* tr, size_t n, Record rec) {
  tr->nz.reserve(n);
  if (rec == Record::kNz) return;
  tr->u_cmd.reserve(n);
  if (rec == Record::kCost) return;
  for (auto* v :
       {&tr->t, &tr->r, &tr->q, &tr->alpha, &tr->eta, &tr->eta_rate, &tr->eta_hat, &tr->u_c,
        &tr->nz_m, &tr->q_m, &tr->lambda_hat, &tr->theta_nz, &tr->theta_q, &tr->theta_eI})
    v->reserve(n);
}

void Append(Trajectory* tr, double t, double r, const LoopSignals& s, Record rec) {
  tr->nz.push_back(s.nz);
  if (rec == Record::kNz) return;
  tr->u_cmd.push_back(s.u_cmd);
  if (rec == Record::kCost) return;
  tr->t.push_back(t);
  tr->r.push_back(r);
  tr->q.push_back(s.q);
  tr->alpha.push_back(s.alpha);
  tr->eta.push_back(s.eta);
  tr->eta_rate.push_back(s.eta_rate);
  tr->eta_hat.push_back(s.eta_hat);
  tr->u_c.push_back(s.u_c);
  tr->nz_m.push_back(s.nz_m);
  tr->q_m.push_back(s.q_m);
  tr->lambda_hat.push_back(s.lambda_hat);
  tr->theta_nz.push_back(s.theta[0]);
  tr->theta_q.push_back(s.theta[1]);
  tr->theta_eI.push_back(s.theta[2]);
}

// One straight-line kernel per controller kind K and channel order O (O = 0: any order, read at
// run time). With O fixed, the state has a compile-time size, every loop below is unrolled and
// the offsets of the subsystems are constants.
template <ControllerKind K, int O>
SimulationResult Run(const ClosedLoop& loop, const std::vector<double>& r, const SimOptions& opt) {
  constexpr int kCapacity = O > 0 ? MakeLayout(K, O).size : kMaxStates;
  const int ns = O > 0 ? kCapacity : loop.num_states();
  using Vec = std::array<double, kCapacity>;

  SimulationResult res;
  res.dt = opt.dt;
  const int N = static_cast<int>(r.size()) - 1;
  const double h = opt.dt;
  const double h2 = 0.5 * h;
  const double h6 = h / 6.0;
  Reserve(&res.traj, N + 1, opt.record);
  DelayLine delay(loop.tau(), h, N + 1);
  const bool delayed = delay.active();

  Vec x{}, k1{}, k2{}, k3{}, k4{}, xs{};
  const State x0 = loop.InitialState();
  for (int i = 0; i < ns; ++i) x[i] = x0[i];
  LoopSignals s0, s;
  for (int n = 0;; ++n) {
    const double t = n * h;
    const double rn = r[n];
    loop.Evaluate<K, O>(x.data(), rn, &s0);
    double sum = 0.0;  // one sum tells whether any state is non-finite
    for (int i = 0; i < ns; ++i) sum += x[i];
    const bool finite = std::isfinite(sum) && std::isfinite(s0.nz) && std::isfinite(s0.u_cmd);
    if (!finite || std::abs(s0.nz) > opt.divergence_nz) {
      res.status = SimStatus::kDiverged;
      std::ostringstream os;
      if (!finite) {
        os << "non-finite state at t = " << t << " s";
      } else {
        os << "|nz| = " << std::abs(s0.nz) << " g exceeded " << opt.divergence_nz
           << " g at t = " << t << " s";
      }
      res.message = os.str();
      break;
    }
    if (delayed) delay.Push(s0.u_cmd);
    // Stage 1 at t_n; its eta_rate belongs to the sample.
    loop.Derivatives<K, O>(x.data(), rn, delayed ? delay.At(n, 0.0) : s0.u_cmd, &s0, k1.data());
    Append(&res.traj, t, rn, s0, opt.record);
    res.t_end = t;
    res.final_signals = s0;
    if (n == N) break;

    for (int i = 0; i < ns; ++i) xs[i] = x[i] + h2 * k1[i];
    loop.Evaluate<K, O>(xs.data(), rn, &s);
    loop.Derivatives<K, O>(xs.data(), rn, delayed ? delay.At(n, 0.5) : s.u_cmd, &s, k2.data());
    for (int i = 0; i < ns; ++i) xs[i] = x[i] + h2 * k2[i];
    loop.Evaluate<K, O>(xs.data(), rn, &s);
    loop.Derivatives<K, O>(xs.data(), rn, delayed ? delay.At(n, 0.5) : s.u_cmd, &s, k3.data());
    for (int i = 0; i < ns; ++i) xs[i] = x[i] + h * k3[i];
    loop.Evaluate<K, O>(xs.data(), rn, &s);
    loop.Derivatives<K, O>(xs.data(), rn, delayed ? delay.At(n, 1.0) : s.u_cmd, &s, k4.data());
    for (int i = 0; i < ns; ++i) x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    loop.Project<K, O>(x.data());
    res.steps = n + 1;
  }
  return res;
}

template <ControllerKind K>
SimulationResult RunKind(const ClosedLoop& loop, const std::vector<double>& r,
                         const SimOptions& opt) {
  // The orders a short-period input channel has in practice (the paper's is 5); others run
  // through the general kernel.
  switch (loop.channel().order()) {
    case 3:
      return Run<K, 3>(loop, r, opt);
    case 4:
      return Run<K, 4>(loop, r, opt);
    case 5:
      return Run<K, 5>(loop, r, opt);
    case 6:
      return Run<K, 6>(loop, r, opt);
    case 7:
      return Run<K, 7>(loop, r, opt);
    default:
      return Run<K, 0>(loop, r, opt);
  }
}

}  // namespace

SimulationResult Simulate(const ClosedLoop& loop, const std::vector<double>& r,
                          const SimOptions& opt) {
  switch (loop.kind()) {
    case ControllerKind::kDesired:  // the same kernel: only the plant's numbers differ
    case ControllerKind::kBaseline:
      return RunKind<ControllerKind::kBaseline>(loop, r, opt);
    case ControllerKind::kMrac:
      return RunKind<ControllerKind::kMrac>(loop, r, opt);
    case ControllerKind::kL1:
      return RunKind<ControllerKind::kL1>(loop, r, opt);
  }
  return {};
}

SimulationResult Simulate(const ClosedLoop& loop, const CaseConfig& cfg, const CommandSpec& command,
                          double horizon, Record record) {
  const int steps = StepsFor(horizon, cfg.sim.dt);
  const SimOptions opt = OptionsFor(cfg, record);
  return Simulate(loop, command.Sample(cfg.sim.dt, steps), opt);
}

}  // namespace adaptune
