// The buffered OBJ writer behind deform/io/obj.hpp's write_obj.
#pragma once

#include <Eigen/Core>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ostream>
#include <string>
#include <system_error>
#include <vector>

#include "deform/status.hpp"

namespace deform::detail {

/// Buffered writer to a FILE* or an std::ostream; remembers the first failure.
class ObjWriter {
 public:
  explicit ObjWriter(std::FILE* fp) : fp_(fp) {}
  explicit ObjWriter(std::ostream& os) : os_(&os) {}
  void put(const char* s, size_t n) {
    buf_.append(s, n);
    if (buf_.size() > (1u << 20)) flush();
  }
  void put_double(double x) {
    char tmp[32];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, x);  // shortest exact round trip
    put(tmp, static_cast<size_t>(r.ptr - tmp));
  }
  void put_int(long long x) {
    char tmp[24];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, x);
    put(tmp, static_cast<size_t>(r.ptr - tmp));
  }
  bool flush() {
    if (fp_) {
      ok_ = ok_ && std::fwrite(buf_.data(), 1, buf_.size(), fp_) == buf_.size();
    } else if (os_) {
      os_->write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
      ok_ = ok_ && static_cast<bool>(*os_);
    }
    buf_.clear();
    return ok_;
  }

 private:
  std::FILE* fp_ = nullptr;
  std::ostream* os_ = nullptr;
  std::string buf_;
  bool ok_ = true;
};

template <class DV, class DF>
Status check_obj_output(const Eigen::MatrixBase<DV>& V, const Eigen::MatrixBase<DF>& F) {
  if (V.cols() != 3 && V.rows() > 0)
    return Status::invalid_input("V must be #V by 3, got " + std::to_string(V.cols()) + " columns");
  if (F.cols() < 3 && F.rows() > 0)
    return Status::invalid_input("F must have at least 3 columns, got " + std::to_string(F.cols()));
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (Eigen::Index j = 0; j < V.cols(); ++j)
      if (!std::isfinite(static_cast<double>(V(i, j))))
        return Status::invalid_input("vertex " + std::to_string(i) + " is not finite");
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    for (Eigen::Index j = 0; j < F.cols(); ++j)
      if (F(i, j) < 0 || static_cast<long long>(F(i, j)) >= static_cast<long long>(V.rows()))
        return Status::invalid_input("face " + std::to_string(i) + " has index " +
                                     std::to_string(static_cast<long long>(F(i, j))) + " out of range [0, " +
                                     std::to_string(V.rows()) + ")");
  return Status();
}

template <class DV, class DF>
void write_obj_body(ObjWriter& w, const Eigen::MatrixBase<DV>& V, const Eigen::MatrixBase<DF>& F) {
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    w.put("v", 1);
    for (Eigen::Index j = 0; j < 3; ++j) {
      w.put(" ", 1);
      w.put_double(static_cast<double>(V(i, j)));
    }
    w.put("\n", 1);
  }
  for (Eigen::Index i = 0; i < F.rows(); ++i) {
    w.put("f", 1);
    for (Eigen::Index j = 0; j < F.cols(); ++j) {
      w.put(" ", 1);
      w.put_int(static_cast<long long>(F(i, j)) + 1);
    }
    w.put("\n", 1);
  }
}

}  // namespace deform::detail
