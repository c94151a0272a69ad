#include <catch2/catch.hpp>

#include <deform/mesh/generators.hpp>

#include <Eigen/Dense>

#include <cstdint>
#include <map>
#include <utility>

using deform::mesh::GeneratorOptions;

namespace {

using Edge = std::pair<int, int>;

// Directed half-edge counts: a closed, consistently oriented manifold mesh has
// every directed edge exactly once and its reverse exactly once.
std::map<Edge, int> directed_edges(const Eigen::MatrixXi& F) {
  std::map<Edge, int> e;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) ++e[{F(f, k), F(f, (k + 1) % 3)}];
  return e;
}

bool closed_and_oriented(const Eigen::MatrixXi& F) {
  const auto e = directed_edges(F);
  for (const auto& [d, n] : e) {
    if (n != 1) return false;
    const auto r = e.find({d.second, d.first});
    if (r == e.end() || r->second != 1) return false;
  }
  return true;
}

long euler_characteristic(Eigen::Index nv, const Eigen::MatrixXi& F) {
  const auto e = directed_edges(F);
  std::map<Edge, int> undirected;
  for (const auto& [d, n] : e) ++undirected[{std::min(d.first, d.second), std::max(d.first, d.second)}];
  return static_cast<long>(nv) - static_cast<long>(undirected.size()) + static_cast<long>(F.rows());
}

// Divergence theorem: (1/6) sum over faces of a . (b x c) = enclosed volume.
double signed_volume(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  double vol = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    vol += a.dot(b.cross(c)) / 6.0;
  }
  return vol;
}

double min_double_area_z(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  double m = 1e300;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    m = std::min(m, (b - a).cross(c - a).z());
  }
  return m;
}

// Cotangent weight per undirected edge: sum of cot of the opposite angles.
std::map<Edge, double> cot_weights(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  std::map<Edge, double> w;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int i = F(f, k), j = F(f, (k + 1) % 3), o = F(f, (k + 2) % 3);
      const Eigen::Vector3d u = V.row(i) - V.row(o), v = V.row(j) - V.row(o);
      w[{std::min(i, j), std::max(i, j)}] += u.dot(v) / u.cross(v).norm();
    }
  return w;
}

int count_negative(const std::map<Edge, double>& w) {
  int n = 0;
  for (const auto& kv : w) n += kv.second < -1e-9;
  return n;
}

double min_tet_volume(const Eigen::MatrixXd& V, const Eigen::MatrixXi& T) {
  double m = 1e300;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    Eigen::Matrix3d M;
    for (int k = 0; k < 3; ++k) M.col(k) = (V.row(T(t, k + 1)) - V.row(T(t, 0))).transpose();
    m = std::min(m, M.determinant() / 6.0);
  }
  return m;
}

}  // namespace

TEST_CASE("grid: sizes, extents, orientation") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(4, 3, 2.0, 1.5, V, F);
  REQUIRE(V.rows() == 5 * 4);
  REQUIRE(F.rows() == 2 * 4 * 3);
  CHECK(V.col(0).minCoeff() == 0.0);
  CHECK(V.col(0).maxCoeff() == Approx(2.0));
  CHECK(V.col(1).maxCoeff() == Approx(1.5));
  CHECK(V.col(2).cwiseAbs().maxCoeff() == 0.0);
  CHECK(V.row(1 + 5 * 2).isApprox(Eigen::RowVector3d(0.5, 1.0, 0.0)));
  CHECK(min_double_area_z(V, F) > 0);  // all normals +z
  CHECK(euler_characteristic(V.rows(), F) == 1);  // a disk
  CHECK(F.minCoeff() == 0);
  CHECK(F.maxCoeff() == V.rows() - 1);
  // The regular grid has no negative cotangent weight.
  CHECK(count_negative(cot_weights(V, F)) == 0);
}

TEST_CASE("grid: clamped resolution") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  deform::mesh::make_grid(0, -3, 1.0, 1.0, V, F);
  CHECK(V.rows() == 4);
  CHECK(F.rows() == 2);
}

TEST_CASE("jittered, flipped grid has negative cotangent weights but no inverted triangle") {
  GeneratorOptions opt;
  opt.jitter = 0.2;
  opt.flip_fraction = 0.5;
  opt.seed = 7;
  Eigen::MatrixXd V, V0;
  Eigen::MatrixXi F, F0;
  deform::mesh::make_grid(20, 20, 1.0, 1.0, V, F, opt);
  deform::mesh::make_grid(20, 20, 1.0, 1.0, V0, F0);
  CHECK(min_double_area_z(V, F) > 0);
  const int neg = count_negative(cot_weights(V, F));
  CHECK(neg > 20);
  CHECK(F != F0);  // some diagonals flipped
  // Boundary vertices stay put, so the extents are exact.
  CHECK(V.col(0).minCoeff() == 0.0);
  CHECK(V.col(0).maxCoeff() == Approx(1.0));
  CHECK((V.row(0) - V0.row(0)).norm() == 0.0);
  CHECK((V - V0).norm() > 0.01);
  // Fixed seed: reproducible; another seed: different.
  Eigen::MatrixXd V2;
  Eigen::MatrixXi F2;
  deform::mesh::make_grid(20, 20, 1.0, 1.0, V2, F2, opt);
  CHECK(V2 == V);
  CHECK(F2 == F);
  opt.seed = 8;
  deform::mesh::make_grid(20, 20, 1.0, 1.0, V2, F2, opt);
  CHECK(V2 != V);
}

TEST_CASE("extreme jitter is clamped and never inverts a triangle") {
  GeneratorOptions opt;
  opt.jitter = 5.0;
  opt.flip_fraction = 2.0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    opt.seed = seed;
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    deform::mesh::make_grid(15, 15, 1.0, 1.0, V, F, opt);
    REQUIRE(min_double_area_z(V, F) > 0);
  }
}

TEST_CASE("tube: closed, outward, genus 0, extents") {
  for (double jitter : {0.0, 0.2}) {
    GeneratorOptions opt;
    opt.jitter = jitter;
    opt.flip_fraction = jitter > 0 ? 0.3 : 0.0;
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    const int na = 16, nl = 10;
    deform::mesh::make_tube(na, nl, 0.5, 4.0, V, F, opt);
    REQUIRE(V.rows() == na * (nl + 1) + 2);
    REQUIRE(F.rows() == 2 * na * nl + 2 * na);
    CHECK(closed_and_oriented(F));
    CHECK(euler_characteristic(V.rows(), F) == 2);
    // Outward: the enclosed volume is positive and close to the prism's.
    const double prism = 0.5 * na * 0.25 * std::sin(2 * 3.141592653589793 / na) * 4.0;
    CHECK(signed_volume(V, F) == Approx(prism).epsilon(jitter > 0 ? 0.05 : 1e-12));
    CHECK(V.col(0).minCoeff() == 0.0);
    CHECK(V.col(0).maxCoeff() == Approx(4.0));
    const Eigen::VectorXd rad = V.rightCols(2).topRows(na * (nl + 1)).rowwise().norm();
    CHECK(rad.minCoeff() == Approx(0.5));
    CHECK(rad.maxCoeff() == Approx(0.5));
  }
}

TEST_CASE("torus: closed, outward, genus 1") {
  GeneratorOptions opt;
  for (double jitter : {0.0, 0.2}) {
    opt.jitter = jitter;
    opt.flip_fraction = jitter;
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    deform::mesh::make_torus(24, 12, 2.0, 0.5, V, F, opt);
    REQUIRE(V.rows() == 24 * 12);
    REQUIRE(F.rows() == 2 * 24 * 12);
    CHECK(closed_and_oriented(F));
    CHECK(euler_characteristic(V.rows(), F) == 0);
    // Pappus on the inscribed polygons: minor area (n/2) r^2 sin(2 pi/n) swept
    // around the major polygon, whose perimeter factor is sin(pi/n)/(pi/n).
    const double pi = 3.141592653589793;
    const double area = 0.5 * 12 * 0.25 * std::sin(2 * pi / 12);
    const double sweep = 2 * pi * 2.0 * std::sin(2 * pi / 24) / (2 * pi / 24);
    CHECK(signed_volume(V, F) == Approx(area * sweep).epsilon(jitter > 0 ? 0.03 : 0.005));
  }
}

TEST_CASE("icosphere: counts, closed, outward, on the sphere") {
  for (int s = 0; s <= 3; ++s) {
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    deform::mesh::make_icosphere(s, 2.0, V, F);
    const int p = 1 << (2 * s);
    REQUIRE(V.rows() == 10 * p + 2);
    REQUIRE(F.rows() == 20 * p);
    CHECK(closed_and_oriented(F));
    CHECK(euler_characteristic(V.rows(), F) == 2);
    CHECK(signed_volume(V, F) > 0);
    const Eigen::VectorXd r = V.rowwise().norm();
    CHECK(r.minCoeff() == Approx(2.0));
    CHECK(r.maxCoeff() == Approx(2.0));
    if (s == 3) CHECK(signed_volume(V, F) == Approx(4.0 / 3.0 * 3.141592653589793 * 8).epsilon(0.02));
  }
  GeneratorOptions opt;
  opt.jitter = 0.2;
  Eigen::MatrixXd V, V0;
  Eigen::MatrixXi F, F0;
  deform::mesh::make_icosphere(3, 1.0, V, F, opt);
  deform::mesh::make_icosphere(3, 1.0, V0, F0);
  CHECK(F == F0);
  CHECK((V - V0).norm() > 0.01);
  CHECK(V.rowwise().norm().minCoeff() == Approx(1.0));
}

TEST_CASE("tet box: counts, positive volumes, total volume, conforming") {
  for (double jitter : {0.0, 0.15, 3.0}) {
    GeneratorOptions opt;
    opt.jitter = jitter;
    Eigen::MatrixXd V;
    Eigen::MatrixXi T;
    deform::mesh::make_tet_box(3, 4, 5, 1.0, 2.0, 3.0, V, T, opt);
    REQUIRE(V.rows() == 4 * 5 * 6);
    REQUIRE(T.rows() == 6 * 3 * 4 * 5);
    CHECK(min_tet_volume(V, T) > 0);
    double total = 0;
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      Eigen::Matrix3d M;
      for (int k = 0; k < 3; ++k) M.col(k) = (V.row(T(t, k + 1)) - V.row(T(t, 0))).transpose();
      total += M.determinant() / 6.0;
    }
    CHECK(total == Approx(6.0));
    // Conforming: every triangular face is shared by two tets or on the
    // boundary; boundary faces: 2 per boundary square.
    std::map<std::array<int, 3>, int> faces;
    for (Eigen::Index t = 0; t < T.rows(); ++t)
      for (int k = 0; k < 4; ++k) {
        std::array<int, 3> f;
        for (int m = 0, q = 0; m < 4; ++m)
          if (m != k) f[q++] = T(t, m);
        std::sort(f.begin(), f.end());
        ++faces[f];
      }
    int boundary = 0;
    for (const auto& kv : faces) {
      CHECK(kv.second <= 2);
      boundary += kv.second == 1;
    }
    CHECK(boundary == 2 * 2 * (3 * 4 + 4 * 5 + 3 * 5));
  }
}
