#pragma once
#include "src/json_reader.h"
#include "tuner/ga.h"

namespace adaptune::tuner {

/// A double as JSON that reads back bit for bit: a number when finite (nlohmann writes
/// round-trip digits), otherwise the string "inf", "-inf" or "nan" (JSON has no such numbers).
Json ExactNumber(double v);
/// @throws ConfigError naming `path` if `j` is neither a number nor one of those strings.
double ReadExactNumber(const Json& j, const std::string& path);

Json ToJson(const FitnessValue& f);
Json ToJson(const Individual& ind);
Json ToJson(const GenerationLog& g);

/// The GA state as JSON (everything but elapsed_s, which is timing and kept apart).
Json StateToJson(const GaState& s);
/// @throws ConfigError naming the element of a malformed state (path below `path`).
GaState StateFromJson(const Json& j, const std::string& path = "checkpoint.state");

}  // namespace adaptune::tuner
