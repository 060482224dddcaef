#pragma once
// Typed, checked reading of a result file: every access names the file and the key path, so
// that a result file with a key missing or of the wrong type is a ConfigError (exit 2) such as
// `--in: tdm_l1/tdm.json: strip.unstable_intervals_s is missing`, never undefined behaviour.
#include <cstddef>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "adaptune/src/config.h"
#include "adaptune/src/config_error.h"

namespace adaptune {

class JsonView {
 public:
  JsonView() : JsonView(Json(), "") {}
  /// A whole document read from `file` (the name used in messages, relative to --in).
  JsonView(Json doc, std::string file)
      : root_(std::make_shared<const Json>(std::move(doc))),
        file_(std::make_shared<const std::string>(std::move(file))),
        j_(root_.get()) {}

  /// The member `key` of an object; a missing key or a non-object is an error.
  JsonView operator[](const std::string& key) const {
    if (!j_->is_object()) Fail("is not an object (looking for " + key + ")");
    const auto it = j_->find(key);
    if (it == j_->end()) Child(key, nullptr).Fail("is missing");
    return Child(key, &*it);
  }
  JsonView operator[](const char* key) const { return (*this)[std::string(key)]; }
  /// The element `i` of an array; out of range is an error.
  JsonView operator[](size_t i) const {
    if (!j_->is_array()) Fail("is not an array");
    if (i >= j_->size())
      Fail("has " + std::to_string(j_->size()) + " elements, element " + std::to_string(i) +
           " was read");
    return Element(i);
  }
  JsonView operator[](int i) const { return (*this)[static_cast<size_t>(i)]; }

  bool contains(const std::string& key) const { return j_->is_object() && j_->contains(key); }
  bool is_null() const { return j_->is_null(); }
  /// Elements of an array or members of an object (an error for anything else).
  size_t size() const {
    if (!j_->is_array() && !j_->is_object()) Fail("is not an array or object");
    return j_->size();
  }
  bool empty() const { return size() == 0; }
  JsonView front() const { return (*this)[size_t{0}]; }
  JsonView back() const {
    if (empty()) Fail("is an empty array");
    return (*this)[size() - 1];
  }

  /// The value as T (bool, std::string, int, double, ...); the wrong JSON type is an error.
  template <class T>
  T get() const {
    if constexpr (std::is_same_v<T, bool>) {
      if (!j_->is_boolean()) Fail("is not true or false");
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!j_->is_string()) Fail("is not a string");
    } else if constexpr (std::is_integral_v<T>) {
      if (!j_->is_number_integer()) Fail("is not an integer");
    } else if constexpr (std::is_floating_point_v<T>) {
      if (!j_->is_number()) Fail("is not a number");
    }
    return j_->get<T>();
  }
  /// `key`'s value as T, or `def` when the key is absent (present with the wrong type: error).
  template <class T>
  T value(const std::string& key, T def) const {
    return contains(key) ? (*this)[key].template get<T>() : def;
  }
  std::string value(const std::string& key, const char* def) const {
    return value<std::string>(key, def);
  }
  /// `key`'s object, or an empty object when absent.
  JsonView object_or_empty(const std::string& key) const {
    if (contains(key)) return (*this)[key];
    JsonView v(Json::object(), *file_);
    v.path_ = Join(path_, key);
    return v;
  }

  /// The array's elements in order (an error for anything else).
  std::vector<JsonView> elements() const {
    if (!j_->is_array()) Fail("is not an array");
    std::vector<JsonView> out;
    for (size_t i = 0; i < j_->size(); ++i) out.push_back(Element(i));
    return out;
  }
  /// The object's members in key order (an error for anything else).
  std::vector<std::pair<std::string, JsonView>> items() const {
    if (!j_->is_object()) Fail("is not an object");
    std::vector<std::pair<std::string, JsonView>> out;
    for (auto it = j_->begin(); it != j_->end(); ++it)
      out.emplace_back(it.key(), Child(it.key(), &*it));
    return out;
  }
  const Json& json() const { return *j_; }
  std::string dump(int indent = -1) const { return j_->dump(indent); }
  const std::string& file() const { return *file_; }
  /// "tdm_l1/tdm.json: strip.points" (or just the file for the document itself).
  std::string where() const { return *file_ + (path_.empty() ? "" : ": " + path_); }

  /// Throws the ConfigError for this value.
  [[noreturn]] void Fail(const std::string& rule) const {
    throw ConfigError(
        "--in", "--in: " + *file_ + ": " + (path_.empty() ? "the document" : path_) + " " + rule);
  }

 private:
  JsonView(std::shared_ptr<const Json> root, std::shared_ptr<const std::string> file, const Json* j,
           std::string path)
      : root_(std::move(root)), file_(std::move(file)), j_(j), path_(std::move(path)) {}
  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  JsonView Child(const std::string& key, const Json* j) const {
    static const Json kNull;
    return JsonView(root_, file_, j ? j : &kNull, Join(path_, key));
  }
  JsonView Element(size_t i) const {
    return JsonView(root_, file_, &(*j_)[i], path_ + "[" + std::to_string(i) + "]");
  }

  std::shared_ptr<const Json> root_;
  std::shared_ptr<const std::string> file_;
  const Json* j_;
  std::string path_;
};

}  // namespace adaptune
