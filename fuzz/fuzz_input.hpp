// Turns fuzzer bytes into numbers: a small cursor that yields zeros once the
// input is used up, so every input decodes to a well-defined problem.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

class FuzzInput {
 public:
  FuzzInput(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  uint8_t byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  int integer(int lo, int hi) {  // in [lo, hi]
    const unsigned v = unsigned(byte()) | (unsigned(byte()) << 8);
    return lo + int(v % unsigned(hi - lo + 1));
  }
  /// Mostly small grid values, sometimes NaN, Inf, huge, tiny or repeated.
  double coordinate() {
    const uint8_t kind = byte();
    switch (kind % 32) {
      case 0: return std::numeric_limits<double>::quiet_NaN();
      case 1: return std::numeric_limits<double>::infinity();
      case 2: return 1e300;
      case 3: return 1e-300;
      case 4: return 0.0;
      default: return (int(byte()) - 128) / 16.0;
    }
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};
