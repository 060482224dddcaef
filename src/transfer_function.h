#pragma once
#include <Eigen/Core>
#include <array>
#include <complex>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"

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

/// The polynomial without its leading zero coefficients (at least one coefficient kept).
std::vector<double> TrimLeadingZeros(std::vector<double> coeffs);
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

/// Maximum order of one transfer-function block of the input channel.
inline constexpr int kMaxBlockOrder = 8;

}  // namespace adaptune
