#pragma once
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "adaptune/src/config_error.h"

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
/// The same, with the message built by `message()` only when it is thrown: for checks on a hot
/// path (a closed loop's construction) whose message formats numbers.
template <class Message>
requires std::is_invocable_r_v<std::string, Message>
void RequireThat(bool ok, const std::string& path, Message&& message) {
  if (!ok) RequireThat(false, path, std::string(message()));
}

/// The largest input file (config, command table, result file) the program reads: 64 MiB.
inline constexpr size_t kMaxInputFileBytes = size_t{64} << 20;

/// The whole file `path`, at most kMaxInputFileBytes (a larger file, or one that never ends
/// such as /dev/zero, is refused after reading one byte past the cap).
/// @throws ConfigError(field, ...) naming the file when it cannot be read or is too large.
std::string ReadInputFile(const std::string& path, const std::string& field);

/// Parses JSON strictly: a duplicate key in an object, a number out of the range of a double,
/// invalid UTF-8 or malformed text throw ConfigError(field, "<where>: ...") naming the key or
/// the parser's position. `where` names the text in messages (a file name or "--set PATH").
Json ParseJsonStrict(const std::string& text, const std::string& field, const std::string& where);

/// Whether `s` is well-formed UTF-8 (no overlong forms, surrogates or code points > U+10FFFF).
bool IsValidUtf8(const std::string& s);

/// Reads `s` as a finite decimal number, written as JSON writes one (an optional sign, digits
/// with an optional fraction, an optional exponent): no hex, no "inf" or "nan", no space before
/// or after it. Returns false (and leaves `v` unspecified) for anything else.
bool ParseDecimal(const std::string& s, double* v);

/// Formats a double with enough digits to read back the same value.
std::string FormatNumber(double v);

}  // namespace adaptune
