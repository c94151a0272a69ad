// field_count<T>(): the number of fields of an aggregate T without bases, found
// by brace-initializing it from ever more values that convert to anything (the
// technique of Boost.PFR). Tests use it to check that a struct's list of its
// own fields (a fields() tie) names every field.
#pragma once

#include <cstddef>
#include <type_traits>
#include <utility>

namespace deform_test {
namespace detail {

/// Converts to any type (declared only: used in unevaluated contexts).
struct AnyField {
  template <class T>
  operator T() const;
};

template <class T, class Indices, class = void>
struct BraceInitializable : std::false_type {};
template <class T, std::size_t... I>
struct BraceInitializable<T, std::index_sequence<I...>, std::void_t<decltype(T{(void(I), AnyField{})...})>> : std::true_type {};

}  // namespace detail

/// Fields of the aggregate T (no base classes).
template <class T, std::size_t N = 0>
constexpr std::size_t field_count() {
  static_assert(std::is_aggregate_v<T>, "field_count: T must be an aggregate");
  if constexpr (detail::BraceInitializable<T, std::make_index_sequence<N + 1>>::value)
    return field_count<T, N + 1>();
  else
    return N;
}

}  // namespace deform_test
