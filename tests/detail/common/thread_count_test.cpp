// detail/common/thread_count.hpp: what threads = 0 stands for, read from the
// environment and the process's CPU limits, never from compiler flags.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <string>

#include <sched.h>

#include "deform/detail/common/thread_count.hpp"

namespace {

/// Sets (or, with nullptr, unsets) an environment variable for a scope.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) had_ = true, old_ = old;
    value ? setenv(name, value, 1) : unsetenv(name);
  }
  ~ScopedEnv() { had_ ? setenv(name_, old_.c_str(), 1) : unsetenv(name_); }

 private:
  const char* name_;
  bool had_ = false;
  std::string old_;
};

}  // namespace

TEST_CASE("parse_thread_count reads the leading positive integer, 0 otherwise", "[threads]") {
  using deform::detail::parse_thread_count;
  CHECK(parse_thread_count(nullptr) == 0);
  CHECK(parse_thread_count("") == 0);
  CHECK(parse_thread_count("0") == 0);
  CHECK(parse_thread_count("-3") == 0);
  CHECK(parse_thread_count("abc") == 0);
  CHECK(parse_thread_count("3") == 3);
  CHECK(parse_thread_count(" 12") == 12);
  CHECK(parse_thread_count("4,2") == 4);  // OMP_NUM_THREADS's nested list: the outer level
  CHECK(parse_thread_count("99999999999999999999") == 4096);
}

TEST_CASE("threads = 0: DEFORM_NUM_THREADS, then OMP_NUM_THREADS, then the CPUs this process may use", "[threads]") {
  using deform::detail::default_thread_count_uncached;
  {
    const ScopedEnv d("DEFORM_NUM_THREADS", "3"), o("OMP_NUM_THREADS", "5");
    CHECK(default_thread_count_uncached() == 3);
  }
  {
    const ScopedEnv d("DEFORM_NUM_THREADS", nullptr), o("OMP_NUM_THREADS", "5,2");
    CHECK(default_thread_count_uncached() == 5);
  }
  {
    const ScopedEnv d("DEFORM_NUM_THREADS", "junk"), o("OMP_NUM_THREADS", nullptr);
    CHECK(default_thread_count_uncached() == deform::detail::available_cpus());
  }
  CHECK(deform::detail::available_cpus() >= 1);
}

TEST_CASE("available_cpus follows the affinity mask", "[threads]") {
  cpu_set_t all;
  REQUIRE(sched_getaffinity(0, sizeof(all), &all) == 0);
  int first = 0;
  while (first < CPU_SETSIZE && !CPU_ISSET(first, &all)) ++first;
  REQUIRE(first < CPU_SETSIZE);
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(first, &one);
  REQUIRE(sched_setaffinity(0, sizeof(one), &one) == 0);
  const int pinned = deform::detail::available_cpus();
  REQUIRE(sched_setaffinity(0, sizeof(all), &all) == 0);
  CHECK(pinned == 1);
  const int quota = deform::detail::cgroup_cpu_quota();
  const int unpinned = deform::detail::available_cpus();
  CHECK(unpinned <= CPU_COUNT(&all));
  CHECK((quota > 0 ? unpinned <= quota : unpinned == CPU_COUNT(&all)));
}
