#pragma once
// A seam for running independent work items elsewhere (the other ranks of an MPI job, app/mpi.h):
// the layers that evaluate batches (the tuner's BatchEvaluator, the map) encode each item as
// an opaque byte string, hand the batch over, and decode the results.
#include <cstdint>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace adaptune {

/// Evaluates every item of a batch and returns the results in the order of the items. The
/// result of an item must depend on the item alone (never on where or when it ran), so that a
/// distributed run gives the same bits as a local one.
using RemoteBatch = std::function<std::vector<std::string>(const std::vector<std::string>& items)>;

/// Byte-exact encoding of plain values (same machine type on every rank: the build is one
/// binary).
class ByteWriter {
 public:
  template <class T>
  ByteWriter& Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const char*>(&v);
    s_.append(p, sizeof(T));
    return *this;
  }
  ByteWriter& PutDoubles(const std::vector<double>& v) {
    Put<uint64_t>(v.size());
    s_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
    return *this;
  }
  ByteWriter& PutString(const std::string& v) {
    Put<uint64_t>(v.size());
    s_.append(v);
    return *this;
  }
  const std::string& str() const { return s_; }

 private:
  std::string s_;
};

class ByteReader {
 public:
  explicit ByteReader(const std::string& s) : s_(s) {}
  template <class T>
  T Get() {
    static_assert(std::is_trivially_copyable_v<T>);
    Need(sizeof(T));
    T v;
    std::memcpy(&v, s_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::vector<double> GetDoubles() {
    const auto n = Get<uint64_t>();
    Need(n * sizeof(double));
    std::vector<double> v(n);
    if (n) std::memcpy(v.data(), s_.data() + at_, n * sizeof(double));
    at_ += n * sizeof(double);
    return v;
  }
  std::string GetString() {
    const auto n = Get<uint64_t>();
    Need(n);
    std::string v = s_.substr(at_, n);
    at_ += n;
    return v;
  }
  bool done() const { return at_ == s_.size(); }

 private:
  void Need(uint64_t n) const {
    if (n > s_.size() - at_) throw std::runtime_error("a work item's bytes end early");
  }
  const std::string& s_;
  size_t at_ = 0;
};

}  // namespace adaptune
