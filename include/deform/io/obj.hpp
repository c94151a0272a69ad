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

#include "deform/detail/common/guard.hpp"
#include "deform/detail/io/obj_parser.hpp"
#include "deform/detail/io/obj_writer.hpp"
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
