// The OBJ text parser behind deform/io/obj.hpp (the accepted syntax and the
// index rule are documented there). Counts is deform::ObjReadInfo: a template
// parameter, so that this file needs no public header.
#pragma once

#include <Eigen/Core>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ostream>
#include <string>
#include <system_error>
#include <vector>

#include "deform/status.hpp"

namespace deform::detail {

inline bool obj_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
inline bool obj_word(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

/// Parses an OBJ text in memory. With keep_attributes false, vt/vn lines are
/// only counted (for index checks), not parsed.
class ObjParser {
 public:
  ObjParser(const char* begin, const char* end, bool keep_attributes)
      : p_(begin), end_(end), keep_(keep_attributes) {}

  template <class Counts>
  Status run(Counts& info) {
    if (end_ - p_ >= 3 && std::memcmp(p_, "\xEF\xBB\xBF", 3) == 0) p_ += 3;
    // A NUL byte never occurs in a text file: report binary data up front
    // (memchr is far faster than the parse, so this costs nothing).
    if (const void* nul = std::memchr(p_, 0, static_cast<size_t>(end_ - p_))) {
      line_ = 1;
      // lines end as the parse below ends them: LF, CRLF, or a lone CR
      for (const char* c = p_; c < static_cast<const char*>(nul); ++c)
        line_ += *c == '\n' || (*c == '\r' && (c + 1 == end_ || c[1] != '\n'));
      info.lines = line_;
      return error("binary data (NUL byte); not an OBJ text file");
    }
    const char* nl = nullptr;  // the next LF at or after p_, end_ when none is left (so a text without LFs is scanned once)
    while (p_ < end_) {
      if (!nl || nl < p_) {
        nl = static_cast<const char*>(std::memchr(p_, '\n', static_cast<size_t>(end_ - p_)));
        if (!nl) nl = end_;
      }
      const char* le = nl;
      // A CR that is not the CR of a CRLF ends a line too (classic Mac OS).
      const char* cr = static_cast<const char*>(std::memchr(p_, '\r', static_cast<size_t>(le - p_)));
      if (cr && cr + 1 < le) le = cr;
      ++line_;
      Status s = statement(p_, le, info);
      if (!s.ok()) {
        info.lines = line_;
        return s;
      }
      p_ = le < end_ ? le + 1 : end_;
    }
    info.lines = line_;
    return check_positive_indices();
  }

  std::vector<double> v, tc, n;  // packed 3, 2, 3 per element
  std::vector<int> f, ftc, fn;   // packed 3 per triangle
  bool all_vt = true, all_vn = true;

 private:
  Status error(const std::string& what) const {
    return Status::invalid_input("line " + std::to_string(line_) + ": " + what);
  }

  static std::string show(const char* a, const char* b) {
    std::string s;
    for (; a < b && !obj_space(*a) && s.size() < 24; ++a) {
      const unsigned char c = static_cast<unsigned char>(*a);
      if (c < 0x20 || c == 0x7f) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "\\x%02x", c);
        s += hex;
      } else {
        s += *a;
      }
    }
    return s;
  }

  static bool binary_byte(char ch) {
    const unsigned char c = static_cast<unsigned char>(ch);
    return (c < 0x20 && !obj_space(ch)) || c == 0x7f;
  }

  static const char* skip_space(const char* q, const char* le) {
    while (q < le && obj_space(*q)) ++q;
    return q;
  }
  static bool at_end(const char* q, const char* le) { return q >= le || *q == '#'; }

  template <class Counts>
  Status statement(const char* q, const char* le, Counts& info) {
    q = skip_space(q, le);
    if (at_end(q, le)) return Status();
    const char* kw = q;
    while (q < le && obj_word(*q)) ++q;
    if (q == kw || (q < le && !obj_space(*q) && *q != '#')) {
      if (binary_byte(*q) || static_cast<unsigned char>(*q) >= 0x80)
        return error("binary or non-text data (byte '" + show(q, q + 1) + "')");
      return error("unrecognised statement '" + show(kw, le) + "'");
    }
    const size_t len = static_cast<size_t>(q - kw);
    if (len == 1 && kw[0] == 'v') {
      ++info.vertices;
      return numbers(q, le, 3, 7, "vertex", v, 3);
    }
    if (len == 1 && kw[0] == 'f') {
      ++info.polygons;
      return face(q, le, info);
    }
    if (len == 2 && kw[0] == 'v' && kw[1] == 't') {
      ++info.texcoords;
      ++n_tc_;
      return keep_ ? numbers(q, le, 1, 3, "texture coordinate", tc, 2) : Status();
    }
    if (len == 2 && kw[0] == 'v' && kw[1] == 'n') {
      ++info.normals;
      ++n_n_;
      return keep_ ? numbers(q, le, 3, 3, "normal", n, 3) : Status();
    }
    ++info.skipped_statements;
    return Status();
  }

  // Reads between lo and hi finite numbers, stores the first `keep` (padding
  // with 0).
  Status numbers(const char* q, const char* le, int lo, int hi, const char* what,
                 std::vector<double>& out, int keep) {
    double x[7];
    int k = 0;
    for (;;) {
      q = skip_space(q, le);
      if (at_end(q, le)) break;
      if (k == hi) return error(std::string(what) + " has more than " + std::to_string(hi) + " numbers");
      const char* tok = q;
      if (*q == '+' && q + 1 < le && *(q + 1) != '-' && *(q + 1) != '+') ++q;
      const auto r = std::from_chars(q, le, x[k]);
      q = r.ptr;
      if (r.ec == std::errc::result_out_of_range) {
        if (!reparse_out_of_range(tok, le, x[k]))
          return error(std::string(what) + " coordinate '" + show(tok, le) + "' is out of range");
      } else if (r.ec != std::errc() || (q < le && !obj_space(*q) && *q != '#')) {
        return error(std::string(what) + " coordinate '" + show(tok, le) + "' is not a number");
      }
      if (!std::isfinite(x[k]))
        return error(std::string(what) + " coordinate '" + show(tok, le) + "' is not finite");
      ++k;
    }
    if (k < lo)
      return error(std::string(what) + " needs " + std::to_string(lo) + " numbers, got " + std::to_string(k));
    for (int i = 0; i < keep; ++i) out.push_back(i < k ? x[i] : 0.0);
    return Status();
  }

  // from_chars reports underflow (1e-400) and overflow alike; strtod tells
  // them apart (underflow gives a tiny or zero finite value).
  static bool reparse_out_of_range(const char* tok, const char* le, double& x) {
    const char* e = tok;
    while (e < le && !obj_space(*e) && *e != '#') ++e;
    const std::string s(tok, e);
    char* stop = nullptr;
    x = std::strtod(s.c_str(), &stop);
    return stop == s.c_str() + s.size() && std::isfinite(x);
  }

  // One signed index; `count` elements defined so far. Returns 0-based index
  // in `out` (positive ones are checked against the final count later).
  Status index(const char*& q, const char* le, long long count, const char* what,
               long long& max_pos, long long& max_line, int& out) {
    bool neg = false;
    if (q < le && (*q == '-' || *q == '+')) neg = *q++ == '-';
    const char* d = q;
    long long val = 0;
    while (q < le && *q >= '0' && *q <= '9') {
      val = val * 10 + (*q++ - '0');
      if (val > 2147483647LL) return error(std::string(what) + " index is too large");
    }
    if (q == d) return error("bad face corner '" + show(d, le) + "' (expected an index)");
    if (val == 0) return error(std::string(what) + " index 0 (OBJ indices start at 1)");
    if (neg) {
      if (val > count)
        return error(std::string(what) + " index -" + std::to_string(val) + " refers before the first " +
                     what + " (" + std::to_string(count) + " defined so far)");
      out = static_cast<int>(count - val);
    } else {
      if (val > max_pos) {
        max_pos = val;
        max_line = line_;
      }
      out = static_cast<int>(val - 1);
    }
    return Status();
  }

  template <class Counts>
  Status face(const char* q, const char* le, Counts& info) {
    corners_v_.clear();
    corners_t_.clear();
    corners_n_.clear();
    bool has_t = true, has_n = true;
    for (;;) {
      q = skip_space(q, le);
      if (at_end(q, le)) break;
      int iv = 0, it = -1, in = -1;
      Status s = index(q, le, n_v(), "vertex", max_v_, max_v_line_, iv);
      if (!s.ok()) return s;
      if (q < le && *q == '/') {
        ++q;
        if (q < le && *q != '/' && !obj_space(*q)) {
          s = index(q, le, n_tc_, "texture coordinate", max_t_, max_t_line_, it);
          if (!s.ok()) return s;
        }
        if (q < le && *q == '/') {
          ++q;
          s = index(q, le, n_n_, "normal", max_n_, max_n_line_, in);
          if (!s.ok()) return s;
        }
      }
      if (q < le && !obj_space(*q) && *q != '#')
        return error("bad face corner near '" + show(q, le) + "'");
      corners_v_.push_back(iv);
      corners_t_.push_back(it);
      corners_n_.push_back(in);
      has_t = has_t && it >= 0;
      has_n = has_n && in >= 0;
    }
    const size_t k = corners_v_.size();
    if (k < 3) return error("face has " + std::to_string(k) + " corner(s), needs at least 3");
    if (k > 3) ++info.polygons_split;
    all_vt = all_vt && has_t;
    all_vn = all_vn && has_n;
    for (size_t c = 1; c + 1 < k; ++c) {
      const size_t tri[3] = {0, c, c + 1};
      for (size_t j : tri) {
        f.push_back(corners_v_[j]);
        if (keep_) {
          ftc.push_back(corners_t_[j]);
          fn.push_back(corners_n_[j]);
        }
      }
      ++info.triangles;
    }
    return Status();
  }

  Status check_positive_indices() {
    auto check = [](long long max, long long count, long long at, const char* what) -> Status {
      if (max <= count) return Status();
      return Status::invalid_input("line " + std::to_string(at) + ": " + what + " index " + std::to_string(max) +
                                   " is out of range (the file defines " + std::to_string(count) + ")");
    };
    Status s = check(max_v_, n_v(), max_v_line_, "vertex");
    if (s.ok()) s = check(max_t_, n_tc_, max_t_line_, "texture coordinate");
    if (s.ok()) s = check(max_n_, n_n_, max_n_line_, "normal");
    return s;
  }

  long long n_v() const { return static_cast<long long>(v.size() / 3); }

  const char* p_;
  const char* end_;
  bool keep_;
  long long line_ = 0;
  long long n_tc_ = 0, n_n_ = 0;
  long long max_v_ = 0, max_t_ = 0, max_n_ = 0;
  long long max_v_line_ = 0, max_t_line_ = 0, max_n_line_ = 0;
  std::vector<int> corners_v_, corners_t_, corners_n_;
};

/// Packed row-major values -> #rows by cols column-major matrix.
template <class Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> unpack_rows(const std::vector<Scalar>& a, int cols) {
  using RowMajor = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Index rows = static_cast<Eigen::Index>(a.size()) / cols;
  if (rows == 0) return Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>(0, cols);
  return Eigen::Map<const RowMajor>(a.data(), rows, cols);
}

}  // namespace deform::detail
