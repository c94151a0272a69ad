// deform: one status type for every fallible call in the library.
#pragma once

#include <string>
#include <utility>

namespace deform {

/// What went wrong, if anything. Every fallible call reports through `Status`;
/// the library never prints, aborts or lets an exception escape its API.
/// Stopping an iteration early is not a failure: ArapResult::stop and
/// ShapeMatchingStepResult::converged report it, with an Ok status.
enum class StatusCode {
  Ok = 0,          ///< success
  InvalidInput,    ///< the caller's data violates a documented precondition
  IoError,         ///< a file could not be opened, read or written
  NumericalIssue,  ///< a factorization failed or a non-finite value appeared
  NotInitialized,  ///< a solver was used before a successful compute()
  OutOfMemory      ///< an allocation failed (std::bad_alloc was caught)
};

/// Short name of a code, e.g. "InvalidInput".
inline const char* to_string(StatusCode code) noexcept {
  switch (code) {
    case StatusCode::Ok: return "Ok";
    case StatusCode::InvalidInput: return "InvalidInput";
    case StatusCode::IoError: return "IoError";
    case StatusCode::NumericalIssue: return "NumericalIssue";
    case StatusCode::NotInitialized: return "NotInitialized";
    case StatusCode::OutOfMemory: return "OutOfMemory";
  }
  return "Unknown";
}

/// A code plus a human-readable message naming the problem (line number,
/// face index, cluster, ...). A default-constructed Status is Ok.
class Status {
 public:
  /// Ok, with no message.
  Status() = default;
  /// `code` with a message naming the problem.
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  /// Ok (the same as Status()).
  static Status Ok() { return Status(); }
  /// InvalidInput: the caller's data violates a precondition.
  static Status invalid_input(std::string m) { return {StatusCode::InvalidInput, std::move(m)}; }
  /// IoError: a file could not be opened, read or written.
  static Status io_error(std::string m) { return {StatusCode::IoError, std::move(m)}; }
  /// NumericalIssue: a factorization failed or a value became non-finite.
  static Status numerical_issue(std::string m) { return {StatusCode::NumericalIssue, std::move(m)}; }
  /// NotInitialized: used before a successful compute().
  static Status not_initialized(std::string m) { return {StatusCode::NotInitialized, std::move(m)}; }
  /// OutOfMemory: an allocation failed.
  static Status out_of_memory(std::string m) { return {StatusCode::OutOfMemory, std::move(m)}; }

  /// True when the code is Ok.
  bool ok() const noexcept { return code_ == StatusCode::Ok; }
  /// Same as ok().
  explicit operator bool() const noexcept { return ok(); }
  /// What kind of problem, or Ok.
  StatusCode code() const noexcept { return code_; }
  /// The problem in words (empty when Ok).
  const std::string& message() const noexcept { return message_; }

  /// "Ok" or "InvalidInput: <message>".
  std::string to_string() const {
    if (ok()) return "Ok";
    return std::string(deform::to_string(code_)) + ": " + message_;
  }

 private:
  StatusCode code_ = StatusCode::Ok;
  std::string message_;
};

}  // namespace deform
