#pragma once
#include <Eigen/Core>

#include "adaptune/src/transfer_function.h"

namespace adaptune {

/// Diagonal similarity of a state-space model with exact powers of two, A -> D^-1 A D,
/// B -> D^-1 B, C -> C D, in the manner of LAPACK's dgebal (without permutation): it evens out
/// the row and column norms of A. Companion-form realisations of the input channel mix entries
/// of 1e-3 and 1e6; balancing them first keeps Householder reductions, matrix exponentials and
/// Lyapunov solves accurate. The transfer function is unchanged (to the last bit in exact
/// scaling arithmetic).
StateSpace Balance(const StateSpace& sys);

/// The scaling alone: returns d with A <- diag(d)^-1 A diag(d) applied in place.
Eigen::VectorXd BalanceInPlace(Eigen::MatrixXd* A);

}  // namespace adaptune
