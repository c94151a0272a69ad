// detail/common/simd_level.hpp: the level is the CPU's, lowered by DEFORM_SIMD.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <string>

#include "deform/detail/common/simd_level.hpp"

using deform::detail::SimdLevel;

namespace {

/// Sets (or, with nullptr, unsets) DEFORM_SIMD for a scope.
class ScopedSimdEnv {
 public:
  explicit ScopedSimdEnv(const char* value) {
    if (const char* old = std::getenv("DEFORM_SIMD")) had_ = true, old_ = old;
    value ? setenv("DEFORM_SIMD", value, 1) : unsetenv("DEFORM_SIMD");
  }
  ~ScopedSimdEnv() { had_ ? setenv("DEFORM_SIMD", old_.c_str(), 1) : unsetenv("DEFORM_SIMD"); }

 private:
  bool had_ = false;
  std::string old_;
};

}  // namespace

TEST_CASE("parse_simd_level reads the three names and falls back on anything else", "[simd]") {
  using deform::detail::parse_simd_level;
  CHECK(parse_simd_level("avx512", SimdLevel::Scalar) == SimdLevel::Avx512);
  CHECK(parse_simd_level("avx2", SimdLevel::Scalar) == SimdLevel::Avx2);
  CHECK(parse_simd_level("scalar", SimdLevel::Avx512) == SimdLevel::Scalar);
  CHECK(parse_simd_level("AVX2", SimdLevel::Avx512) == SimdLevel::Avx512);
  CHECK(parse_simd_level("", SimdLevel::Avx2) == SimdLevel::Avx2);
  CHECK(parse_simd_level(nullptr, SimdLevel::Avx2) == SimdLevel::Avx2);
}

TEST_CASE("DEFORM_SIMD lowers the detected level and never raises it", "[simd]") {
  const SimdLevel cpu = deform::detail::detect_simd_level();
  {
    const ScopedSimdEnv e(nullptr);
    CHECK(deform::detail::simd_level_uncached() == cpu);
  }
  {
    const ScopedSimdEnv e("scalar");
    CHECK(deform::detail::simd_level_uncached() == SimdLevel::Scalar);
  }
  {
    const ScopedSimdEnv e("avx2");
    CHECK(deform::detail::simd_level_uncached() == (cpu == SimdLevel::Scalar ? SimdLevel::Scalar : SimdLevel::Avx2));
  }
  {
    const ScopedSimdEnv e("avx512");  // asks for the top: gets the CPU's
    CHECK(deform::detail::simd_level_uncached() == cpu);
  }
  {
    const ScopedSimdEnv e("sse9");
    CHECK(deform::detail::simd_level_uncached() == cpu);
  }
  CHECK(std::string(deform::detail::simd_level_name(SimdLevel::Avx512)) == "avx512");
  CHECK(std::string(deform::detail::simd_level_name(SimdLevel::Avx2)) == "avx2");
  CHECK(std::string(deform::detail::simd_level_name(SimdLevel::Scalar)) == "scalar");
}
