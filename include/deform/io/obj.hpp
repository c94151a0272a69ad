// deform: Wavefront OBJ input and output (no third-party parser).
//
// Reading: the whole file is read into one buffer and parsed in place with
// std::from_chars (no iostream per token). Accepted:
//  - `v x y z [w]` (w and trailing per-vertex colours, up to 7 numbers, are
//    ignored); every number must be finite;
//  - `f` with corners `v`, `v/vt`, `v//vn` or `v/vt/vn`, negative (relative)
//    indices, polygons of any size >= 3 (fan-triangulated from the first
//    corner: c0 c_k c_{k+1});
//  - `vt`, `vn` (kept by the ObjMesh overload), `vp`, `o`, `g`, `s`,
//    `usemtl`, `mtllib`, `l`, `p` and any other alphanumeric keyword
//    (skipped, counted in ObjReadInfo::skipped_statements);
//  - `#` comments (also after a statement), blank lines, LF, CRLF or CR line ends,
//    a UTF-8 BOM, spaces and tabs.
// Index rule: a negative index is resolved against the elements defined so far
// (-1 is the last one read before that line); a positive index may refer
// to an element defined later in the file and is checked against the final
// count once the whole file is read. Line continuations (`\` at the end of a
// line) are not supported.
//
// Errors: InvalidInput (or IoError for files) with a message "line N: what";
// the outputs are then left empty (not unchanged), so a failed read never
// looks like a partial mesh. No function here throws.
#pragma once

#include <Eigen/Core>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <ostream>
#include <string>
#include <system_error>
#include <vector>

#include "deform/detail/guard.hpp"
#include "deform/status.hpp"

namespace deform {

/// A mesh as read from an OBJ file, with the optional attributes.
struct ObjMesh {
  Eigen::MatrixXd V;    ///< #V by 3 positions
  Eigen::MatrixXi F;    ///< #F by 3 triangles (0-based, after fan triangulation)
  Eigen::MatrixXd TC;   ///< #TC by 2 texture coordinates (u, v) from `vt`
  Eigen::MatrixXi FTC;  ///< #F by 3 indices into TC, or 0 by 3 unless every corner has a vt
  Eigen::MatrixXd N;    ///< #N by 3 normals from `vn`
  Eigen::MatrixXi FN;   ///< #F by 3 indices into N, or 0 by 3 unless every corner has a vn
};

/// What a read found (filled also on failure, up to the failing line).
struct ObjReadInfo {
  long long lines = 0;               ///< lines read
  long long vertices = 0;            ///< `v` statements
  long long texcoords = 0;           ///< `vt` statements
  long long normals = 0;             ///< `vn` statements
  long long polygons = 0;            ///< `f` statements
  long long polygons_split = 0;      ///< `f` statements with more than 3 corners
  long long triangles = 0;           ///< rows of F
  long long skipped_statements = 0;  ///< accepted but ignored (o, g, s, l, usemtl, ...)
};

namespace detail {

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

  Status run(ObjReadInfo& info) {
    if (end_ - p_ >= 3 && std::memcmp(p_, "\xEF\xBB\xBF", 3) == 0) p_ += 3;
    // A NUL byte never occurs in a text file: report binary data up front
    // (memchr is far faster than the parse, so this costs nothing).
    if (const void* nul = std::memchr(p_, 0, static_cast<size_t>(end_ - p_))) {
      line_ = 1;
      for (const char* c = p_; c < static_cast<const char*>(nul); ++c) line_ += *c == '\n';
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

  Status statement(const char* q, const char* le, ObjReadInfo& info) {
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

  Status face(const char* q, const char* le, ObjReadInfo& info) {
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

inline Status parse_obj_buffer(const std::string& buf, ObjMesh& mesh, bool keep_attributes,
                               ObjReadInfo* info_out) {
  ObjReadInfo info;
  ObjParser parser(buf.data(), buf.data() + buf.size(), keep_attributes);
  const Status s = parser.run(info);
  if (info_out) *info_out = info;
  if (!s.ok()) return s;
  ObjMesh m;
  m.V = unpack_rows(parser.v, 3);
  m.F = unpack_rows(parser.f, 3);
  m.TC = unpack_rows(parser.tc, 2);
  m.N = unpack_rows(parser.n, 3);
  m.FTC = keep_attributes && parser.all_vt ? unpack_rows(parser.ftc, 3) : Eigen::MatrixXi(0, 3);
  m.FN = keep_attributes && parser.all_vn ? unpack_rows(parser.fn, 3) : Eigen::MatrixXi(0, 3);
  mesh = std::move(m);
  return Status();
}

inline Status read_stream_fully(std::istream& in, std::string& buf) {
  buf.clear();
  if (!in || !in.rdbuf()) return Status::io_error("the input stream is not readable");
  // A file stream that failed to open reads like an empty file: tell them apart.
  if (const auto* f = dynamic_cast<const std::ifstream*>(&in); f && !f->is_open())
    return Status::io_error("the input file stream is not open");
  if (const auto* f = dynamic_cast<const std::fstream*>(&in); f && !f->is_open())
    return Status::io_error("the input file stream is not open");
  // Straight from the stream buffer: the stream's state and exception mask
  // (a caller may have enabled exceptions) are not involved, and the
  // stream's state is left as it was.
  std::streambuf* sb = in.rdbuf();
  char chunk[1 << 16];
  for (;;) {
    const std::streamsize got = sb->sgetn(chunk, sizeof chunk);
    if (got <= 0) break;
    buf.append(chunk, static_cast<size_t>(got));
  }
  return Status();
}

inline Status read_file_fully(const std::string& path, std::string& buf) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return Status::io_error("'" + path + "' is a directory");
  std::FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) return Status::io_error("cannot open '" + path + "': " + std::strerror(errno));
  const auto size = std::filesystem::file_size(path, ec);
  buf.clear();
  size_t have = 0;
  buf.resize(ec ? size_t(1) << 16 : static_cast<size_t>(size) + 1);
  for (;;) {
    const size_t got = std::fread(&buf[have], 1, buf.size() - have, fp);
    have += got;
    if (have < buf.size()) break;  // EOF or error
    buf.resize(2 * buf.size());
  }
  const bool failed = std::ferror(fp) != 0;
  std::fclose(fp);
  buf.resize(have);
  if (failed) return Status::io_error("cannot read '" + path + "'");
  return Status();
}

/// Shared body of the read_obj overloads: load(buf) fills the buffer, the
/// parse errors get "path: " in front when a path is given.
template <class Load>
Status read_obj_with(Load&& load, const std::string* path, bool keep_attributes, ObjMesh& mesh,
                     ObjReadInfo* info) {
  return guarded([&]() -> Status {
    std::string buf;
    Status s = load(buf);
    if (!s.ok()) return s;
    s = parse_obj_buffer(buf, mesh, keep_attributes, info);
    if (s.ok() || !path) return s;
    return Status(s.code(), *path + ": " + s.message());
  });
}

/// V/F-only read: outputs are swapped in on success and empty otherwise.
template <class Load>
Status read_obj_vf(Load&& load, const std::string* path, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  V.resize(0, 3);
  F.resize(0, 3);
  ObjMesh m;
  const Status s = read_obj_with(load, path, false, m, nullptr);
  if (s.ok()) {
    V.swap(m.V);
    F.swap(m.F);
  }
  return s;
}

/// Buffered writer to a FILE* or an std::ostream; remembers the first failure.
class ObjWriter {
 public:
  explicit ObjWriter(std::FILE* fp) : fp_(fp) {}
  explicit ObjWriter(std::ostream& os) : os_(&os) {}
  void put(const char* s, size_t n) {
    buf_.append(s, n);
    if (buf_.size() > (1u << 20)) flush();
  }
  void put_double(double x) {
    char tmp[32];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, x);  // shortest exact round trip
    put(tmp, static_cast<size_t>(r.ptr - tmp));
  }
  void put_int(long long x) {
    char tmp[24];
    const auto r = std::to_chars(tmp, tmp + sizeof tmp, x);
    put(tmp, static_cast<size_t>(r.ptr - tmp));
  }
  bool flush() {
    if (fp_) {
      ok_ = ok_ && std::fwrite(buf_.data(), 1, buf_.size(), fp_) == buf_.size();
    } else if (os_) {
      os_->write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
      ok_ = ok_ && static_cast<bool>(*os_);
    }
    buf_.clear();
    return ok_;
  }

 private:
  std::FILE* fp_ = nullptr;
  std::ostream* os_ = nullptr;
  std::string buf_;
  bool ok_ = true;
};

template <class DV, class DF>
Status check_obj_output(const Eigen::MatrixBase<DV>& V, const Eigen::MatrixBase<DF>& F) {
  if (V.cols() != 3 && V.rows() > 0)
    return Status::invalid_input("V must be #V by 3, got " + std::to_string(V.cols()) + " columns");
  if (F.cols() < 3 && F.rows() > 0)
    return Status::invalid_input("F must have at least 3 columns, got " + std::to_string(F.cols()));
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (Eigen::Index j = 0; j < V.cols(); ++j)
      if (!std::isfinite(static_cast<double>(V(i, j))))
        return Status::invalid_input("vertex " + std::to_string(i) + " is not finite");
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    for (Eigen::Index j = 0; j < F.cols(); ++j)
      if (F(i, j) < 0 || static_cast<long long>(F(i, j)) >= static_cast<long long>(V.rows()))
        return Status::invalid_input("face " + std::to_string(i) + " has index " +
                                     std::to_string(static_cast<long long>(F(i, j))) + " out of range [0, " +
                                     std::to_string(V.rows()) + ")");
  return Status();
}

template <class DV, class DF>
void write_obj_body(ObjWriter& w, const Eigen::MatrixBase<DV>& V, const Eigen::MatrixBase<DF>& F) {
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    w.put("v", 1);
    for (Eigen::Index j = 0; j < 3; ++j) {
      w.put(" ", 1);
      w.put_double(static_cast<double>(V(i, j)));
    }
    w.put("\n", 1);
  }
  for (Eigen::Index i = 0; i < F.rows(); ++i) {
    w.put("f", 1);
    for (Eigen::Index j = 0; j < F.cols(); ++j) {
      w.put(" ", 1);
      w.put_int(static_cast<long long>(F(i, j)) + 1);
    }
    w.put("\n", 1);
  }
}

}  // namespace detail

/// Reads an OBJ from a stream. V: #V by 3, F: #F by 3 (0-based triangles).
/// On failure V and F are empty and the message names the line.
inline Status read_obj(std::istream& in, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  return detail::read_obj_vf([&](std::string& buf) { return detail::read_stream_fully(in, buf); }, nullptr, V, F);
}

/// Reads an OBJ file; see read_obj(std::istream&, ...). A missing or
/// unreadable file gives IoError; a malformed one InvalidInput "path: line N: ...".
inline Status read_obj(const std::string& path, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  return detail::read_obj_vf([&](std::string& buf) { return detail::read_file_fully(path, buf); }, &path, V, F);
}

/// Reads an OBJ with its texture coordinates and normals, and optionally
/// reports counts (polygons split, statements skipped). On failure `mesh` is
/// reset to empty and `info` holds the counts up to the failing line.
inline Status read_obj(std::istream& in, ObjMesh& mesh, ObjReadInfo* info = nullptr) {
  mesh = ObjMesh();
  return detail::read_obj_with([&](std::string& buf) { return detail::read_stream_fully(in, buf); }, nullptr,
                               true, mesh, info);
}

/// File version of read_obj(std::istream&, ObjMesh&, ObjReadInfo*).
inline Status read_obj(const std::string& path, ObjMesh& mesh, ObjReadInfo* info = nullptr) {
  mesh = ObjMesh();
  return detail::read_obj_with([&](std::string& buf) { return detail::read_file_fully(path, buf); }, &path,
                               true, mesh, info);
}

/// Writes vertices and faces. V: #V by 3 (finite), F: #F by k, k >= 3
/// (0-based; polygons are written as they are). Doubles are written in the
/// shortest form that reads back bit-exactly (at most max_digits10 = 17
/// significant digits), so write -> read round-trips exactly.
/// InvalidInput for bad V/F (nothing is written), IoError if writing fails.
template <class DV, class DF>
Status write_obj(std::ostream& out, const Eigen::MatrixBase<DV>& V, const Eigen::MatrixBase<DF>& F) {
  return detail::guarded([&]() -> Status {
    Status s = detail::check_obj_output(V, F);
    if (!s.ok()) return s;
    detail::ObjWriter w(out);
    detail::write_obj_body(w, V, F);
    if (!w.flush()) return Status::io_error("writing to the output stream failed");
    return s;
  });
}

/// File version of write_obj(std::ostream&, V, F); IoError names the path.
template <class DV, class DF>
Status write_obj(const std::string& path, const Eigen::MatrixBase<DV>& V, const Eigen::MatrixBase<DF>& F) {
  return detail::guarded([&]() -> Status {
    Status s = detail::check_obj_output(V, F);
    if (!s.ok()) return s;
    std::FILE* fp = std::fopen(path.c_str(), "wb");
    if (!fp) return Status::io_error("cannot create '" + path + "': " + std::strerror(errno));
    detail::ObjWriter w(fp);
    detail::write_obj_body(w, V, F);
    const bool written = w.flush();
    const bool closed = std::fclose(fp) == 0;
    if (!written || !closed) return Status::io_error("writing '" + path + "' failed");
    return s;
  });
}

}  // namespace deform
