#include "adaptune/src/transfer_function.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace adaptune {
std::vector<double> TrimLeadingZeros(std::vector<double> p) {
  while (p.size() > 1 && p.front() == 0.0) p.erase(p.begin());
  return p;
}

namespace {

std::complex<double> Polyval(const std::vector<double>& p, std::complex<double> s) {
  std::complex<double> v = 0.0;
  for (double c : p) v = v * s + c;
  return v;
}

}  // namespace

std::complex<double> TransferFunction::Evaluate(std::complex<double> s) const {
  return Polyval(num, s) / Polyval(den, s);
}

std::vector<std::complex<double>> PolynomialRoots(const std::vector<double>& coeffs) {
  const std::vector<double> p = TrimLeadingZeros(coeffs);
  const int n = static_cast<int>(p.size()) - 1;
  if (n <= 0) return {};
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) companion(0, i) = -p[i + 1] / p[0];
  for (int i = 1; i < n; ++i) companion(i, i - 1) = 1.0;
  Eigen::EigenSolver<Eigen::MatrixXd> es(companion, false);
  std::vector<std::complex<double>> roots;
  for (int i = 0; i < n; ++i) roots.push_back(es.eigenvalues()(i));
  return roots;
}

TransferFunction ReadTransferFunction(JsonReader r) {
  TransferFunction tf;
  tf.num = r.Numbers("num");
  tf.den = r.Numbers("den");
  r.Finish();
  const std::string den_path = r.PathOf("den");
  RequireThat(tf.den.front() != 0.0, den_path, "leading coefficient must be non-zero");
  tf.num = TrimLeadingZeros(tf.num);
  RequireThat(std::any_of(tf.num.begin(), tf.num.end(), [](double v) { return v != 0.0; }),
              r.PathOf("num"), "all coefficients are zero (the element would pass nothing)");
  RequireThat(tf.num.size() <= tf.den.size(), r.path(),
              "improper transfer function (numerator degree " + std::to_string(tf.num.size() - 1) +
                  " > denominator degree " + std::to_string(tf.den.size() - 1) + ")");
  RequireThat(tf.order() <= kMaxBlockOrder, den_path,
              "order " + std::to_string(tf.order()) + " exceeds the supported " +
                  std::to_string(kMaxBlockOrder));
  for (const auto& root : PolynomialRoots(tf.den)) {
    RequireThat(root.real() < 0.0, den_path,
                "unstable transfer function (pole at " + FormatNumber(root.real()) + " + " +
                    FormatNumber(root.imag()) + "j; every pole must have a negative real part)");
  }
  return tf;
}

Json ToJson(const TransferFunction& tf) { return Json{{"num", tf.num}, {"den", tf.den}}; }

Eigen::VectorXcd StateSpace::At(double omega) const {
  const int n = states();
  const std::complex<double> jw(0.0, omega);
  Eigen::MatrixXcd m = jw * Eigen::MatrixXcd::Identity(n, n) - A.cast<std::complex<double>>();
  Eigen::VectorXcd x = m.partialPivLu().solve(B.cast<std::complex<double>>());
  return C.cast<std::complex<double>>() * x + D.cast<std::complex<double>>();
}

StateSpace ToStateSpace(const TransferFunction& tf) {
  const std::vector<double> den = TrimLeadingZeros(tf.den);
  const int n = static_cast<int>(den.size()) - 1;
  std::vector<double> num = TrimLeadingZeros(tf.num);
  if (static_cast<int>(num.size()) > n + 1)
    throw std::invalid_argument("improper transfer function");
  num.insert(num.begin(), n + 1 - num.size(), 0.0);
  const double a0 = den[0];
  StateSpace ss;
  ss.A = Eigen::MatrixXd::Zero(n, n);
  ss.B = Eigen::MatrixXd::Zero(n, 1);
  ss.C = Eigen::MatrixXd::Zero(1, n);
  ss.D = Eigen::MatrixXd::Constant(1, 1, num[0] / a0);
  for (int i = 0; i + 1 < n; ++i) ss.A(i, i + 1) = 1.0;
  for (int i = 0; i < n; ++i) {
    // x_{i+1} carries s^i; the last row holds -a_{n-i}.
    ss.A(n - 1, i) = -den[n - i] / a0;
    ss.C(0, i) = num[n - i] / a0 - ss.D(0, 0) * den[n - i] / a0;
  }
  if (n > 0) ss.B(n - 1, 0) = 1.0;
  return ss;
}

StateSpace Series(const StateSpace& g1, const StateSpace& g2) {
  const int n1 = g1.states(), n2 = g2.states();
  StateSpace s;
  s.A = Eigen::MatrixXd::Zero(n1 + n2, n1 + n2);
  s.A.topLeftCorner(n1, n1) = g1.A;
  s.A.bottomRightCorner(n2, n2) = g2.A;
  s.A.bottomLeftCorner(n2, n1) = g2.B * g1.C;
  s.B = Eigen::MatrixXd::Zero(n1 + n2, 1);
  s.B.topRows(n1) = g1.B;
  s.B.bottomRows(n2) = g2.B * g1.D;
  s.C = Eigen::MatrixXd::Zero(g2.C.rows(), n1 + n2);
  s.C.leftCols(n1) = g2.D * g1.C;
  s.C.rightCols(n2) = g2.C;
  s.D = g2.D * g1.D;
  return s;
}

}  // namespace adaptune
