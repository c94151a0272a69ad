// The thread count that `threads = 0` in an options struct stands for. The
// library's threads are its own (WorkerPool, std::thread), so the count reads
// the process's environment and CPU limits, never the compiler's flags: every
// translation unit, built with -fopenmp or without, gets the same count.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <thread>

#if defined(__linux__)
#include <sched.h>
#endif

namespace deform::detail {

/// The leading positive integer of s ("4", "4,2" as OMP_NUM_THREADS lists
/// nest levels); 0 when s is null, empty or does not start with one.
inline int parse_thread_count(const char* s) noexcept {
  if (!s) return 0;
  while (*s == ' ' || *s == '\t') ++s;
  long n = 0;
  for (; *s >= '0' && *s <= '9'; ++s) {
    n = n * 10 + (*s - '0');
    if (n > 4096) return 4096;  // more threads than any pool would start
  }
  return static_cast<int>(n);
}

/// CPUs the cgroup's quota grants (cgroup v2 cpu.max, else v1's
/// cfs_quota_us / cfs_period_us), rounded up; 0 when there is no quota.
inline int cgroup_cpu_quota() noexcept {
#if defined(__linux__)
  long long quota = -1, period = 0;
  if (std::FILE* f = std::fopen("/sys/fs/cgroup/cpu.max", "r")) {
    char q[32] = {0};
    if (std::fscanf(f, "%31s %lld", q, &period) == 2 && q[0] >= '0' && q[0] <= '9') quota = std::atoll(q);
    std::fclose(f);
  } else if (std::FILE* fq = std::fopen("/sys/fs/cgroup/cpu/cpu.cfs_quota_us", "r")) {
    if (std::fscanf(fq, "%lld", &quota) != 1) quota = -1;
    std::fclose(fq);
    if (std::FILE* fp = std::fopen("/sys/fs/cgroup/cpu/cpu.cfs_period_us", "r")) {
      if (std::fscanf(fp, "%lld", &period) != 1) period = 0;
      std::fclose(fp);
    }
  }
  if (quota > 0 && period > 0) return static_cast<int>((quota + period - 1) / period);
#endif
  return 0;
}

/// CPUs this process may run on: its affinity mask (taskset, a container's
/// cpuset), capped by the cgroup's CPU quota (docker --cpus). At least 1.
inline int available_cpus() noexcept {
  int n = 0;
#if defined(__linux__)
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) n = CPU_COUNT(&set);
#endif
  if (n <= 0) n = static_cast<int>(std::thread::hardware_concurrency());
  const int quota = cgroup_cpu_quota();
  if (quota > 0 && quota < n) n = quota;
  return n > 0 ? n : 1;
}

/// The count for `threads = 0`, read afresh: DEFORM_NUM_THREADS, else the
/// first entry of OMP_NUM_THREADS (kept so that jobs which set it keep their
/// count), else available_cpus() (docs/migration.md).
inline int default_thread_count_uncached() noexcept {
  if (const int n = parse_thread_count(std::getenv("DEFORM_NUM_THREADS"))) return n;
  if (const int n = parse_thread_count(std::getenv("OMP_NUM_THREADS"))) return n;
  return available_cpus();
}

/// default_thread_count_uncached(), read once per process.
inline int default_thread_count() noexcept {
  static const int n = default_thread_count_uncached();
  return n;
}

}  // namespace deform::detail
