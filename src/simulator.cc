#include "src/simulator.h"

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

}  // namespace

SimulationResult Simulate(const ClosedLoop& loop, const std::vector<double>& r,
                          const SimOptions& opt) {
  SimulationResult res;
  res.dt = opt.dt;
  const int N = static_cast<int>(r.size()) - 1;
  const double h = opt.dt;
  Reserve(&res.traj, N + 1, opt.record);
  DelayLine delay(loop.tau(), h, N + 1);

  State x = loop.InitialState();
  State k1, k2, k3, k4, xs;
  LoopSignals s0, s;
  for (int n = 0;; ++n) {
    const double t = n * h;
    const double rn = r[n];
    loop.Evaluate(x, rn, &s0);
    // One vectorised sum tells whether any state is non-finite.
    const bool finite = std::isfinite(x.sum()) && std::isfinite(s0.nz) && std::isfinite(s0.u_cmd);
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
    if (delay.active()) delay.Push(s0.u_cmd);
    // Stage 1 at t_n; its eta_rate belongs to the sample.
    loop.Derivatives(x, rn, delay.active() ? delay.At(n, 0.0) : s0.u_cmd, &s0, &k1);
    Append(&res.traj, t, rn, s0, opt.record);
    res.t_end = t;
    res.final_signals = s0;
    if (n == N) break;

    // The stage combinations as plain loops over the active states (the State type has a
    // fixed capacity; only the first n entries are used).
    const int ns = loop.num_states();
    xs.resize(ns);
    for (int i = 0; i < ns; ++i) xs[i] = x[i] + 0.5 * h * k1[i];
    loop.Evaluate(xs, rn, &s);
    loop.Derivatives(xs, rn, delay.active() ? delay.At(n, 0.5) : s.u_cmd, &s, &k2);
    for (int i = 0; i < ns; ++i) xs[i] = x[i] + 0.5 * h * k2[i];
    loop.Evaluate(xs, rn, &s);
    loop.Derivatives(xs, rn, delay.active() ? delay.At(n, 0.5) : s.u_cmd, &s, &k3);
    for (int i = 0; i < ns; ++i) xs[i] = x[i] + h * k3[i];
    loop.Evaluate(xs, rn, &s);
    loop.Derivatives(xs, rn, delay.active() ? delay.At(n, 1.0) : s.u_cmd, &s, &k4);
    const double h6 = h / 6.0;
    for (int i = 0; i < ns; ++i) x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    loop.Project(&x);
    res.steps = n + 1;
  }
  return res;
}

SimulationResult Simulate(const ClosedLoop& loop, const CaseConfig& cfg, const CommandSpec& command,
                          double horizon, Record record) {
  const int steps = StepsFor(horizon, cfg.sim.dt);
  SimOptions opt;
  opt.dt = cfg.sim.dt;
  opt.divergence_nz = cfg.sim.divergence_nz;
  opt.record = record;
  return Simulate(loop, command.Sample(cfg.sim.dt, steps), opt);
}

}  // namespace adaptune
