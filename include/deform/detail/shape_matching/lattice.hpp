// Fast summation over lattice regions (Rivers & James 2007, "FastLSM",
// Sec. 4.1): with one particle per lattice cell and one cubic region of
// half-width w per occupied cell, every per-region sum of a per-particle
// quantity is a box filter, computed separably (one sliding window per axis),
// so the cost per particle does not grow with w.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "deform/detail/common/parallel.hpp"

namespace deform::detail {

template <class Scalar, int Dim>
class LatticeSums {
 public:
  static constexpr int kMaxChannels = Dim * Dim + Dim + 1;

  /// cells: #P by Dim non-negative integer cell coordinates, one particle per
  /// cell. Returns false (and stays disabled) when two particles share a cell
  /// or the bounding grid is too sparse for dense sums to pay.
  bool build(const std::vector<std::array<int, 3>>& cells, int half_width) {
    enabled_ = false;
    w_ = half_width;
    dims_ = {{1, 1, 1}};
    for (const auto& c : cells)
      for (int d = 0; d < Dim; ++d) dims_[d] = std::max(dims_[d], c[d] + 1);
    const std::int64_t total = std::int64_t(dims_[0]) * dims_[1] * dims_[2];
    if (total > 8 * std::int64_t(cells.size()) + 4096 || total > (std::int64_t(1) << 30)) return false;
    cells_ = static_cast<int>(total);
    cell_.resize(cells.size());
    std::vector<char> used(static_cast<size_t>(cells_), 0);
    for (size_t i = 0; i < cells.size(); ++i) {
      const int id = cells[i][0] + dims_[0] * (cells[i][1] + dims_[1] * cells[i][2]);
      if (used[static_cast<size_t>(id)]) return false;
      used[static_cast<size_t>(id)] = 1;
      cell_[i] = id;
    }
    a_.assign(static_cast<size_t>(cells_) * kMaxChannels, Scalar(0));
    b_.assign(a_.size(), Scalar(0));
    full_ = cells_ == static_cast<int>(cells.size());
    input_b_ = false;
    enabled_ = true;
    return true;
  }

  /// The grid, cells and half-width of `other` (built), with room for
  /// `channels` values per cell (one of Dim, Dim^2 + Dim, Dim^2 + Dim + 1):
  /// the same region sums in another precision.
  template <class OtherScalar>
  void mirror(const LatticeSums<OtherScalar, Dim>& other, int channels) {
    enabled_ = other.enabled_;
    w_ = other.w_;
    cells_ = other.cells_;
    full_ = other.full_;
    input_b_ = false;
    dims_ = other.dims_;
    cell_ = other.cell_;
    a_.assign(static_cast<size_t>(cells_) * channels, Scalar(0));
    b_.assign(a_.size(), Scalar(0));
  }

  bool enabled() const noexcept { return enabled_; }
  /// Bytes held by the grid and the cell map.
  std::size_t memory_bytes() const noexcept {
    return sizeof(Scalar) * (a_.size() + b_.size()) + sizeof(int) * cell_.size();
  }
  int cell(int i) const noexcept { return cell_[static_cast<size_t>(i)]; }

  /// The input grid with `channels` values per cell, zero in the empty
  /// cells: fill every channel of every occupied cell, then call
  /// sum(channels), which returns the region sums per cell.
  /// The sums of the last sum() stay valid until the next sum(): the input
  /// is the other buffer, so it may be filled from them.
  Scalar* input(int channels) {
    Scalar* in = input_b_ ? b_.data() : a_.data();
    if (!full_) std::memset(in, 0, sizeof(Scalar) * static_cast<size_t>(cells_) * channels);  // full: all overwritten
    return in;
  }

  /// threads: the lines of a pass are independent, so they split across
  /// threads with the same result bit for bit.
  const Scalar* sum(int channels, int threads = 1) {
    Scalar* src = input_b_ ? b_.data() : a_.data();
    Scalar* dst = input_b_ ? a_.data() : b_.data();
    for (int axis = 0; axis < Dim; ++axis) {
      pass(src, dst, axis, channels, threads);
      std::swap(src, dst);
    }
    input_b_ = src == a_.data();  // the next input goes to the buffer not holding these sums
    return src;
  }

 private:
  // out[i] = sum of in[k] for |k - i| <= w along `axis` (clipped at the grid).
  void pass(const Scalar* in, Scalar* out, int axis, int ch, int threads) const {
    switch (ch) {  // compile-time channel counts vectorize the inner loops
      case Dim: return pass_n<Dim>(in, out, axis, threads);
      case Dim * Dim + Dim: return pass_n<Dim * Dim + Dim>(in, out, axis, threads);
      case Dim * Dim + Dim + 1: return pass_n<Dim * Dim + Dim + 1>(in, out, axis, threads);
      default: return;
    }
  }
  // With Dim channels (the matrix-free products) and half-widths up to
  // this, each window along x is summed directly: 2w additions a value with
  // no dependence between neighbours, so the loop vectorizes along the line.
  // Wider windows, and the fits' Dim^2 + Dim channels, whose sliding window
  // vectorizes over the channels already, slide.
  static constexpr int kDirectWindow = 2;

  template <int CH>
  void pass_n(const Scalar* in, Scalar* out, int axis, int threads) const {
    const int L = dims_[axis];
    const std::int64_t stride = (axis == 0 ? 1 : axis == 1 ? dims_[0] : std::int64_t(dims_[0]) * dims_[1]) * CH;
    const int o1 = axis == 0 ? 1 : 0, o2 = axis == 2 ? 1 : 2;
    const std::int64_t s1 = o1 == 0 ? 1 : dims_[0];
    const std::int64_t s2 = o2 == 1 ? dims_[0] : std::int64_t(dims_[0]) * dims_[1];
    const int n1 = dims_[o1], n2 = Dim == 2 && o2 == 2 ? 1 : dims_[o2];
    const int reach = std::min(w_, L - 1);
    if (axis == 0 && w_ <= kDirectWindow && CH <= Dim) {
      // each line is contiguous: the window summed directly, in[j - w] + ...
      // + in[j + w] in order, so that the inner loop runs over the whole line
      // (channels and cells alike) in vector registers
      parallel_for(n1 * n2, threads, [&](int line) {
          const int a = line % n1, b = line / n1;
          const std::int64_t base = (a * s1 + b * s2) * CH;
          const Scalar* src = in + base;
          Scalar* dst = out + base;
          const int w = w_, n = L * CH;
          auto clipped = [&](int i) {  // a cell whose window leaves the line
            for (int c = 0; c < CH; ++c) {
              Scalar acc = 0;
              for (int k = std::max(0, i - w); k <= std::min(L - 1, i + w); ++k) acc += src[k * CH + c];
              dst[i * CH + c] = acc;
            }
          };
          for (int i = 0; i < std::min(w, L); ++i) clipped(i);
          for (int j = w * CH; j < n - w * CH; ++j) {
            Scalar acc = src[j - w * CH];
            for (int t = 1 - w; t <= w; ++t) acc += src[j + t * CH];
            dst[j] = acc;
          }
          for (int i = std::max(w, L - w); i < L; ++i) clipped(i);
        }, std::max(1, kCheapItems / std::max(1, L)));
      return;
    }
    if (axis == 0) {  // each line is contiguous: one sliding window per line
      parallel_for(n1 * n2, threads, [&](int line) {
          const int a = line % n1, b = line / n1;
          const std::int64_t base = (a * s1 + b * s2) * CH;
          const Scalar* src = in + base;
          Scalar* dst = out + base;
          Scalar acc[CH];
          for (int c = 0; c < CH; ++c) acc[c] = 0;
          for (int k = 0; k <= reach; ++k)
            for (int c = 0; c < CH; ++c) acc[c] += src[k * stride + c];
          for (int i = 0; i < L; ++i) {
            for (int c = 0; c < CH; ++c) dst[i * stride + c] = acc[c];
            if (i + w_ + 1 < L)
              for (int c = 0; c < CH; ++c) acc[c] += src[(i + w_ + 1) * stride + c];
            if (i - w_ >= 0)
              for (int c = 0; c < CH; ++c) acc[c] -= src[(i - w_) * stride + c];
          }
        }, std::max(1, kCheapItems / std::max(1, L)));
      return;
    }
    // Along y or z the lines next to each other in x are contiguous: slide a
    // whole run of them at once, out[i] = out[i - 1] + in[i + w] - in[i - w - 1],
    // the additions of the single-line window in the same order (same bits).
    constexpr int kRun = 256;  // cells of x per work item
    const int runs = (n1 + kRun - 1) / kRun;
    parallel_for(runs * n2, threads, [&](int item) {
        const int r = item % runs, b = item / runs;
        const int a0 = r * kRun, len = (std::min(n1, a0 + kRun) - a0) * CH;
        const std::int64_t base = (a0 * s1 + b * s2) * CH;
        const Scalar* src = in + base;
        Scalar* dst = out + base;
        for (int j = 0; j < len; ++j) dst[j] = 0;
        for (int k = 0; k <= reach; ++k) {
          const Scalar* s = src + k * stride;
          for (int j = 0; j < len; ++j) dst[j] += s[j];
        }
        for (int i = 1; i < L; ++i) {
          Scalar* d = dst + i * stride;
          const Scalar* prev = d - stride;
          const Scalar* add = i + w_ < L ? src + (i + w_) * stride : nullptr;
          const Scalar* sub = i - w_ - 1 >= 0 ? src + (i - w_ - 1) * stride : nullptr;
          if (add && sub)
            for (int j = 0; j < len; ++j) d[j] = (prev[j] + add[j]) - sub[j];
          else if (add)
            for (int j = 0; j < len; ++j) d[j] = prev[j] + add[j];
          else if (sub)
            for (int j = 0; j < len; ++j) d[j] = prev[j] - sub[j];
          else
            for (int j = 0; j < len; ++j) d[j] = prev[j];
        }
      }, std::max(1, kCheapItems / std::max(1, L * kRun)));
  }

  template <class, int>
  friend class LatticeSums;

  bool enabled_ = false;
  bool full_ = false;     // every cell of the grid holds a particle
  bool input_b_ = false;  // input() and sum() start from b_ (a_ holds the last sums)
  int w_ = 0, cells_ = 0;
  std::array<int, 3> dims_{{1, 1, 1}};
  std::vector<int> cell_;
  std::vector<Scalar> a_, b_;
};

}  // namespace deform::detail
