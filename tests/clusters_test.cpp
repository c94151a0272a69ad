// deform/clusters.hpp: lattice points, lattice (FastLSM-style) regions and
// k-ring neighbourhoods; bad input names the problem and leaves the output.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "deform/clusters.hpp"

namespace {
bool holds(const std::vector<int>& c, int i) { return std::find(c.begin(), c.end(), i) != c.end(); }
}  // namespace

TEST_CASE("lattice_points lays points out x fastest from the origin", "[clusters]") {
  const auto P = deform::lattice_points<3>(Eigen::Vector3i(2, 3, 4), 0.5, Eigen::Vector3d(1, 2, 3));
  REQUIRE(P.rows() == 24);
  CHECK(P.row(0) == Eigen::RowVector3d(1, 2, 3));
  CHECK(P.row(1) == Eigen::RowVector3d(1.5, 2, 3));
  CHECK(P.row(2) == Eigen::RowVector3d(1, 2.5, 3));
  CHECK(P.row(23) == Eigen::RowVector3d(1.5, 3, 4.5));
  CHECK(deform::lattice_points<2>(Eigen::Vector2i(0, 5), 1.0).rows() == 0);
}

TEST_CASE("lattice_points of a count too large to hold is empty, not an exception", "[clusters]") {
  const int huge = std::numeric_limits<int>::max();
  CHECK(deform::lattice_points<3>(Eigen::Vector3i(huge, huge, huge), 1.0).rows() == 0);  // the count overflows
  CHECK(deform::lattice_points<3>(Eigen::Vector3i(1 << 20, 1 << 20, 1 << 20), 1.0).rows() == 0);  // 2^60 points
}

TEST_CASE("kring_clusters with a k far past the mesh's diameter stops when the rings stop growing", "[clusters]") {
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 1, 3, 2;
  std::vector<std::vector<int>> clusters;
  REQUIRE(deform::kring_clusters(F, 4, std::numeric_limits<int>::max(), clusters).ok());
  REQUIRE(clusters.size() == 4);
  for (const auto& c : clusters) CHECK(c == std::vector<int>{0, 1, 2, 3});
}

TEST_CASE("lattice_clusters gives each occupied cell the particles of its (2w+1)^3 block", "[clusters]") {
  const auto P = deform::lattice_points<3>(Eigen::Vector3i(3, 3, 3), 1.0);
  std::vector<std::vector<int>> clusters;
  REQUIRE(deform::lattice_clusters(P, 1.0, 1, clusters).ok());
  REQUIRE(clusters.size() == 27);
  CHECK(clusters[13].size() == 27);  // the centre sees every cell
  CHECK(clusters[0].size() == 8);    // a corner sees a 2x2x2 block
  CHECK(clusters[1].size() == 12);   // an edge cell sees 3x2x2
  for (std::size_t c = 0; c < clusters.size(); ++c) CHECK(holds(clusters[c], static_cast<int>(c)));
  REQUIRE(deform::lattice_clusters(P, 1.0, 0, clusters).ok());
  for (const auto& c : clusters) CHECK(c.size() == 1);
  // two particles in one cell share one cluster
  Eigen::MatrixXd Q(2, 3);
  Q << 0, 0, 0, 0.2, 0.1, 0;
  REQUIRE(deform::lattice_clusters(Q, 1.0, 1, clusters).ok());
  REQUIRE(clusters.size() == 1);
  CHECK(clusters[0].size() == 2);
}

TEST_CASE("lattice_clusters refuses bad input and keeps the caller's clusters", "[clusters]") {
  std::vector<std::vector<int>> clusters{{7}};
  Eigen::MatrixXd P = deform::lattice_points<3>(Eigen::Vector3i(2, 2, 2), 1.0);
  CHECK(deform::lattice_clusters(P, 0.0, 1, clusters).code() == deform::StatusCode::InvalidInput);
  CHECK(deform::lattice_clusters(P, 1.0, -1, clusters).code() == deform::StatusCode::InvalidInput);
  P(5, 1) = std::numeric_limits<double>::quiet_NaN();
  const deform::Status s = deform::lattice_clusters(P, 1.0, 1, clusters);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("particle 5") != std::string::npos);
  Eigen::MatrixXd far(2, 3);
  far << 0, 0, 0, 1e30, 0, 0;
  CHECK(deform::lattice_clusters(far, 1.0, 1, clusters).code() == deform::StatusCode::InvalidInput);
  CHECK(clusters == std::vector<std::vector<int>>{{7}});
}

TEST_CASE("kring_clusters holds each used vertex and its k-ring", "[clusters]") {
  // a strip of triangles 0-1-2, 1-2-3, 2-3-4, 3-4-5; vertex 6 is in no element
  Eigen::MatrixXi F(4, 3);
  F << 0, 1, 2, 1, 3, 2, 2, 3, 4, 3, 5, 4;
  std::vector<std::vector<int>> clusters;
  REQUIRE(deform::kring_clusters(F, 7, 1, clusters).ok());
  REQUIRE(clusters.size() == 6);  // none for the unused vertex 6
  CHECK(clusters[0] == std::vector<int>{0, 1, 2});
  CHECK(clusters[2] == std::vector<int>{0, 1, 2, 3, 4});
  REQUIRE(deform::kring_clusters(F, 7, 2, clusters).ok());
  CHECK(clusters[0] == std::vector<int>{0, 1, 2, 3, 4});
  REQUIRE(deform::kring_clusters(F, 7, 0, clusters).ok());
  CHECK(clusters[5] == std::vector<int>{5});

  F(2, 1) = 9;
  const deform::Status s = deform::kring_clusters(F, 7, 1, clusters);
  CHECK(s.code() == deform::StatusCode::InvalidInput);
  CHECK(s.message().find("element 2 references vertex 9") != std::string::npos);
  CHECK(clusters[5] == std::vector<int>{5});
  CHECK(deform::kring_clusters(F, 7, -1, clusters).code() == deform::StatusCode::InvalidInput);
}
