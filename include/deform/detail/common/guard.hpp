// Exception firewall used at every public entry point.
#pragma once

#include <exception>
#include <new>

#include "deform/status.hpp"

namespace deform::detail {

/// Runs `body` (which returns a Status) and converts any exception into a
/// Status, so that no exception escapes the library's API.
template <class Body>
Status guarded(Body&& body) noexcept {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return Status::out_of_memory("allocation failed");
  } catch (const std::exception& e) {
    return Status(StatusCode::NumericalIssue, std::string("internal error: ") + e.what());
  } catch (...) {
    return Status(StatusCode::NumericalIssue, "internal error: unknown exception");
  }
}

}  // namespace deform::detail
