#pragma once
#include <string>
#include <vector>

#include "adaptune/src/config.h"
#include "adaptune/src/transfer_function.h"

namespace adaptune {

/// How the L1 norm of an impulse response is integrated (see L1Norm).
struct L1NormOptions {
  double max_rotation = 0.1;   // rad, h <= max_rotation / max|eig(A)|: fast modes turn little
  double max_step = 1e-2;      // s, upper bound on the grid step
  double rel_tol = 1e-10;      // stop when every row's tail bound <= rel_tol * its integral
  double max_time = 5000.0;    // s, give up (converged = false) beyond this horizon
  long max_steps = 2'000'000;  // resource cap: give up (converged = false) after this many steps
  /// @throws std::invalid_argument naming the field that is out of range.
  void Validate() const;
};

/// The L1 norm of a stable LTI system: per output row, |D_i| + int_0^inf |c_i e^{At} B| dt.
struct L1NormResult {
  std::vector<double> rows;        // per output row
  double norm = 0.0;               // max over rows (the system's L1 norm, docs/model.md section 16)
  std::vector<double> tail_bound;  // rigorous bound on the integral beyond horizon_s, per row
  double error_bound = 0.0;        // max over rows of tail_bound (the integral itself is exact
                                   // on each grid interval up to round-off)
  double horizon_s = 0.0;          // s, where the integration stopped
  double step_s = 0.0;             // s, grid step
  long steps = 0;
  long sign_changes = 0;  // zeros of the impulse responses located and split at
  bool converged = false;
  std::string Brief() const;
};

/// L1 norm of the impulse response of x' = A x + B u, y = C x + D u (single input, A Hurwitz).
///
/// The response g(t) = C e^{At} B is propagated exactly on a uniform grid with
/// Phi = e^{Ah}; on each interval the integral int g is exact (Gamma = int_0^h e^{As} ds, both
/// from augmented matrix exponentials), so int |g| is exact wherever g keeps its sign. An
/// interval where g changes sign, or where g' changes sign and the interior extremum crosses
/// zero, is split at its zeros, found by safeguarded Newton on the exact g(t0 + s) =
/// C e^{As} x(t0). The integration stops when, for every row, the tail bound
///   int_T^inf |c x| <= sqrt(c P^-1 c') sqrt(x(T)' P x(T)) / mu,
///   (A + mu I)' P + P (A + mu I) = -I,  mu = min|Re eig(A)| / 2,
/// is at most rel_tol times the row's integral so far. The state is balanced (exact powers of
/// two) first. @throws std::invalid_argument if B is not one column or A is not Hurwitz.
L1NormResult L1Norm(const StateSpace& sys, const L1NormOptions& options = {});

/// The L1 stability condition (docs/model.md section 16; paper eq. 16, 17, 24, 25) for one input
/// dynamics C(s) with C(0) = 1:
///   known lambda   (eq. 16):  ||G||_L1 alpha < 1,          G(s) = (sI - A_M)^-1 b (C(s) - 1)
///   unknown lambda (eq. 24):  ||H||_L1 ||C - 1||_L1 (lambda_max / lambda_min) alpha < 1,
///                             H(s) = (sI - A_M)^-1 b
/// with alpha = sum_i theta_max_i (eq. 17: the largest |theta|_1 in the projection box).
struct InputDynamicsCondition {
  std::string name;                   // "mrac", "l1", "l1@lambda_min", "l1@lambda_max"
  std::string description;            // what C(s) is
  double lambda_hat = 1.0;            // the estimate the L1 filter bandwidth is taken at
  double filter_bandwidth_rad_s = 0;  // lambda_hat k for L1; 0 for MRAC (no filter)
  L1NormResult G;                     // ||G||_L1
  L1NormResult C_minus_1;             // ||C - 1||_L1 (|D| = 1 included)
  double known = 0.0;                 // ||G|| alpha
  double unknown = 0.0;               // ||H|| ||C - 1|| (lambda_max / lambda_min) alpha
  bool known_satisfied() const { return known < 1.0; }
  bool unknown_satisfied() const { return unknown < 1.0; }
};

struct L1ConditionReport {
  double alpha = 0.0;         // sum theta_max
  double lambda_ratio = 0.0;  // lambda_max / lambda_min
  double k = 0.0;             // rad/s, the L1 filter gain
  L1NormResult H;             // ||H||_L1, rows [nz, q, eI]
  std::vector<InputDynamicsCondition> cases;
};

/// The condition for MRAC's input dynamics (C = the modelled channel: filter, Pade, actuator)
/// and for L1's (C = lambda_hat k / (s + lambda_hat k) * channel, the L1 filter with a constant
/// estimate lambda_hat, eq. 26-27), at lambda_hat = 1, lambda_min and lambda_max.
L1ConditionReport L1Condition(const CaseConfig& cfg, const L1NormOptions& options = {});

/// H(s) = (sI - A_M)^-1 b for the case's reference model (3 outputs: nz, q, eI).
StateSpace ReferenceInputResponse(const CaseConfig& cfg);

Json ToJson(const L1NormResult& r);
Json ToJson(const L1ConditionReport& r);

}  // namespace adaptune
