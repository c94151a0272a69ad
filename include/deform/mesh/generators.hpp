// deform: generated meshes for tests and benchmarks (plane, capped tube,
// icosphere, torus, tetrahedralised box). All outputs are libigl-style:
// V is #V by 3 (double), F is #F by 3 (int), T is #T by 4 (int).
//
// Resolutions below the minimum are clamped to it (these functions cannot
// fail, so they take no Status): the generators never abort or throw except
// std::bad_alloc for absurd sizes.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace deform::mesh {

/// Perturbations that make generated meshes look like real scans: obtuse
/// triangles, irregular valences, negative cotangent weights.
struct GeneratorOptions {
  /// Random displacement of free vertices, as a fraction of the local cell size
  /// (per parameter direction). Default 0 (regular mesh). Clamped to [0, 0.2]
  /// for surfaces and [0, 0.15] for tet boxes, which keeps every element
  /// positively oriented. Boundary vertices of the grid, the end rings of the
  /// tube and the box's surface vertices are not moved, so extents stay exact.
  double jitter = 0;
  /// Fraction of quad cells whose diagonal is flipped, in [0, 1]. Default 0.
  /// Used by make_grid, make_tube and make_torus; ignored by the icosphere
  /// and the tet box (the box's Kuhn split must stay conforming).
  double flip_fraction = 0;
  /// Seed of the generator's own RNG (splitmix64: identical on every
  /// platform). Default 1.
  unsigned seed = 1;
};

namespace detail {

/// splitmix64 (Steele, Lea, Flood 2014): tiny, fast, portable, reproducible.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [-1, 1).
  double symmetric() { return 2.0 * uniform() - 1.0; }

 private:
  std::uint64_t state_;
};

inline double clamp_jitter(double j, double max_j) {
  if (!(j > 0)) return 0;  // also maps NaN to 0
  return std::min(j, max_j);
}

inline double clamp_fraction(double f) {
  if (!(f > 0)) return 0;
  return std::min(f, 1.0);
}

constexpr double kPi = 3.14159265358979323846;
constexpr double kMaxSurfaceJitter = 0.2;
constexpr double kMaxTetJitter = 0.15;

/// Triangulates an nu by nv array of quad cells whose vertex (i, j) has index
/// (i mod Nu) + Nu * (j mod Nv), Nu = wrap_u ? nu : nu + 1 (same for v).
/// With d_u x d_v = outward normal each triangle is outward (counter-
/// clockwise seen from outside). Writes 2 nu nv rows of F from row `row0`.
inline void triangulate_quad_grid(int nu, int nv, bool wrap_u, bool wrap_v, double flip_fraction,
                                  SplitMix64& rng, Eigen::MatrixXi& F, Eigen::Index row0) {
  const int Nu = wrap_u ? nu : nu + 1;
  const int Nv = wrap_v ? nv : nv + 1;
  auto id = [&](int i, int j) { return (i % Nu) + Nu * (j % Nv); };
  Eigen::Index r = row0;
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const int a00 = id(i, j), a10 = id(i + 1, j), a11 = id(i + 1, j + 1), a01 = id(i, j + 1);
      const bool flip = flip_fraction > 0 && rng.uniform() < flip_fraction;
      if (!flip) {
        F.row(r++) << a00, a10, a11;
        F.row(r++) << a00, a11, a01;
      } else {
        F.row(r++) << a00, a10, a01;
        F.row(r++) << a10, a11, a01;
      }
    }
  }
}

/// Fills rows i + Nu j of V with map(u, v), u = i du, v = j dv, for the
/// Nu by Nv parameter lattice; where movable(i, j), u and v are first moved
/// by up to jitter du, jitter dv (uniform).
template <class Movable, class Map>
void sample_lattice(int Nu, int Nv, double du, double dv, double jitter, SplitMix64& rng, Movable&& movable,
                    Map&& map, Eigen::MatrixXd& V) {
  for (int j = 0; j < Nv; ++j)
    for (int i = 0; i < Nu; ++i) {
      double u = i * du, v = j * dv;
      if (jitter > 0 && movable(i, j)) {
        u += jitter * du * rng.symmetric();
        v += jitter * dv * rng.symmetric();
      }
      V.row(i + static_cast<Eigen::Index>(Nu) * j) = map(u, v);
    }
}

}  // namespace detail

/// Triangulated plane: nx by ny cells, (nx+1)(ny+1) vertices in z = 0 with
/// x in [0, width], y in [0, height]; vertex (i, j) has index i + (nx+1) j.
/// 2 nx ny triangles with normal +z. nx, ny are clamped to >= 1.
/// V: #V by 3, F: #F by 3.
inline void make_grid(int nx, int ny, double width, double height, Eigen::MatrixXd& V,
                      Eigen::MatrixXi& F, const GeneratorOptions& opt = {}) {
  nx = std::max(nx, 1);
  ny = std::max(ny, 1);
  const double jitter = detail::clamp_jitter(opt.jitter, detail::kMaxSurfaceJitter);
  detail::SplitMix64 rng(opt.seed);
  V.resize(static_cast<Eigen::Index>(nx + 1) * (ny + 1), 3);
  detail::sample_lattice(
      nx + 1, ny + 1, width / nx, height / ny, jitter, rng,
      [&](int i, int j) { return i > 0 && i < nx && j > 0 && j < ny; },
      [](double x, double y) { return Eigen::RowVector3d(x, y, 0.0); }, V);
  F.resize(2 * static_cast<Eigen::Index>(nx) * ny, 3);
  detail::triangulate_quad_grid(nx, ny, false, false, detail::clamp_fraction(opt.flip_fraction),
                                rng, F, 0);
}

/// Closed, capped tube along x in [0, length]: n_along + 1 rings of n_around
/// vertices (ring k at x = k length / n_along, vertex (j, k) at angle
/// 2 pi j / n_around has index j + n_around k), then the two cap centres
/// (index n_around (n_along+1) at x = 0, the next at x = length), each cap a
/// triangle fan. Outward oriented, genus 0 (V - E + F = 2).
/// n_around >= 3, n_along >= 1 (clamped). V: #V by 3, F: #F by 3.
inline void make_tube(int n_around, int n_along, double radius, double length, Eigen::MatrixXd& V,
                      Eigen::MatrixXi& F, const GeneratorOptions& opt = {}) {
  n_around = std::max(n_around, 3);
  n_along = std::max(n_along, 1);
  const double jitter = detail::clamp_jitter(opt.jitter, detail::kMaxSurfaceJitter);
  detail::SplitMix64 rng(opt.seed);
  const double dtheta = 2 * detail::kPi / n_around, dx = length / n_along;
  const Eigen::Index n_ring = static_cast<Eigen::Index>(n_around) * (n_along + 1);
  V.resize(n_ring + 2, 3);
  detail::sample_lattice(
      n_around, n_along + 1, dtheta, dx, jitter, rng, [&](int, int k) { return k > 0 && k < n_along; },
      [&](double t, double x) { return Eigen::RowVector3d(x, radius * std::cos(t), radius * std::sin(t)); }, V);
  V.row(n_ring) << 0.0, 0.0, 0.0;
  V.row(n_ring + 1) << length, 0.0, 0.0;

  // Side: u = angle, v = x; d_theta x d_x points outward.
  const Eigen::Index n_side = 2 * static_cast<Eigen::Index>(n_around) * n_along;
  F.resize(n_side + 2 * n_around, 3);
  detail::triangulate_quad_grid(n_around, n_along, true, false,
                                detail::clamp_fraction(opt.flip_fraction), rng, F, 0);
  const int c0 = static_cast<int>(n_ring), c1 = c0 + 1, last = n_around * n_along;
  for (int j = 0; j < n_around; ++j) {
    const int jn = (j + 1) % n_around;
    F.row(n_side + j) << c0, jn, j;                          // normal -x
    F.row(n_side + n_around + j) << c1, last + j, last + jn;  // normal +x
  }
}

/// Torus around the z axis: major radius R, minor radius r, n_major by
/// n_minor vertices; vertex (i, j) (major angle 2 pi i / n_major, minor angle
/// 2 pi j / n_minor) has index i + n_major j. Closed, outward, genus 1
/// (V - E + F = 0). n_major, n_minor >= 3 (clamped). V: #V by 3, F: #F by 3.
inline void make_torus(int n_major, int n_minor, double R, double r, Eigen::MatrixXd& V,
                       Eigen::MatrixXi& F, const GeneratorOptions& opt = {}) {
  n_major = std::max(n_major, 3);
  n_minor = std::max(n_minor, 3);
  const double jitter = detail::clamp_jitter(opt.jitter, detail::kMaxSurfaceJitter);
  detail::SplitMix64 rng(opt.seed);
  const double du = 2 * detail::kPi / n_major, dv = 2 * detail::kPi / n_minor;
  V.resize(static_cast<Eigen::Index>(n_major) * n_minor, 3);
  detail::sample_lattice(n_major, n_minor, du, dv, jitter, rng, [](int, int) { return true; },
                         [&](double u, double v) {
                           const double rho = R + r * std::cos(v);
                           return Eigen::RowVector3d(rho * std::cos(u), rho * std::sin(u), r * std::sin(v));
                         },
                         V);
  F.resize(2 * static_cast<Eigen::Index>(n_major) * n_minor, 3);
  detail::triangulate_quad_grid(n_major, n_minor, true, true,
                                detail::clamp_fraction(opt.flip_fraction), rng, F, 0);
}

/// Icosphere: the icosahedron, each triangle split in four `subdivisions`
/// times, vertices projected onto the sphere. 10 * 4^s + 2 vertices,
/// 20 * 4^s triangles, outward, genus 0. subdivisions is clamped to [0, 10].
/// opt.jitter moves vertices tangentially (fraction of the edge length, then
/// re-projected); flip_fraction is ignored. V: #V by 3, F: #F by 3.
inline void make_icosphere(int subdivisions, double radius, Eigen::MatrixXd& V, Eigen::MatrixXi& F,
                           const GeneratorOptions& opt = {}) {
  subdivisions = std::clamp(subdivisions, 0, 10);
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  Eigen::Index nv = 12, nf = 20;
  for (int s = 0; s < subdivisions; ++s) {
    nv += 3 * nf / 2;  // one new vertex per edge (E = 3F/2 on a closed mesh)
    nf *= 4;
  }
  Eigen::MatrixXd P(nv, 3);
  P.topRows(12) << -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0,  //
      0, -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t,                //
      t, 0, -1, t, 0, 1, -t, 0, -1, -t, 0, 1;
  Eigen::MatrixXi Fc(20, 3);
  Fc << 0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11,  //
      1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,      //
      3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9,          //
      4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1;
  for (int i = 0; i < 12; ++i) P.row(i).normalize();

  // Midpoint lookup: every vertex of an icosphere has valence 5 or 6, so the
  // edges (a, b) with a < b fit in 6 fixed slots per vertex (no hashing).
  Eigen::Index cur_v = 12;
  Eigen::VectorXi slot_count, slot_nbr, slot_mid;
  for (int s = 0; s < subdivisions; ++s) {
    slot_count.setZero(cur_v);
    slot_nbr.resize(6 * cur_v);
    slot_mid.resize(6 * cur_v);
    auto midpoint = [&](int a, int b) {
      if (a > b) std::swap(a, b);
      const Eigen::Index base = 6 * static_cast<Eigen::Index>(a);
      for (int k = 0; k < slot_count[a]; ++k)
        if (slot_nbr[base + k] == b) return slot_mid[base + k];
      const int m = static_cast<int>(cur_v++);
      P.row(m) = (P.row(a) + P.row(b)).normalized();
      slot_nbr[base + slot_count[a]] = b;
      slot_mid[base + slot_count[a]] = m;
      ++slot_count[a];
      return m;
    };
    Eigen::MatrixXi Fn(4 * Fc.rows(), 3);
    for (Eigen::Index f = 0; f < Fc.rows(); ++f) {
      const int a = Fc(f, 0), b = Fc(f, 1), c = Fc(f, 2);
      const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      Fn.row(4 * f + 0) << a, ab, ca;
      Fn.row(4 * f + 1) << b, bc, ab;
      Fn.row(4 * f + 2) << c, ca, bc;
      Fn.row(4 * f + 3) << ab, bc, ca;
    }
    Fc.swap(Fn);
  }

  const double jitter = detail::clamp_jitter(opt.jitter, detail::kMaxSurfaceJitter);
  if (jitter > 0) {
    detail::SplitMix64 rng(opt.seed);
    const double edge = 1.0514622242382672 / std::ldexp(1.0, subdivisions);  // unit sphere
    for (Eigen::Index i = 0; i < nv; ++i) {
      const Eigen::Vector3d p = P.row(i).transpose();
      Eigen::Vector3d d(rng.symmetric(), rng.symmetric(), rng.symmetric());
      d -= d.dot(p) * p;  // tangential part
      P.row(i) = (p + jitter * edge * d).normalized().transpose();
    }
  }
  V = radius * P;
  F.swap(Fc);
}

/// Tetrahedralised box [0, sx] x [0, sy] x [0, sz]: nx by ny by nz cubes,
/// (nx+1)(ny+1)(nz+1) vertices, vertex (i, j, k) has index
/// i + (nx+1) (j + (ny+1) k); each cube is split into the 6 Kuhn tets around
/// its main diagonal (conforming across cubes). 6 nx ny nz tets, each
/// positively oriented: det(v1 - v0, v2 - v0, v3 - v0) > 0 (libigl's sign
/// convention for igl::volume). Sizes clamped to >= 1. opt.jitter moves
/// interior vertices; flip_fraction is ignored. V: #V by 3, T: #T by 4.
inline void make_tet_box(int nx, int ny, int nz, double sx, double sy, double sz,
                         Eigen::MatrixXd& V, Eigen::MatrixXi& T,
                         const GeneratorOptions& opt = {}) {
  nx = std::max(nx, 1);
  ny = std::max(ny, 1);
  nz = std::max(nz, 1);
  const double jitter = detail::clamp_jitter(opt.jitter, detail::kMaxTetJitter);
  detail::SplitMix64 rng(opt.seed);
  const double h[3] = {sx / nx, sy / ny, sz / nz};
  const Eigen::Index px = nx + 1, py = ny + 1;
  V.resize(px * py * (nz + 1), 3);
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        Eigen::Vector3d p(i * h[0], j * h[1], k * h[2]);
        if (jitter > 0 && i > 0 && i < nx && j > 0 && j < ny && k > 0 && k < nz)
          for (int d = 0; d < 3; ++d) p[d] += jitter * h[d] * rng.symmetric();
        V.row(i + px * (j + py * k)) = p.transpose();
      }

  // The 6 axis orders; the tet along order (a, b, c) walks 000 -> +e_a -> +e_b
  // -> 111 and has volume sign = sign of the permutation, so odd ones swap
  // their last two corners.
  static constexpr int kOrder[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1},
                                       {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
  T.resize(6 * static_cast<Eigen::Index>(nx) * ny * nz, 4);
  Eigen::Index r = 0;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        for (int p = 0; p < 6; ++p) {
          int c[3] = {i, j, k};
          int tet[4];
          tet[0] = static_cast<int>(c[0] + px * (c[1] + py * c[2]));
          for (int s = 0; s < 3; ++s) {
            ++c[kOrder[p][s]];
            tet[s + 1] = static_cast<int>(c[0] + px * (c[1] + py * c[2]));
          }
          if (p >= 3) std::swap(tet[2], tet[3]);
          T.row(r++) << tet[0], tet[1], tet[2], tet[3];
        }
}

}  // namespace deform::mesh
