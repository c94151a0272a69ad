// Shared helpers for the bench binaries: timing, medians, arguments, machine
// description, CSV output. Bench binaries are not tests: they measure.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <malloc.h>
#include <sstream>
#include <string>
#include <vector>

#include <deform/simd.hpp>

namespace bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Median of a sample (copied: the caller's order is kept).
inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// Runs f() `repeats` times and returns the median wall time in seconds.
template <class F>
double median_time(int repeats, F&& f) {
  std::vector<double> t;
  t.reserve(static_cast<size_t>(repeats));
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    f();
    t.push_back(seconds_since(t0));
  }
  return median(t);
}

/// Keeps a value alive so the optimizer cannot drop the computation.
/// Heap bytes in use (glibc's mallinfo2: small blocks plus mmapped ones):
/// the difference across a construction is what that object holds.
inline double heap_bytes() {
  const struct mallinfo2 m = mallinfo2();
  return double(m.uordblks) + double(m.hblkhd);
}

template <class T>
inline void do_not_optimize(const T& value) {
  asm volatile("" : : "g"(&value) : "memory");
}

/// Command line: --quick | --full (size preset), --out DIR (CSV folder),
/// --only NAME (one section of a bench).
struct Args {
  enum class Size { Quick, Default, Full } size = Size::Default;
  std::string out = ".";
  std::string only;  // empty: every section
  bool quick() const { return size == Size::Quick; }
  /// True when section `name` is to run.
  bool runs(const char* name) const { return only.empty() || only == name; }
  bool full() const { return size == Size::Full; }
};

inline Args parse_args(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    if (s == "--quick") a.size = Args::Size::Quick;
    else if (s == "--full") a.size = Args::Size::Full;
    else if (s == "--out" && i + 1 < argc) a.out = argv[++i];
    else if (s == "--only" && i + 1 < argc) a.only = argv[++i];
    else {
      std::fprintf(stderr, "usage: %s [--quick|--full] [--out DIR] [--only SECTION]\n", argv[0]);
      std::exit(2);
    }
  }
  return a;
}

/// "AMD EPYC ..., g++ 12.2.0, flags" for the report header.
inline std::string machine_description() {
  std::string cpu = "unknown CPU";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  std::ostringstream s;
  s << cpu << "; compiler " << __VERSION__;
#ifdef __AVX512F__
  s << "; compiled for AVX-512";
#elif defined(__AVX2__)
  s << "; compiled for AVX2";
#else
  s << "; compiled without -march";
#endif
  s << "; kernels run " << deform::simd_isa() << " (CPU " << deform::cpu_simd_isa() << ")";
#ifdef NDEBUG
  s << "; NDEBUG";
#endif
  return s.str();
}

/// A CSV file whose first line is a '# machine' comment, then the header.
class Csv {
 public:
  Csv(const std::string& path, const std::string& header) : out_(path) {
    out_ << "# " << machine_description() << "\n" << header << "\n";
  }
  bool ok() const { return static_cast<bool>(out_); }
  template <class... T>
  void row(const T&... fields) {
    std::ostringstream s;
    s.precision(6);
    bool first = true;
    ((s << (first ? "" : ",") << fields, first = false), ...);
    out_ << s.str() << "\n";
    out_.flush();
  }

 private:
  std::ofstream out_;
};

}  // namespace bench
