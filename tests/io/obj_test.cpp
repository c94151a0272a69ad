#include <catch2/catch.hpp>

#include <deform/io/obj.hpp>
#include <deform/mesh/generators.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>

#include <unistd.h>

namespace {

deform::Status read_string(const std::string& text, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  std::istringstream in(text);
  return deform::read_obj(in, V, F);
}

// A bad input: fails with InvalidInput, clears the outputs, names the line.
void expect_error(const std::string& text, int line, const std::string& words) {
  INFO("input: " << text);
  Eigen::MatrixXd V = Eigen::MatrixXd::Ones(2, 3);
  Eigen::MatrixXi F = Eigen::MatrixXi::Ones(1, 3);
  const deform::Status s = read_string(text, V, F);
  INFO("message: " << s.message());
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("line " + std::to_string(line) + ":") != std::string::npos);
  CHECK(s.message().find(words) != std::string::npos);
  CHECK(V.size() == 0);
  CHECK(F.size() == 0);
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("deform_obj_test_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

}  // namespace

TEST_CASE("obj: a triangle from a stream and from a file") {
  const std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  REQUIRE(read_string(text, V, F).ok());
  REQUIRE(V.rows() == 3);
  REQUIRE(V.cols() == 3);
  REQUIRE(F.rows() == 1);
  CHECK(F.row(0) == Eigen::RowVector3i(0, 1, 2));
  CHECK(V(1, 0) == 1.0);

  const std::string path = temp_path("tri.obj");
  { std::ofstream(path) << text; }
  Eigen::MatrixXd V2;
  Eigen::MatrixXi F2;
  REQUIRE(deform::read_obj(path, V2, F2).ok());
  CHECK(V2 == V);
  CHECK(F2 == F);
  std::filesystem::remove(path);
}

TEST_CASE("obj: four face forms, attributes kept by ObjMesh") {
  const std::string text =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "vn 0 0 1\nvn 0 0 -1\n"
      "f 1/1/1 2/2/1 3/3/1\n"
      "f 1/1 3/3 4/4\n";
  deform::ObjMesh m;
  deform::ObjReadInfo info;
  std::istringstream in(text);
  REQUIRE(deform::read_obj(in, m, &info).ok());
  CHECK(m.V.rows() == 4);
  CHECK(m.F.rows() == 2);
  REQUIRE(m.TC.rows() == 4);
  CHECK(m.TC.cols() == 2);
  CHECK(m.TC(2, 0) == 1.0);
  REQUIRE(m.FTC.rows() == 2);
  CHECK(m.FTC.row(1) == Eigen::RowVector3i(0, 2, 3));
  CHECK(m.N.rows() == 2);
  CHECK(m.FN.rows() == 0);  // the second face has no normals
  CHECK(info.texcoords == 4);
  CHECK(info.normals == 2);

  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  REQUIRE(read_string("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\n"
                      "f 1 2 3\nf 1//1 2//1 3//1\n",
                      V, F)
              .ok());
  CHECK(F.rows() == 2);
  CHECK(F.row(1) == Eigen::RowVector3i(0, 1, 2));
}

TEST_CASE("obj: negative indices are relative to the vertices read so far") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  REQUIRE(read_string("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\n", V, F).ok());
  REQUIRE(F.rows() == 2);
  CHECK(F.row(0) == Eigen::RowVector3i(0, 1, 2));
  CHECK(F.row(1) == Eigen::RowVector3i(1, 3, 2));
}

TEST_CASE("obj: polygons are fan-triangulated and counted") {
  deform::ObjMesh m;
  deform::ObjReadInfo info;
  std::istringstream in("v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\nf 1 2 3\nf 1 3 4 5\n");
  REQUIRE(deform::read_obj(in, m, &info).ok());
  REQUIRE(m.F.rows() == 3 + 1 + 2);
  CHECK(m.F.row(0) == Eigen::RowVector3i(0, 1, 2));
  CHECK(m.F.row(1) == Eigen::RowVector3i(0, 2, 3));
  CHECK(m.F.row(2) == Eigen::RowVector3i(0, 3, 4));
  CHECK(info.polygons == 3);
  CHECK(info.polygons_split == 2);
  CHECK(info.triangles == 6);
}

TEST_CASE("obj: comments, blank lines, CRLF, BOM, tabs, skipped statements, w") {
  const std::string text =
      "\xEF\xBB\xBF# a comment\r\n"
      "\r\n"
      "mtllib a.mtl\r\n"
      "o thing\r\n"
      "\tv\t0 0 0 1\r\n"
      "v +1 0 0   # trailing comment\r\n"
      "v 0 1e0 0 0.5 0.5 0.5\r\n"  // w / colours ignored
      "vp 0.5\r\n"
      "g group\r\ns off\r\nusemtl red\r\n"
      "l 1 2\r\n"
      "   \t  \r\n"
      "f 1 2 3 # another\r\n"
      "cstype bspline\r\n"
      "f 1 2 3";  // no final newline
  deform::ObjMesh m;
  deform::ObjReadInfo info;
  std::istringstream in(text);
  const deform::Status s = deform::read_obj(in, m, &info);
  INFO(s.message());
  REQUIRE(s.ok());
  CHECK(m.V.rows() == 3);
  CHECK(m.V(1, 0) == 1.0);
  CHECK(m.V(2, 1) == 1.0);
  CHECK(m.F.rows() == 2);
  CHECK(info.skipped_statements == 8);
  CHECK(info.lines == 16);
}

TEST_CASE("obj: positive indices may refer to vertices defined later") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  REQUIRE(read_string("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", V, F).ok());
  CHECK(F.rows() == 1);
}

TEST_CASE("obj: an empty file is valid") {
  Eigen::MatrixXd V = Eigen::MatrixXd::Ones(2, 3);
  Eigen::MatrixXi F = Eigen::MatrixXi::Ones(1, 3);
  REQUIRE(read_string("", V, F).ok());
  CHECK(V.rows() == 0);
  CHECK(F.rows() == 0);
  REQUIRE(read_string("# only a comment\n\n", V, F).ok());
  CHECK(V.rows() == 0);
}

TEST_CASE("obj: tiny coordinates underflow to (sub)normals instead of failing") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  REQUIRE(read_string("v 1e-400 4.9e-324 -1e-310\n", V, F).ok());
  CHECK(V(0, 0) == 0.0);
  CHECK(V(0, 1) == std::numeric_limits<double>::denorm_min());
  CHECK(V(0, 2) < 0);
}

TEST_CASE("obj: bad input names the line and clears the outputs") {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  expect_error(tri + "f 1 2 0\n", 4, "index 0");
  expect_error(tri + "f 1 2 4\n", 4, "out of range");
  expect_error(tri + "f 1 2 3\nf 1 2 9\nf 1 2 5\n", 5, "index 9");
  expect_error(tri + "f -4 -2 -1\n", 4, "before the first");
  expect_error(tri + "f 1 2\n", 4, "2 corner(s)");
  expect_error(tri + "f\n", 4, "0 corner(s)");
  expect_error(tri + "f 1 2 x\n", 4, "bad face corner");
  expect_error(tri + "f 1 2 3x\n", 4, "bad face corner");
  expect_error(tri + "f 1/1/1/1 2 3\n", 4, "bad face corner");
  expect_error(tri + "f 1/1 2/1 3/1\n", 4, "texture coordinate index 1 is out of range");
  expect_error(tri + "f 1 2 99999999999\n", 4, "too large");
  expect_error("v 0 0 zero\n", 1, "not a number");
  expect_error("v 0 0 1.5.2\n", 1, "not a number");
  expect_error("v 0 0 0\nv nan 0 0\n", 2, "not finite");
  expect_error("v 0 0 0\nv 0 inf 0\n", 2, "not finite");
  expect_error("v 0 0 -infinity\n", 1, "not finite");
  expect_error("v 1e999 0 0\n", 1, "out of range");
  expect_error("v 1 2\n", 1, "needs 3 numbers, got 2");  // truncated
  expect_error("v 0 0 0\nv 1", 2, "needs 3 numbers, got 1");
  expect_error("v 1 2 3 4 5 6 7 8\n", 1, "more than 7");
  expect_error("v 0 0 0\n%%% what\n", 2, "unrecognised statement");
  expect_error("v 0 0 0\nv= 1 2 3\n", 2, "unrecognised statement");
  expect_error(std::string("v 0 0 0\nv 1 0 0\n") + "\x7f" "ELF\x02\x01", 3, "binary");
  expect_error(std::string("v 0 0 0\n\nv 1\0 0 0\n", 18), 3, "binary data (NUL byte)");
  expect_error("v 0 0 0\n\xff\xfe\x01\x02\n", 2, "binary");
}

TEST_CASE("obj: the ObjMesh overload clears the mesh and reports progress on failure") {
  deform::ObjMesh m;
  m.V = Eigen::MatrixXd::Ones(3, 3);
  deform::ObjReadInfo info;
  std::istringstream in("v 0 0 0\nv 1 0 0\nf 1 2 nope\n");
  const deform::Status s = deform::read_obj(in, m, &info);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(m.V.size() == 0);
  CHECK(info.vertices == 2);
  // This overload parses vt/vn, so it also checks them (the V/F one skips them).
  std::istringstream in2("v 0 0 0\nvn 1 2\n");
  const deform::Status s2 = deform::read_obj(in2, m, &info);
  CHECK(s2.code() == deform::StatusCode::InvalidInput);
  CHECK(s2.message().find("line 2: normal needs 3 numbers") != std::string::npos);
}

TEST_CASE("obj: missing, unreadable and directory paths are IoErrors") {
  Eigen::MatrixXd V = Eigen::MatrixXd::Ones(2, 3);
  Eigen::MatrixXi F = Eigen::MatrixXi::Ones(1, 3);
  deform::Status s = deform::read_obj("/nonexistent/deform/no.obj", V, F);
  CHECK(s.code() == deform::StatusCode::IoError);
  CHECK(s.message().find("/nonexistent/deform/no.obj") != std::string::npos);
  CHECK(V.size() == 0);
  CHECK(F.size() == 0);
  s = deform::read_obj(std::filesystem::temp_directory_path().string(), V, F);
  CHECK(s.code() == deform::StatusCode::IoError);
  CHECK(s.message().find("directory") != std::string::npos);
  std::ifstream closed;  // never opened: not readable
  s = deform::read_obj(closed, V, F);
  CHECK(s.code() == deform::StatusCode::IoError);
  // A malformed file names the path and the line.
  const std::string path = temp_path("bad.obj");
  { std::ofstream(path) << "v 0 0 0\nf 1 1\n"; }
  s = deform::read_obj(path, V, F);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find(path + ": line 2:") != std::string::npos);
  std::filesystem::remove(path);
}

TEST_CASE("obj: write then read round-trips bit-exactly") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::GeneratorOptions opt;
  opt.jitter = 0.2;
  opt.flip_fraction = 0.5;
  deform::mesh::make_torus(13, 7, 1.0 / 3.0, 0.1, V, F, opt);
  // Awkward values: extremes, subnormals, negative zero.
  V(0, 0) = std::numeric_limits<double>::max();
  V(0, 1) = std::numeric_limits<double>::denorm_min();
  V(0, 2) = -0.0;
  V(1, 0) = std::numeric_limits<double>::min();
  V(1, 1) = -std::numeric_limits<double>::lowest();
  V(1, 2) = 3.141592653589793;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  for (Eigen::Index i = 2; i < 12; ++i) V(i, 0) = u(rng) * std::pow(10.0, static_cast<double>(i) - 7);

  const std::string path = temp_path("rt.obj");
  REQUIRE(deform::write_obj(path, V, F).ok());
  Eigen::MatrixXd V2;
  Eigen::MatrixXi F2;
  REQUIRE(deform::read_obj(path, V2, F2).ok());
  REQUIRE(V2.rows() == V.rows());
  CHECK(std::memcmp(V.data(), V2.data(), sizeof(double) * static_cast<size_t>(V.size())) == 0);
  CHECK(F2 == F);
  std::filesystem::remove(path);

  std::ostringstream out;
  REQUIRE(deform::write_obj(out, V, F).ok());
  std::istringstream in(out.str());
  REQUIRE(deform::read_obj(in, V2, F2).ok());
  CHECK(std::memcmp(V.data(), V2.data(), sizeof(double) * static_cast<size_t>(V.size())) == 0);

  // Works on expressions/maps and writes polygons as they are.
  Eigen::MatrixXi Q(1, 4);
  Q << 0, 1, 2, 3;
  std::ostringstream out2;
  REQUIRE(deform::write_obj(out2, V.topRows(4), Q).ok());
  CHECK(out2.str().find("f 1 2 3 4\n") != std::string::npos);
}

TEST_CASE("obj: write failures") {
  Eigen::MatrixXd V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 2;
  CHECK(deform::write_obj("/nonexistent/deform/out.obj", V, F).code() == deform::StatusCode::IoError);
  if (std::filesystem::exists("/dev/full"))
    CHECK(deform::write_obj("/dev/full", V, F).code() == deform::StatusCode::IoError);
  std::ostringstream bad;
  bad.setstate(std::ios::badbit);
  CHECK(deform::write_obj(bad, V, F).code() == deform::StatusCode::IoError);

  std::ostringstream out;
  Eigen::MatrixXi Fbad = F;
  Fbad(0, 2) = 3;
  deform::Status s = deform::write_obj(out, V, Fbad);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("face 0") != std::string::npos);
  Eigen::MatrixXd Vbad = V;
  Vbad(2, 1) = std::nan("");
  s = deform::write_obj(out, Vbad, F);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("vertex 2") != std::string::npos);
  CHECK(out.str().empty());  // nothing written for bad input
}

TEST_CASE("obj: random corruption never crashes and keeps the invariants") {
  std::ostringstream out;
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(3, 3, 1.0, 1.0, V, F);
  REQUIRE(deform::write_obj(out, V, F).ok());
  const std::string good = out.str() + "vt 0 0\nf 1/1 2/1 3/1 4/1\nf -1 -2 -3\n";
  const char alphabet[] = "0123456789 /-+.#\nfvtne\r\t\x00\xff";
  std::mt19937 rng(11);
  for (int trial = 0; trial < 1500; ++trial) {
    std::string s = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t pos = rng() % s.size();
      switch (rng() % 3) {
        case 0: s[pos] = alphabet[rng() % (sizeof alphabet - 1)]; break;
        case 1: s.erase(pos, 1 + rng() % 8); break;
        default: s.insert(pos, 1, alphabet[rng() % (sizeof alphabet - 1)]);
      }
      if (s.empty()) s = "v";
    }
    Eigen::MatrixXd V2 = Eigen::MatrixXd::Ones(1, 3);
    Eigen::MatrixXi F2 = Eigen::MatrixXi::Ones(1, 3);
    const deform::Status st = read_string(s, V2, F2);
    if (st.ok()) {
      REQUIRE(V2.allFinite());
      if (F2.size() > 0) REQUIRE((F2.minCoeff() >= 0 && F2.maxCoeff() < V2.rows()));
    } else {
      REQUIRE(V2.size() == 0);
      REQUIRE(F2.size() == 0);
      REQUIRE(st.message().find("line ") == 0);
    }
  }
}

TEST_CASE("obj: the shared real meshes") {
  const std::string dir = std::string(DEFORM_SHARED_DIR) + "/meshes/";
  if (!std::filesystem::exists(dir + "spot.obj") || !std::filesystem::exists(dir + "teapot.obj")) {
    WARN("skipped: " << dir << " has no spot.obj / teapot.obj");
    return;
  }
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::Status s = deform::read_obj(dir + "spot.obj", V, F);
  INFO(s.message());
  REQUIRE(s.ok());
  CHECK(V.rows() == 2930);
  CHECK(F.rows() == 5856);
  deform::ObjMesh m;
  deform::ObjReadInfo info;
  REQUIRE(deform::read_obj(dir + "spot.obj", m, &info).ok());
  CHECK(m.F == F);
  CHECK(m.FTC.rows() == F.rows());  // spot has v/vt faces
  CHECK(info.texcoords > 0);
  s = deform::read_obj(dir + "teapot.obj", V, F);
  INFO(s.message());
  REQUIRE(s.ok());
  CHECK(V.rows() == 3644);
  CHECK(F.rows() == 6320);
}

TEST_CASE("obj: lone CR line ends (classic Mac OS) and mixed ends") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  for (const char* text : {"# exported\rv 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r", "o thing\rv 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3",
                           "v 0 0 0\r\nv 1 0 0\rv 0 1 0\n\r\nf 1 2 3\r\r\n"}) {
    INFO("input: " << text);
    REQUIRE(read_string(text, V, F).ok());
    CHECK(V.rows() == 3);
    CHECK(F.rows() == 1);
  }
  expect_error("v 0 0 0\rv 1 0 0\rf 1 2 x\r", 3, "face corner");
  // the up-front scan for binary data counts lines as the parse does
  expect_error(std::string("v 0 0 0\rv 1 0 0\rv 0 1 0\r\0f 1 2 3\r", 33), 4, "binary data (NUL byte)");
  expect_error(std::string("v 0 0 0\r\nv 1 0 0\r\n\0", 19), 3, "binary data (NUL byte)");
}

TEST_CASE("obj: lines read are reported up to the failing line") {
  deform::ObjMesh m;
  deform::ObjReadInfo info;
  std::istringstream in("v 0 0 0\nv 1 0 0\n# c\nf 1 2 nope\nv 0 1 0\n");
  CHECK(deform::read_obj(in, m, &info).code() == deform::StatusCode::InvalidInput);
  CHECK(info.lines == 4);
  CHECK(info.vertices == 2);
}

TEST_CASE("obj: a stream with exceptions enabled reads like any other and throws nothing") {
  std::istringstream in("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  in.exceptions(std::ios::failbit | std::ios::badbit | std::ios::eofbit);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  const deform::Status s = deform::read_obj(in, V, F);
  INFO(s.message());
  CHECK(s.ok());
  CHECK(F.rows() == 1);
}
