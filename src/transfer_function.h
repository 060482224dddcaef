#pragma once
#include <Eigen/Core>
#include <array>
#include <complex>
#include <string>
#include <vector>

#include "src/json_reader.h"

namespace adaptune {

/// A SISO transfer function num(s)/den(s), coefficients in descending powers of s.
struct TransferFunction {
  std::vector<double> num{1.0};
  std::vector<double> den{1.0};

  int order() const { return static_cast<int>(den.size()) - 1; }
  /// Value at the complex frequency s.
  std::complex<double> Evaluate(std::complex<double> s) const;
  /// Frequency response at omega (rad/s): Evaluate(j omega).
  std::complex<double> At(double omega) const { return Evaluate({0.0, omega}); }
};

/// Reads `{num: [...], den: [...]}` at `reader`'s path and validates it: leading denominator
/// coefficient non-zero, proper (deg num <= deg den), every pole in the open left half plane.
/// @throws ConfigError naming `<path>.num` or `<path>.den`.
TransferFunction ReadTransferFunction(JsonReader reader);
Json ToJson(const TransferFunction& tf);

/// Roots of a polynomial in descending powers (companion-matrix eigenvalues).
std::vector<std::complex<double>> PolynomialRoots(const std::vector<double>& coeffs);

/// A continuous LTI system x' = A x + B u, y = C x + D u (single input; any number of outputs).
struct StateSpace {
  Eigen::MatrixXd A;
  Eigen::MatrixXd B;  // n x 1
  Eigen::MatrixXd C;  // p x n
  Eigen::MatrixXd D;  // p x 1

  int states() const { return static_cast<int>(A.rows()); }
  /// Frequency response G(j omega), p x 1.
  Eigen::VectorXcd At(double omega) const;
};

/// Controllable canonical realisation of a proper transfer function.
StateSpace ToStateSpace(const TransferFunction& tf);
/// `first` then `second` (y = second(first(u))); both SISO.
StateSpace Series(const StateSpace& first, const StateSpace& second);

/// Maximum order of one block of the runtime input channel.
inline constexpr int kMaxBlockOrder = 8;

/// Runtime realisation of a proper SISO transfer function in controllable canonical form,
/// with no heap storage so that the closed loop stays allocation-free:
///   x_i' = x_{i+1} (i < n),  x_n' = u - sum_k a_k x_{n+1-k},  y = sum_i c_i x_i + d u.
class CompanionBlock {
 public:
  CompanionBlock() = default;
  /// @throws std::invalid_argument if the order exceeds kMaxBlockOrder or tf is improper.
  explicit CompanionBlock(const TransferFunction& tf);

  int order() const { return n_; }
  double feedthrough() const { return d_; }
  double Output(const double* x, double u) const {
    double y = d_ * u;
    for (int i = 0; i < n_; ++i) y += c_[i] * x[i];
    return y;
  }
  void Derivatives(const double* x, double u, double* dx) const {
    if (n_ == 0) return;
    double last = u;
    for (int i = 0; i < n_; ++i) last -= a_[i] * x[i];
    for (int i = 0; i + 1 < n_; ++i) dx[i] = x[i + 1];
    dx[n_ - 1] = last;
  }
  /// d/dt of the strictly proper part of the output, given the state derivative.
  double OutputRate(const double* dx) const {
    double y = 0.0;
    for (int i = 0; i < n_; ++i) y += c_[i] * dx[i];
    return y;
  }

 private:
  int n_ = 0;
  // a_[i] multiplies x_{i+1}: a_[0] = a_n (constant coefficient), ..., a_[n-1] = a_1.
  std::array<double, kMaxBlockOrder> a_{};
  std::array<double, kMaxBlockOrder> c_{};
  double d_ = 1.0;
};

}  // namespace adaptune
