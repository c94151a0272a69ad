// A member that a move resets in the source, so that a class can keep its
// defaulted moves (no member list to keep by hand) and still leave a
// moved-from object that reads as never computed.
#pragma once

#include <utility>

namespace deform::detail {

/// Holds a T; copies copy it, moves take it and set the source to
/// `moved_from` (given once, at construction). The moves are noexcept, so
/// copying `moved_from` must not throw: a bool, an int, a Status with a
/// message short enough to need no allocation.
template <class T>
class ResetOnMove {
 public:
  ResetOnMove(T value, T moved_from) : value_(std::move(value)), moved_from_(std::move(moved_from)) {}
  ResetOnMove(const ResetOnMove&) = default;
  ResetOnMove& operator=(const ResetOnMove&) = default;
  ResetOnMove(ResetOnMove&& o) noexcept : value_(std::move(o.value_)), moved_from_(o.moved_from_) {
    o.value_ = o.moved_from_;
  }
  ResetOnMove& operator=(ResetOnMove&& o) noexcept {
    if (this != &o) {
      value_ = std::move(o.value_);
      o.value_ = o.moved_from_;
    }
    return *this;
  }
  ResetOnMove& operator=(const T& value) {
    value_ = value;
    return *this;
  }
  operator const T&() const noexcept { return value_; }

 private:
  T value_;
  T moved_from_;
};

}  // namespace deform::detail
