#pragma once
// The paper's three equivalence claims (docs/model.md section 8) measured on a case: the same
// library calls as tests/src/closed_loop_test.cc, with the measured differences reported
// instead of asserted.
#include "adaptune/src/config.h"

namespace adaptune {

/// Checks 8.1 (L1 predictor form = hedged reference form), 8.2 (known effectiveness: L1 =
/// MRAC behind k/(s+k)) and 8.3 (unknown effectiveness: they differ, the L1 bandwidth is
/// lambda_hat k), each run over `horizon` s with the adaptation gains of the case's
/// `equivalence` section. One JSON object per check: id, claim, setup, max_abs_difference,
/// activity, criterion, holds (and 8.3's bandwidth_check).
Json EquivalenceChecks(const CaseConfig& base, double horizon);

}  // namespace adaptune
