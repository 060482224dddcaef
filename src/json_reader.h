#pragma once
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "src/config_error.h"

namespace adaptune {

using Json = nlohmann::json;

/// Strict reader over one JSON object: every key must be read exactly as declared, every
/// missing key, wrong type or unknown key throws a ConfigError naming the dotted path.
/// Call Finish() once all keys have been read to reject unknown keys.
class JsonReader {
 public:
  /// @throws ConfigError if `j` is not an object.
  JsonReader(const Json& j, std::string path);

  double Number(const std::string& key);
  /// A number that must satisfy `value > 0`.
  double Positive(const std::string& key);
  /// A number that must satisfy `value >= 0`.
  double NonNegative(const std::string& key);
  int Integer(const std::string& key);
  bool Bool(const std::string& key);
  std::string String(const std::string& key);
  /// One of `allowed`.
  std::string Choice(const std::string& key, const std::vector<std::string>& allowed);
  /// An array of numbers; `size < 0` accepts any length >= 1.
  std::vector<double> Numbers(const std::string& key, int size = -1);
  Eigen::Vector3d Vector3(const std::string& key);
  Eigen::Matrix3d Matrix3(const std::string& key);
  JsonReader Object(const std::string& key);
  const Json& Raw(const std::string& key);
  bool Has(const std::string& key) const;

  /// @throws ConfigError naming the first key that was never read.
  void Finish() const;

  /// The dotted path of `key` below this object.
  std::string PathOf(const std::string& key) const;
  const std::string& path() const { return path_; }

 private:
  const Json& Get(const std::string& key);
  const Json& j_;
  std::string path_;
  std::set<std::string> read_;
};

/// Throws `ConfigError(path, "<path> = <value> violates <rule>")` unless `ok`.
void Require(bool ok, const std::string& path, double value, const std::string& rule);
/// Throws `ConfigError(path, "<path>: <message>")` unless `ok`.
void RequireThat(bool ok, const std::string& path, const std::string& message);

/// Formats a double with enough digits to read back the same value.
std::string FormatNumber(double v);

}  // namespace adaptune
