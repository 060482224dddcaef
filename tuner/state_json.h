#pragma once
// Strict readers and writers of saved optimiser states, shared by the GA checkpoint
// (tuner/checkpoint.cc) and the NSGA-II state (tuner/nsga2.cc): every error is a ConfigError
// naming the element's path.
#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"

namespace adaptune::tuner::state_json {

/// Bounds of the integers a state holds: counters (generations, stall) and seeds (2^53, as
/// tuner.seed).
inline constexpr std::int64_t kMaxCounter = 1000000000;
inline constexpr std::int64_t kMaxSeed = 9007199254740992;

/// `path.key` (`key` alone when `path` is empty) and `path[i]`.
std::string Sub(const std::string& path, const std::string& key);
std::string Index(const std::string& path, size_t i);
/// `j` is an object with exactly `keys`. @throws ConfigError naming the missing or unknown key.
void RequireKeys(const Json& j, const std::string& path, std::initializer_list<const char*> keys);
/// Doubles through ExactNumber (checkpoint.h), so that they read back bit for bit.
Json Numbers(const std::vector<double>& v);
std::vector<double> ReadNumbers(const Json& j, const std::string& path);
const std::string& ReadString(const Json& j, const std::string& path);
/// A non-negative JSON integer <= max, range-checked before any narrowing.
std::int64_t ReadCount(const Json& v, const std::string& path, std::int64_t max);

}  // namespace adaptune::tuner::state_json
