#include <catch2/catch.hpp>

#include <deform/io/obj.hpp>
#include <deform/mesh/checks.hpp>
#include <deform/mesh/generators.hpp>

#include <algorithm>
#include <array>
#include <filesystem>
#include <set>
#include <utility>

using namespace deform::mesh;

namespace {

Eigen::MatrixXi faces(std::initializer_list<std::array<int, 3>> rows) {
  Eigen::MatrixXi F(static_cast<Eigen::Index>(rows.size()), 3);
  Eigen::Index r = 0;
  for (const auto& t : rows) F.row(r++) << t[0], t[1], t[2];
  return F;
}

// The unit square split in two, plus an optional extra vertex 4 at (2, 2).
Eigen::MatrixXd square_vertices() {
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 2, 0;
  return V;
}

// Every boundary edge, as the set of directed edges (a, b) used by one face.
std::set<std::pair<int, int>> boundary_edge_set(const std::vector<std::vector<int>>& loops) {
  std::set<std::pair<int, int>> s;
  for (const auto& l : loops)
    for (size_t i = 0; i < l.size(); ++i) s.insert({l[i], l[(i + 1) % l.size()]});
  return s;
}

}  // namespace

TEST_CASE("validate_faces names the face, corner and index") {
  const Eigen::MatrixXi F = faces({{0, 1, 2}, {0, 2, 3}, {0, 3, 7}});
  CHECK(validate_faces(F, 8).ok());
  const deform::Status s = validate_faces(F, 4);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("face 2 corner 2 has index 7") != std::string::npos);
  const Eigen::MatrixXi G = faces({{0, -1, 2}});
  CHECK(validate_faces(G, 4).message().find("face 0 corner 1 has index -1") != std::string::npos);
  CHECK(validate_faces(Eigen::MatrixXi(0, 3), 0).ok());
}

TEST_CASE("unreferenced vertices") {
  const Eigen::MatrixXi F = faces({{0, 1, 2}, {0, 2, 3}});
  CHECK(unreferenced_vertices(F, 4).empty());
  CHECK(unreferenced_vertices(F, 6) == std::vector<int>{4, 5});
  // A row with a bad index is ignored, not read out of bounds.
  const Eigen::MatrixXi G = faces({{0, 1, 2}, {0, 9, 3}});
  CHECK(unreferenced_vertices(G, 4) == std::vector<int>{3});
}

TEST_CASE("degenerate faces: collinear, repeated index, near-collinear") {
  Eigen::MatrixXd V = square_vertices();
  V.row(4) << 0.5, 0.5, 0;  // on the diagonal 0-2
  const Eigen::MatrixXi F = faces({{0, 1, 2}, {0, 2, 4}, {1, 1, 2}, {0, 2, 3}});
  CHECK(degenerate_faces(V, F) == std::vector<int>{1, 2});
  V(4, 1) = 0.5 + 1e-9;  // a sliver, not degenerate at the default tolerance
  CHECK(degenerate_faces(V, F) == std::vector<int>{2});
  CHECK(degenerate_faces(V, F, 1e-6) == std::vector<int>{1, 2});
  V(3, 0) = std::nan("");
  CHECK(degenerate_faces(V, F) == std::vector<int>{2, 3});
}

TEST_CASE("non-manifold edges: three faces on one edge") {
  const Eigen::MatrixXi F = faces({{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
  const auto nm = non_manifold_edges(F, 5);
  REQUIRE(nm.size() == 1);
  CHECK(nm[0] == std::array<int, 2>{0, 1});
  CHECK(non_manifold_edges(faces({{0, 1, 2}, {0, 2, 3}}), 4).empty());
}

TEST_CASE("boundary loops: with inconsistently oriented faces every boundary edge is in a chain") {
  // (0,1,2) and (1,2,3) disagree on edge 1-2: the boundary half edges are
  // 0->1, 2->0, 2->3, 3->1, and no closed walk follows them all
  const auto chains = boundary_loops(faces({{0, 1, 2}, {1, 2, 3}}), 4);
  std::vector<std::array<int, 2>> edges;
  for (const auto& c : chains) {
    REQUIRE(c.size() >= 2);
    for (size_t i = 0; i + 1 < c.size(); ++i) edges.push_back({c[i], c[i + 1]});
  }
  std::sort(edges.begin(), edges.end());
  const std::vector<std::array<int, 2>> expected{{0, 1}, {2, 0}, {2, 3}, {3, 1}};
  CHECK(edges == expected);
}

TEST_CASE("boundary loops: square, closed tube, oriented grid, bow tie") {
  const auto sq = boundary_loops(faces({{0, 1, 2}, {0, 2, 3}}), 4);
  REQUIRE(sq.size() == 1);
  CHECK(sq[0] == std::vector<int>{0, 1, 2, 3});  // counter-clockwise, like the faces

  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  make_tube(12, 5, 1.0, 3.0, V, F);
  CHECK(boundary_loops(F, V.rows()).empty());
  CHECK(non_manifold_edges(F, V.rows()).empty());

  GeneratorOptions opt;
  opt.flip_fraction = 0.5;
  make_grid(6, 4, 1.0, 1.0, V, F, opt);
  const auto g = boundary_loops(F, V.rows());
  REQUIRE(g.size() == 1);
  CHECK(g[0].size() == 2 * (6 + 4));
  double area = 0;  // shoelace: positive for counter-clockwise
  for (size_t i = 0; i < g[0].size(); ++i) {
    const int a = g[0][i], b = g[0][(i + 1) % g[0].size()];
    area += V(a, 0) * V(b, 1) - V(b, 0) * V(a, 1);
  }
  CHECK(area / 2 == Approx(1.0));

  // Two triangles touching at vertex 0: both holes pass through it.
  const auto bow = boundary_loops(faces({{0, 1, 2}, {0, 3, 4}}), 5);
  std::size_t total = 0;
  for (const auto& l : bow) total += l.size();
  CHECK(total == 6);
  CHECK(boundary_edge_set(bow) == std::set<std::pair<int, int>>{{0, 1}, {1, 2}, {2, 0}, {0, 3}, {3, 4}, {4, 0}});
}

TEST_CASE("connected components: vertex and face maps, isolated vertices") {
  const Eigen::MatrixXi F = faces({{3, 4, 5}, {0, 1, 2}, {5, 4, 6}});
  Eigen::VectorXi comp, fcomp;
  const int n = connected_components(F, 8, comp, &fcomp);
  CHECK(n == 2);
  CHECK(comp == (Eigen::VectorXi(8) << 1, 1, 1, 0, 0, 0, 0, -1).finished());
  CHECK(fcomp == Eigen::Vector3i(0, 1, 0));

  // Tets work too: the generated box is one component.
  Eigen::MatrixXd V;
  Eigen::MatrixXi T;
  make_tet_box(3, 2, 2, 1.0, 1.0, 1.0, V, T);
  CHECK(connected_components(T, V.rows(), comp) == 1);
  CHECK(comp.minCoeff() == 0);
  // Bad rows are skipped.
  const Eigen::MatrixXi G = faces({{0, 1, 2}, {2, 3, 99}});
  CHECK(connected_components(G, 4, comp, &fcomp) == 1);
  CHECK(comp[3] == -1);
  CHECK(fcomp[1] == -1);
}

TEST_CASE("check_mesh and mesh_status") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  make_icosphere(2, 1.0, V, F);
  MeshReport r = check_mesh(V, F);
  CHECK(r.indices.ok());
  CHECK(mesh_status(r).ok());
  CHECK(r.components == 1);
  CHECK(r.boundary.empty());
  CHECK(r.unreferenced.empty());

  F(10, 1) = F(10, 0);
  r = check_mesh(V, F);
  deform::Status s = mesh_status(r);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("1 degenerate (zero-area) face(s), first: face 10") != std::string::npos);

  F(3, 2) = static_cast<int>(V.rows());
  r = check_mesh(V, F);
  CHECK(mesh_status(r).message().find("face 3") != std::string::npos);
  CHECK(r.degenerate.empty());  // not computed after an index error

  const Eigen::MatrixXi N = faces({{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
  s = mesh_status(check_mesh(square_vertices(), N));
  CHECK(s.message().find("non-manifold edge(s), first: edge (0, 1)") != std::string::npos);
  CHECK(mesh_status(check_mesh(square_vertices(), Eigen::MatrixXi::Zero(2, 4))).code() ==
        deform::StatusCode::InvalidInput);
}

TEST_CASE("checks on the teapot: 4 components with boundaries") {
  const std::string path = std::string(DEFORM_SHARED_DIR) + "/meshes/teapot.obj";
  if (!std::filesystem::exists(path)) {
    WARN("skipped: " << path << " is absent");
    return;
  }
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  REQUIRE(deform::read_obj(path, V, F).ok());
  const MeshReport r = check_mesh(V, F);
  REQUIRE(r.indices.ok());
  CHECK(r.components == 4);
  CHECK(r.unreferenced.empty());
  CHECK(r.non_manifold.empty());
  CHECK(r.degenerate.empty());
  REQUIRE(!r.boundary.empty());
  // The loops hold exactly the edges used by one face (1036, counted
  // independently with libigl), each once.
  std::size_t total = 0;
  for (const auto& l : r.boundary) total += l.size();
  CHECK(total == 1036);
  CHECK(boundary_edge_set(r.boundary).size() == 1036);
}

TEST_CASE("degenerate faces are judged by shape, at any scale, in 2D too") {
  Eigen::MatrixXd V(3, 3);
  const Eigen::MatrixXi F = faces({{0, 1, 2}});
  for (double s : {1e160, 1e-170, 1.0}) {
    V << 0, 0, 0, s, 0, 0, 0, s, 0;  // a right triangle: not degenerate
    INFO("scale " << s);
    CHECK(degenerate_faces(V, F).empty());
    V.row(2) << 2 * s, 0, 0;  // collinear
    CHECK(degenerate_faces(V, F) == std::vector<int>{0});
  }
  Eigen::MatrixXd P(3, 2);
  P << 0, 0, 1, 0, 0, 1;
  CHECK(degenerate_faces(P, F).empty());
  P.row(2) << 2, 0;
  CHECK(degenerate_faces(P, F) == std::vector<int>{0});
  CHECK(mesh_status(check_mesh(P, F)).code() == deform::StatusCode::InvalidInput);
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(3, 4);
  CHECK(check_mesh(W, F).indices.code() == deform::StatusCode::InvalidInput);
}
