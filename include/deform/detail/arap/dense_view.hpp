// A caller's Eigen matrix seen through one non-template type, so that the
// members that read and write it can be compiled once (deform::compiled)
// whatever expression the caller passes: a Matrix, a Map, a Block, a Ref.
//
// Float and double matrices with direct access are read and written through
// their data pointer and strides; any other expression through a function
// pointer per coefficient. Values pass as double, which is exact for float,
// double and integers below 2^53, so a view changes no result.
#pragma once

#include <Eigen/Core>
#include <type_traits>

namespace deform::detail {

/// Read access to a rows by cols matrix; at(i, j) is its (i, j) coefficient.
class DenseReader {
 public:
  template <class Derived>
  explicit DenseReader(const Eigen::MatrixBase<Derived>& M) noexcept
      : rows_(M.rows()), cols_(M.cols()), object_(&M.derived()) {
    using S = typename Derived::Scalar;
    if constexpr (has_direct_access<Derived>() && (std::is_same_v<S, double> || std::is_same_v<S, float>)) {
      data_ = M.derived().data();
      kind_ = std::is_same_v<S, double> ? Kind::Double : Kind::Float;
      row_stride_ = M.derived().rowStride();
      col_stride_ = M.derived().colStride();
    } else {
      read_ = [](const void* m, Eigen::Index i, Eigen::Index j) {
        return static_cast<double>(static_cast<const Derived*>(m)->coeff(i, j));
      };
    }
  }

  Eigen::Index rows() const noexcept { return rows_; }
  Eigen::Index cols() const noexcept { return cols_; }

  double at(Eigen::Index i, Eigen::Index j) const noexcept {
    const Eigen::Index k = i * row_stride_ + j * col_stride_;
    switch (kind_) {
      case Kind::Double: return static_cast<const double*>(data_)[k];
      case Kind::Float: return static_cast<double>(static_cast<const float*>(data_)[k]);
      case Kind::Other: break;
    }
    return read_(object_, i, j);
  }

  template <class Derived>
  static constexpr bool has_direct_access() {
    return (Eigen::internal::traits<Derived>::Flags & Eigen::DirectAccessBit) != 0;
  }

 protected:
  enum class Kind { Double, Float, Other };

  Eigen::Index rows_ = 0, cols_ = 0;
  Eigen::Index row_stride_ = 0, col_stride_ = 0;
  const void* data_ = nullptr;
  const void* object_ = nullptr;
  Kind kind_ = Kind::Other;
  double (*read_)(const void*, Eigen::Index, Eigen::Index) = nullptr;
};

/// Read and write access; set(i, j, v) stores v converted to the matrix's
/// scalar type, as an assignment of a double to it would.
class DenseWriter : public DenseReader {
 public:
  template <class Derived>
  explicit DenseWriter(Eigen::MatrixBase<Derived>& M) noexcept
      : DenseReader(static_cast<const Eigen::MatrixBase<Derived>&>(M)) {
    static_assert((Eigen::internal::traits<Derived>::Flags & Eigen::LvalueBit) != 0, "a written matrix must be writable");
    if (kind_ == Kind::Other)
      write_ = [](void* m, Eigen::Index i, Eigen::Index j, double v) {
        static_cast<Derived*>(m)->coeffRef(i, j) = static_cast<typename Derived::Scalar>(v);
      };
  }

  void set(Eigen::Index i, Eigen::Index j, double v) const noexcept {
    const Eigen::Index k = i * row_stride_ + j * col_stride_;
    switch (kind_) {
      case Kind::Double: static_cast<double*>(writable(data_))[k] = v; return;
      case Kind::Float: static_cast<float*>(writable(data_))[k] = static_cast<float>(v); return;
      case Kind::Other: break;
    }
    write_(writable(object_), i, j, v);
  }

 private:
  // The constructor took the matrix as non-const, so the reader's pointers
  // to it may be written through.
  static void* writable(const void* p) noexcept { return const_cast<void*>(p); }

  void (*write_)(void*, Eigen::Index, Eigen::Index, double) = nullptr;
};

}  // namespace deform::detail
