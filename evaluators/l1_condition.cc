#include "adaptune/evaluators/l1_condition.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <unsupported/Eigen/MatrixFunctions>

#include "adaptune/evaluators/lti_balance.h"
#include "adaptune/src/controllers/l1.h"
#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/input_channel.h"
#include "adaptune/src/reference_model.h"

namespace adaptune {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Exact propagation from a grid point: e^{As} x0 and int_0^s e^{A sigma} x0 d sigma, from the
// exponential of the augmented matrix [[A, x0], [0, 0]] s.
class Segment {
 public:
  Segment(const MatrixXd& A, const VectorXd& x0) : n_(static_cast<int>(A.rows())) {
    M_ = MatrixXd::Zero(n_ + 1, n_ + 1);
    M_.topLeftCorner(n_, n_) = A;
    M_.topRightCorner(n_, 1) = x0;
  }
  void At(double s, VectorXd* x, VectorXd* integral) const {
    // exp([[A, x0], [0, 0]] s) = [[e^{As}, int_0^s e^{A sigma} x0], [0, 1]].
    const MatrixXd E = (M_ * s).exp();
    *integral = E.topRightCorner(n_, 1);
    *x = E.topLeftCorner(n_, n_) * M_.topRightCorner(n_, 1);
  }

 private:
  int n_;
  MatrixXd M_;
};

// Safeguarded Newton for a zero of f in [a, b] with f(a) f(b) < 0; fd(s) returns (f, f').
template <class F>
double FindZero(F fd, double a, double b, double fa, double fb) {
  double s = a - fa * (b - a) / (fb - fa);  // secant start
  if (!(s > a && s < b)) s = 0.5 * (a + b);
  const double width = b - a;
  for (int it = 0; it < 100; ++it) {
    const auto [f, df] = fd(s);
    if (f == 0.0) return s;
    if ((f < 0.0) == (fa < 0.0)) {
      a = s;
      fa = f;
    } else {
      b = s;
    }
    double next = df != 0.0 ? s - f / df : 0.5 * (a + b);
    if (!(next > a && next < b)) next = 0.5 * (a + b);
    const double step = std::abs(next - s);
    s = next;
    if (step <= 1e-15 * width || b - a <= 4.0 * std::numeric_limits<double>::epsilon() * width)
      break;
  }
  return s;
}

std::string Fmt(double v) {
  std::ostringstream s;
  s.precision(8);
  s << v;
  return s.str();
}

}  // namespace

void L1NormOptions::Validate() const {
  if (!(max_rotation > 0.0 && max_rotation <= 1.0))
    throw std::invalid_argument("L1NormOptions.max_rotation must be in (0, 1]");
  if (!(max_step > 0.0)) throw std::invalid_argument("L1NormOptions.max_step must be > 0");
  if (!(rel_tol > 0.0 && rel_tol < 1.0))
    throw std::invalid_argument("L1NormOptions.rel_tol must be in (0, 1)");
  if (!(max_time > 0.0)) throw std::invalid_argument("L1NormOptions.max_time must be > 0");
  if (!(max_steps >= 1)) throw std::invalid_argument("L1NormOptions.max_steps must be >= 1");
}

L1NormResult L1Norm(const StateSpace& sys, const L1NormOptions& opt) {
  opt.Validate();
  if (sys.B.cols() != 1) throw std::invalid_argument("L1Norm needs a single-input system");
  const int n = sys.states();
  const int p = static_cast<int>(sys.C.rows());
  L1NormResult res;
  res.rows.assign(p, 0.0);
  res.tail_bound.assign(p, 0.0);
  for (int r = 0; r < p; ++r) res.rows[r] = std::abs(sys.D(r, 0));
  if (n == 0) {
    res.converged = true;
    for (double v : res.rows) res.norm = std::max(res.norm, v);
    return res;
  }

  const StateSpace bal = Balance(sys);
  const MatrixXd& A = bal.A;
  const VectorXd B = bal.B.col(0);
  const MatrixXd& C = bal.C;

  const Eigen::VectorXcd ev = A.eigenvalues();
  double rho = 0.0, slowest = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    if (!(ev[i].real() < 0.0))
      throw std::invalid_argument("L1Norm needs a stable system (eigenvalue " + Fmt(ev[i].real()) +
                                  " + " + Fmt(ev[i].imag()) + "j)");
    rho = std::max(rho, std::abs(ev[i]));
    slowest = std::min(slowest, -ev[i].real());
  }
  const double h = std::min(opt.max_step, opt.max_rotation / rho);
  const double mu = 0.5 * slowest;
  res.step_s = h;

  // Phi = e^{Ah} and Gamma = int_0^h e^{As} ds from exp([[A, I], [0, 0]] h).
  MatrixXd aug = MatrixXd::Zero(2 * n, 2 * n);
  aug.topLeftCorner(n, n) = A;
  aug.topRightCorner(n, n) = MatrixXd::Identity(n, n);
  const MatrixXd E = (aug * h).exp();
  const MatrixXd Phi = E.topLeftCorner(n, n);
  const MatrixXd Gamma = E.topRightCorner(n, n);

  // Tail bound: V = x'Px with (A + mu I)'P + P(A + mu I) = -I decays at least as e^{-2 mu t},
  // and |c x| <= sqrt(c P^-1 c') sqrt(V). Check the residual so that the bound is not built on
  // an inaccurate P: with residual norm e < 1, V' <= -(1 - e)|x|^2 - 2 mu V <= -2 mu V.
  const MatrixXd As = A + mu * MatrixXd::Identity(n, n);
  const MatrixXd P = SolveLyapunov<MatrixXd>(As, MatrixXd::Identity(n, n));
  const MatrixXd resid = As.transpose() * P + P * As + MatrixXd::Identity(n, n);
  const Eigen::LLT<MatrixXd> llt(P);
  if (llt.info() != Eigen::Success || resid.operatorNorm() > 0.5)
    throw std::runtime_error("L1Norm: the Lyapunov solve for the tail bound is inaccurate");
  std::vector<double> tail_coef(p);
  for (int r = 0; r < p; ++r) {
    const VectorXd c = C.row(r).transpose();
    tail_coef[r] = std::sqrt(std::max(0.0, c.dot(llt.solve(c)))) / mu;
  }

  const MatrixXd CA = C * A;
  const MatrixXd CA2 = CA * A;
  std::vector<double> acc(p, 0.0);
  VectorXd x = B;
  VectorXd g0 = C * x, d0 = CA * x;
  // In double first: a tiny max_rotation makes max_time / h larger than a long.
  const long max_steps =
      static_cast<long>(std::min(std::ceil(opt.max_time / h), static_cast<double>(opt.max_steps)));
  VectorXd xs, integ;
  for (long k = 0; k < max_steps; ++k) {
    const VectorXd x1 = Phi * x;
    const VectorXd full = C * (Gamma * x);  // int over the interval, per row
    const VectorXd g1 = C * x1, d1 = CA * x1;
    std::unique_ptr<Segment> seg;
    for (int r = 0; r < p; ++r) {
      std::vector<double> roots;
      auto g_and_dg = [&](double s) {
        if (!seg) seg = std::make_unique<Segment>(A, x);
        seg->At(s, &xs, &integ);
        return std::pair<double, double>(C.row(r).dot(xs), CA.row(r).dot(xs));
      };
      auto dg_and_ddg = [&](double s) {
        if (!seg) seg = std::make_unique<Segment>(A, x);
        seg->At(s, &xs, &integ);
        return std::pair<double, double>(CA.row(r).dot(xs), CA2.row(r).dot(xs));
      };
      if ((g0[r] < 0.0 && g1[r] > 0.0) || (g0[r] > 0.0 && g1[r] < 0.0)) {
        roots.push_back(FindZero(g_and_dg, 0.0, h, g0[r], g1[r]));
      } else if (g0[r] != 0.0 && (g0[r] > 0.0) == (g1[r] > 0.0) &&
                 ((g0[r] > 0.0 && d0[r] < 0.0 && d1[r] > 0.0) ||
                  (g0[r] < 0.0 && d0[r] > 0.0 && d1[r] < 0.0))) {
        // An interior extremum heading towards zero: does it cross?
        const double se = FindZero(dg_and_ddg, 0.0, h, d0[r], d1[r]);
        const double ge = g_and_dg(se).first;
        if ((ge > 0.0) != (g0[r] > 0.0) && ge != 0.0) {
          roots.push_back(FindZero(g_and_dg, 0.0, se, g0[r], ge));
          roots.push_back(FindZero(g_and_dg, se, h, ge, g1[r]));
        }
      }
      if (roots.empty()) {
        acc[r] += std::abs(full[r]);
      } else {
        double prev = 0.0;
        for (double s : roots) {
          seg->At(s, &xs, &integ);
          const double v = C.row(r).dot(integ);
          acc[r] += std::abs(v - prev);
          prev = v;
        }
        acc[r] += std::abs(full[r] - prev);
        res.sign_changes += static_cast<long>(roots.size());
      }
    }
    x = x1;
    g0 = g1;
    d0 = d1;
    res.steps = k + 1;
    if ((k & 15) == 15 || k + 1 == max_steps) {
      const double v = std::sqrt(std::max(0.0, x.dot(P * x)));
      bool all = true;
      for (int r = 0; r < p; ++r) {
        res.tail_bound[r] = tail_coef[r] * v;
        if (!(res.tail_bound[r] <= opt.rel_tol * acc[r])) all = false;
      }
      if (all) {
        res.converged = true;
        break;
      }
    }
  }
  res.horizon_s = res.steps * h;
  res.norm = 0.0;
  res.error_bound = 0.0;
  for (int r = 0; r < p; ++r) {
    res.rows[r] += acc[r];
    res.norm = std::max(res.norm, res.rows[r]);
    res.error_bound = std::max(res.error_bound, res.tail_bound[r]);
  }
  return res;
}

std::string L1NormResult::Brief() const {
  std::ostringstream s;
  s.precision(8);
  s << norm << " (rows";
  for (double v : rows) s << ' ' << v;
  s << "; tail bound " << error_bound << " after " << horizon_s << " s, step " << step_s << " s"
    << (converged ? "" : ", NOT CONVERGED") << ")";
  return s.str();
}

StateSpace ReferenceInputResponse(const CaseConfig& cfg) {
  const ReferenceModel ref =
      ReferenceModel::Build(cfg.design, cfg.plant.V / cfg.plant.g, cfg.baseline, cfg.Q0);
  StateSpace H;
  H.A = ref.A_M;
  H.B = ref.b;
  H.C = MatrixXd::Identity(3, 3);
  H.D = MatrixXd::Zero(3, 1);
  return H;
}

L1ConditionReport L1Condition(const CaseConfig& cfg, const L1NormOptions& opt) {
  L1ConditionReport rep;
  rep.alpha = cfg.projection.theta_max.cwiseAbs().sum();
  rep.lambda_ratio = cfg.projection.lambda_max / cfg.projection.lambda_min;
  rep.k = ParamsOf<controllers::L1>(cfg).k;
  const StateSpace H = ReferenceInputResponse(cfg);
  rep.H = L1Norm(H, opt);
  const StateSpace channel = InputChannel::FromParams(cfg.input).ToStateSpace();

  auto add = [&](const std::string& name, const std::string& description, double lambda_hat,
                 double bandwidth, const StateSpace& c_of_s) {
    InputDynamicsCondition c;
    c.name = name;
    c.description = description;
    c.lambda_hat = lambda_hat;
    c.filter_bandwidth_rad_s = bandwidth;
    StateSpace cm1 = c_of_s;
    cm1.D(0, 0) -= 1.0;
    c.C_minus_1 = L1Norm(cm1, opt);
    c.G = L1Norm(Series(cm1, H), opt);
    c.known = c.G.norm * rep.alpha;
    c.unknown = rep.H.norm * c.C_minus_1.norm * rep.lambda_ratio * rep.alpha;
    rep.cases.push_back(std::move(c));
  };
  add("mrac", "C(s) = modelled input channel (structural filter, Pade, actuator)", 1.0, 0.0,
      channel);
  const double lams[3] = {1.0, cfg.projection.lambda_min, cfg.projection.lambda_max};
  const char* names[3] = {"l1", "l1@lambda_min", "l1@lambda_max"};
  for (int i = 0; i < 3; ++i) {
    const double bw = lams[i] * rep.k;
    const StateSpace filter = ToStateSpace(TransferFunction{{bw}, {1.0, bw}});
    add(names[i],
        "C(s) = " + Fmt(bw) + " / (s + " + Fmt(bw) + ") * channel (lambda_hat = " + Fmt(lams[i]) +
            ", k = " + Fmt(rep.k) + ")",
        lams[i], bw, Series(filter, channel));
  }
  return rep;
}

Json ToJson(const L1NormResult& r) {
  return Json{{"norm", r.norm},
              {"rows", r.rows},
              {"tail_bound", r.tail_bound},
              {"error_bound", r.error_bound},
              {"horizon_s", r.horizon_s},
              {"step_s", r.step_s},
              {"steps", r.steps},
              {"sign_changes", r.sign_changes},
              {"converged", r.converged}};
}

Json ToJson(const L1ConditionReport& r) {
  Json cases = Json::array();
  for (const auto& c : r.cases)
    cases.push_back({{"name", c.name},
                     {"description", c.description},
                     {"lambda_hat", c.lambda_hat},
                     {"filter_bandwidth_rad_s", c.filter_bandwidth_rad_s},
                     {"G_l1", ToJson(c.G)},
                     {"C_minus_1_l1", ToJson(c.C_minus_1)},
                     {"known_lambda",
                      {{"equation", "||G||_L1 alpha < 1 (eq. 16)"},
                       {"value", c.known},
                       {"satisfied", c.known_satisfied()}}},
                     {"unknown_lambda",
                      {{"equation",
                        "||H||_L1 ||C - 1||_L1 (lambda_max/lambda_min) alpha < 1 "
                        "(eq. 24)"},
                       {"value", c.unknown},
                       {"satisfied", c.unknown_satisfied()}}}});
  return Json{{"alpha", r.alpha},    {"lambda_ratio", r.lambda_ratio}, {"k_rad_s", r.k},
              {"H_l1", ToJson(r.H)}, {"H_rows", {"nz", "q", "eI"}},    {"cases", cases}};
}

}  // namespace adaptune
