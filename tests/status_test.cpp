#include <catch2/catch.hpp>

#include <deform/detail/common/guard.hpp>
#include <deform/status.hpp>

#include <stdexcept>

TEST_CASE("Status carries a code and a message") {
  const deform::Status ok;
  CHECK(ok.ok());
  CHECK(ok.to_string() == "Ok");
  const deform::Status bad = deform::Status::invalid_input("face 3: index 9 out of range");
  CHECK_FALSE(bad.ok());
  CHECK(bad.code() == deform::StatusCode::InvalidInput);
  CHECK(bad.to_string() == "InvalidInput: face 3: index 9 out of range");
}

TEST_CASE("guarded turns exceptions into a status") {
  const deform::Status s = deform::detail::guarded([]() -> deform::Status {
    throw std::runtime_error("boom");
  });
  CHECK(s.code() == deform::StatusCode::NumericalIssue);
  CHECK(s.message().find("boom") != std::string::npos);
  const deform::Status m = deform::detail::guarded([]() -> deform::Status { throw std::bad_alloc(); });
  CHECK(m.code() == deform::StatusCode::OutOfMemory);
}
