#pragma once
// The results a rank computed, as bytes for the gather (analysis/work_split.hpp) and back: every
// field of a MetricResult, bit for bit (doubles and floats as their bytes, so a gathered result is
// the one computed, NaN payloads included). Only processes of one build exchange them.
#include <Eigen/Dense>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "wamsep/separability_metric.hpp"
#include "wamsep/subspace_basis.hpp"

namespace wam::analysis {

class ByteWriter {
 public:
  template <class T>
  void value(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <class T>
  void vector(const std::vector<T>& v) {
    value<std::uint64_t>(v.size());
    if (!v.empty()) bytes_.append(reinterpret_cast<const char*>(v.data()), sizeof(T) * v.size());
  }
  template <class Derived>
  void matrix(const Eigen::PlainObjectBase<Derived>& m) {
    value<std::int64_t>(m.rows());
    value<std::int64_t>(m.cols());
    if (m.size() > 0) bytes_.append(reinterpret_cast<const char*>(m.data()), sizeof(typename Derived::Scalar) * m.size());
  }
  void text(const std::string& v) { vector(std::vector<char>(v.begin(), v.end())); }
  const std::string& bytes() const { return bytes_; }
  std::string take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

class ByteReader {
 public:
  explicit ByteReader(const std::string& bytes) : bytes_(bytes) {}
  template <class T>
  T value() {
    T v;
    copy(&v, sizeof(T));
    return v;
  }
  template <class T>
  std::vector<T> vector() {
    std::vector<T> v(static_cast<std::size_t>(value<std::uint64_t>()));
    if (!v.empty()) copy(v.data(), sizeof(T) * v.size());
    return v;
  }
  template <class Matrix>
  Matrix matrix() {
    const auto rows = value<std::int64_t>(), cols = value<std::int64_t>();
    Matrix m(rows, cols);
    if (m.size() > 0) copy(m.data(), sizeof(typename Matrix::Scalar) * static_cast<std::size_t>(m.size()));
    return m;
  }
  std::string text() {
    const auto chars = vector<char>();
    return {chars.begin(), chars.end()};
  }
  bool done() const { return at_ == bytes_.size(); }

 private:
  void copy(void* to, std::size_t n) {
    if (n > bytes_.size() - at_) throw std::logic_error("gathered results: truncated bytes");
    std::memcpy(to, bytes_.data() + at_, n);
    at_ += n;
  }
  const std::string& bytes_;
  std::size_t at_ = 0;
};

void write_metric_result(ByteWriter& out, const MetricResult& result);
MetricResult read_metric_result(ByteReader& in);
void write_subspace_basis(ByteWriter& out, const SubspaceBasis& basis);
SubspaceBasis read_subspace_basis(ByteReader& in);

}  // namespace wam::analysis
