#include "adaptune/src/json_reader.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>

namespace adaptune {
namespace {

std::string TypeName(const Json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  return "an object";
}

}  // namespace

std::string ReadInputFile(const std::string& path, const std::string& field) {
  std::ifstream in(path, std::ios::binary);
  RequireThat(in.good(), field, path + ": cannot open file");
  std::string text;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    text.append(buf, static_cast<size_t>(in.gcount()));
    if (text.size() > kMaxInputFileBytes)
      throw ConfigError(field, field + ": " + path + " is larger than " +
                                   std::to_string(kMaxInputFileBytes >> 20) +
                                   " MiB, the largest input file adaptune reads");
  }
  RequireThat(in.eof(), field, path + ": read error");
  return text;
}

bool IsValidUtf8(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    const unsigned c = p[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    int len = 0;
    unsigned cp = 0, min = 0;
    if ((c & 0xE0) == 0xC0) {
      len = 2, cp = c & 0x1F, min = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3, cp = c & 0x0F, min = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4, cp = c & 0x07, min = 0x10000;
    } else {
      return false;
    }
    if (i + len > n) return false;
    for (int k = 1; k < len; ++k) {
      if ((p[i + k] & 0xC0) != 0x80) return false;
      cp = cp << 6 | (p[i + k] & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += len;
  }
  return true;
}

Json ParseJsonStrict(const std::string& text, const std::string& field, const std::string& where) {
  // The parser's callback sees every key; a frame per open object or array gives the key's
  // dotted path and the keys already seen in that object.
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string key;   // the object's current key
    size_t index = 0;  // the array's next element
  };
  std::vector<Frame> frames;
  // The path of the value being parsed ("a.b[1].c"); without the innermost key: the path of
  // the object that holds it.
  const auto path = [&](bool innermost_key = true) {
    std::string out;
    for (size_t i = 0; i < frames.size(); ++i) {
      const Frame& f = frames[i];
      if (!f.object) {
        out += "[" + std::to_string(f.index) + "]";
      } else if (!f.key.empty() && (innermost_key || i + 1 < frames.size())) {
        out += (out.empty() ? "" : ".") + f.key;
      }
    }
    return out;
  };
  const auto element_done = [&] {
    if (!frames.empty() && !frames.back().object) ++frames.back().index;
  };
  const Json::parser_callback_t cb = [&](int, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        frames.push_back({true, {}, {}, 0});
        break;
      case Json::parse_event_t::array_start:
        frames.push_back({false, {}, {}, 0});
        break;
      case Json::parse_event_t::key: {
        Frame& f = frames.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) {
          const std::string in = path(false);
          throw ConfigError(field, where + ": duplicate key " + path() + " (\"" + f.key +
                                       "\" appears twice in " +
                                       (in.empty() ? std::string("the top-level object") : in) +
                                       "; each key may appear once in an object)");
        }
        break;
      }
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        frames.pop_back();
        element_done();
        break;
      case Json::parse_event_t::value:
        element_done();
        break;
    }
    return true;
  };
  try {
    return Json::parse(text, cb);
  } catch (const Json::out_of_range& e) {
    // nlohmann reports a number beyond the range of a double (1e400) as out_of_range.406.
    std::string m = e.what();
    const size_t at = m.find("number overflow");
    const std::string at_path = frames.empty() ? std::string() : path();
    throw ConfigError(field, where + (at_path.empty() ? "" : " at " + at_path) + ": " +
                                 (at == std::string::npos ? m : m.substr(at)) +
                                 " (numbers must be finite doubles, |x| < 1.8e308)");
  } catch (const Json::parse_error& e) {
    std::string m = e.what();
    const size_t at = m.find("parse error");
    throw ConfigError(field, where + ": malformed JSON" +
                                 (frames.empty() || path().empty() ? "" : " in " + path()) + ": " +
                                 (at == std::string::npos ? m : m.substr(at)));
  }
}

std::string FormatNumber(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  // As %g with the fewest significant digits that read back as v, but never fewer than the
  // integer digits, so that 10 prints as "10" (not "1e+01") and 0.3 as "0.3".
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific);
  *res.ptr = '\0';
  int digits = 0;
  const char* e = buf;
  for (; e != res.ptr && *e != 'e'; ++e) digits += (*e >= '0' && *e <= '9');
  const int exponent = std::atoi(e + 1);  // v = d.ddd x 10^exponent
  int precision = std::clamp(std::max(digits, exponent + 1), 1, 17);
  // The shortest digits can lie above v where %g's correctly rounded ones fall below it (next
  // to a power of two, where the spacing of doubles halves): then one digit more.
  for (;; ++precision) {
    res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision);
    *res.ptr = '\0';
    // strtod, not from_chars: libstdc++'s from_chars reports subnormals as out of range.
    if (std::strtod(buf, nullptr) == v || precision >= 17) break;
  }
  return std::string(buf, res.ptr);
}

void Require(bool ok, const std::string& path, double value, const std::string& rule) {
  if (!ok) throw ConfigError(path, path + " = " + FormatNumber(value) + " violates " + rule);
}

void RequireThat(bool ok, const std::string& path, const std::string& message) {
  if (!ok) throw ConfigError(path, path + ": " + message);
}

JsonReader::JsonReader(const Json& j, std::string path) : j_(j), path_(std::move(path)) {
  RequireThat(j_.is_object(), path_.empty() ? "config" : path_,
              "expected an object, got " + TypeName(j_));
}

std::string JsonReader::PathOf(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

bool JsonReader::Has(const std::string& key) const { return j_.contains(key); }

const Json& JsonReader::Get(const std::string& key) {
  RequireThat(j_.contains(key), PathOf(key), "missing key");
  read_.insert(key);
  return j_.at(key);
}

double JsonReader::Number(const std::string& key) {
  const Json& v = Get(key);
  RequireThat(v.is_number(), PathOf(key), "expected a number, got " + TypeName(v));
  const double d = v.get<double>();
  RequireThat(std::isfinite(d), PathOf(key), "expected a finite number");
  return d;
}

double JsonReader::Positive(const std::string& key) {
  const double v = Number(key);
  Require(v > 0, PathOf(key), v, PathOf(key) + " > 0");
  return v;
}

double JsonReader::NonNegative(const std::string& key) {
  const double v = Number(key);
  Require(v >= 0, PathOf(key), v, PathOf(key) + " >= 0");
  return v;
}

int JsonReader::Integer(const std::string& key) {
  const Json& v = Get(key);
  RequireThat(
      v.is_number_integer() || (v.is_number() && std::floor(v.get<double>()) == v.get<double>()),
      PathOf(key), "expected an integer, got " + TypeName(v));
  // Range before the cast: 3e9 must not be read (and echoed) as -2147483648.
  const double d = v.get<double>();
  Require(d >= std::numeric_limits<int>::min() && d <= std::numeric_limits<int>::max(), PathOf(key),
          d, "|" + PathOf(key) + "| <= 2147483647 (an int)");
  return static_cast<int>(d);
}

bool JsonReader::Bool(const std::string& key) {
  const Json& v = Get(key);
  RequireThat(v.is_boolean(), PathOf(key), "expected true or false, got " + TypeName(v));
  return v.get<bool>();
}

std::string JsonReader::String(const std::string& key) {
  const Json& v = Get(key);
  RequireThat(v.is_string(), PathOf(key), "expected a string, got " + TypeName(v));
  return v.get<std::string>();
}

std::string JsonReader::Choice(const std::string& key, const std::vector<std::string>& allowed) {
  const std::string s = String(key);
  std::string list;
  for (const auto& a : allowed) {
    if (a == s) return s;
    list += (list.empty() ? "" : ", ") + a;
  }
  throw ConfigError(
      PathOf(key), PathOf(key) + " = \"" + s + "\" violates " + PathOf(key) + " in {" + list + "}");
}

std::vector<double> JsonReader::Numbers(const std::string& key, int size) {
  const Json& v = Get(key);
  RequireThat(v.is_array(), PathOf(key), "expected an array of numbers, got " + TypeName(v));
  if (size >= 0) {
    RequireThat(static_cast<int>(v.size()) == size, PathOf(key),
                "expected " + std::to_string(size) + " numbers, got " + std::to_string(v.size()));
  } else {
    RequireThat(!v.empty(), PathOf(key), "expected at least one number");
  }
  std::vector<double> out;
  for (size_t i = 0; i < v.size(); ++i) {
    const std::string p = PathOf(key) + "[" + std::to_string(i) + "]";
    RequireThat(v[i].is_number(), p, "expected a number, got " + TypeName(v[i]));
    out.push_back(v[i].get<double>());
    RequireThat(std::isfinite(out.back()), p, "expected a finite number");
  }
  return out;
}

Eigen::Vector3d JsonReader::Vector3(const std::string& key) {
  const auto v = Numbers(key, 3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Eigen::Matrix3d JsonReader::Matrix3(const std::string& key) {
  const Json& v = Get(key);
  RequireThat(v.is_array() && v.size() == 3, PathOf(key), "expected a 3x3 array of arrays");
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i) {
    const std::string p = PathOf(key) + "[" + std::to_string(i) + "]";
    RequireThat(v[i].is_array() && v[i].size() == 3, p, "expected 3 numbers");
    for (int k = 0; k < 3; ++k) {
      RequireThat(v[i][k].is_number(), p + "[" + std::to_string(k) + "]", "expected a number");
      m(i, k) = v[i][k].get<double>();
    }
  }
  return m;
}

JsonReader JsonReader::Object(const std::string& key) {
  const Json& v = Get(key);
  return JsonReader(v, PathOf(key));
}

const Json& JsonReader::Raw(const std::string& key) { return Get(key); }

bool ParseDecimal(const std::string& s, double* v) {
  static const std::regex kDecimal(R"([+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?)");
  if (!std::regex_match(s, kDecimal)) return false;
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(*v);
}

void JsonReader::Finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (!read_.count(it.key())) {
      throw ConfigError(PathOf(it.key()), PathOf(it.key()) + ": unknown key");
    }
  }
}

}  // namespace adaptune
