// deform/simd.hpp: the ISA the dispatched kernels run on, as benches report it.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <cstring>

#include "deform/simd.hpp"

TEST_CASE("simd_isa names the level in use, at most the CPU's", "[simd]") {
  const char* isa = deform::simd_isa();
  const char* cpu = deform::cpu_simd_isa();
  const auto rank = [](const char* s) { return !std::strcmp(s, "avx512") ? 2 : !std::strcmp(s, "avx2") ? 1 : 0; };
  CHECK((!std::strcmp(isa, "avx512") || !std::strcmp(isa, "avx2") || !std::strcmp(isa, "scalar")));
  CHECK(rank(isa) <= rank(cpu));
  const char* asked = std::getenv("DEFORM_SIMD");
  if (!asked) CHECK(std::strcmp(isa, cpu) == 0);
}
