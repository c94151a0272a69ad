// fit_rigid: recovers known motions (noise, weights, zero-weighted outliers),
// is invariant under rigid motions of both sets, flags degenerate input,
// rejects bad input; float and double, 2D and 3D.
#include "procrustes/check.hpp"

#include <cmath>
#include <limits>
#include <random>

using namespace procrustes_test;

namespace {

template <class Scalar, int Dim>
struct Problem {
  using Pts = Eigen::Matrix<Scalar, Eigen::Dynamic, Dim>;
  Pts A, B;
  Eigen::Matrix<Scalar, Dim, Dim> R;
  Eigen::Matrix<Scalar, Dim, 1> t;
};

// n points, B = s R A + t + noise.
template <class Scalar, int Dim>
Problem<Scalar, Dim> make_problem(int n, double noise, double scale, unsigned seed) {
  deform_test::RotationInputGenerator<Scalar, Dim> gen(seed);
  Problem<Scalar, Dim> p;
  p.R = gen.rot().template cast<Scalar>();
  for (int d = 0; d < Dim; ++d) p.t(d) = Scalar(3 * gen.normal());
  p.A.resize(n, Dim);
  p.B.resize(n, Dim);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < Dim; ++d) p.A(i, d) = Scalar(gen.normal());
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix<Scalar, Dim, 1> b = Scalar(scale) * p.R * p.A.row(i).transpose() + p.t;
    for (int d = 0; d < Dim; ++d) b(d) += Scalar(noise * gen.normal());
    p.B.row(i) = b.transpose();
  }
  return p;
}

template <class Scalar>
Scalar tol(double dbl, double flt) {
  return Scalar(std::is_same<Scalar, double>::value ? dbl : flt);
}

template <class Scalar, int Dim>
void recovers_exact() {
  auto p = make_problem<Scalar, Dim>(20, 0, 1, 3);
  for (RotationMethod m : {RotationMethod::Fast, RotationMethod::JacobiSvd}) {
    const auto fit = deform::fit_rigid(p.A, p.B, m);
    REQUIRE(fit.status.ok());
    CHECK_FALSE(fit.degenerate);
    CHECK((fit.R - p.R).norm() < tol<Scalar>(1e-12, 1e-5));
    CHECK((fit.t - p.t).norm() < tol<Scalar>(1e-12, 1e-5));
    CHECK(fit.residual < tol<Scalar>(1e-20, 1e-8));
    CHECK(fit.scale == Scalar(1));
  }
}

template <class Scalar, int Dim>
void recovers_with_noise_weights_outliers() {
  auto p = make_problem<Scalar, Dim>(200, 1e-3, 1, 5);
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> w(p.A.rows());
  std::mt19937 rng(11);
  for (Eigen::Index i = 0; i < w.size(); ++i) w(i) = Scalar(0.5 + std::uniform_real_distribution<double>(0, 1)(rng));
  for (Eigen::Index i = 0; i < w.size(); i += 10) {  // outliers, weighted to zero
    p.B.row(i) = p.B.row(i) * Scalar(-3) + Eigen::Matrix<Scalar, 1, Dim>::Constant(Scalar(50));
    w(i) = 0;
  }
  const auto fit = deform::fit_rigid(p.A, p.B, w);
  REQUIRE(fit.status.ok());
  CHECK((fit.R - p.R).norm() < Scalar(1e-3));
  CHECK((fit.t - p.t).norm() < Scalar(1e-3));
  // the residual is the weighted one, outliers excluded
  double res = 0;
  for (Eigen::Index i = 0; i < w.size(); ++i)
    res += double(w(i)) * (fit.R * p.A.row(i).transpose() + fit.t - p.B.row(i).transpose()).squaredNorm();
  CHECK(std::abs(double(fit.residual) - res) <= 1e-3 * res + 1e-12);
  // without the zero weights the outliers ruin the fit
  const auto bad = deform::fit_rigid(p.A, p.B);
  CHECK((bad.R - p.R).norm() > Scalar(1e-2));
}

template <class Scalar, int Dim>
void invariant_under_motion() {
  auto p = make_problem<Scalar, Dim>(30, 0.1, 1, 8);
  const auto fit = deform::fit_rigid(p.A, p.B);
  deform_test::RotationInputGenerator<Scalar, Dim> gen(9);
  const Eigen::Matrix<Scalar, Dim, Dim> Q1 = gen.rot().template cast<Scalar>(), Q2 = gen.rot().template cast<Scalar>();
  const Eigen::Matrix<Scalar, 1, Dim> t1 = Eigen::Matrix<Scalar, 1, Dim>::Constant(Scalar(2));
  const Eigen::Matrix<Scalar, 1, Dim> t2 = Eigen::Matrix<Scalar, 1, Dim>::Constant(Scalar(-1));
  // row by row: a dynamic-size product would pull in Eigen's GEMM, whose
  // AVX-512 transpose trips a GCC 12 -Wuninitialized false positive
  typename Problem<Scalar, Dim>::Pts A2(p.A.rows(), Dim), B2(p.B.rows(), Dim);
  for (Eigen::Index i = 0; i < p.A.rows(); ++i) {
    A2.row(i) = (Q1 * p.A.row(i).transpose()).transpose() + t1;
    B2.row(i) = (Q2 * p.B.row(i).transpose()).transpose() + t2;
  }
  const auto fit2 = deform::fit_rigid(A2, B2);
  REQUIRE(fit2.status.ok());
  // b2 = Q2 b + t2, a2 = Q1 a + t1  =>  R2 = Q2 R Q1^T
  CHECK((fit2.R - Q2 * fit.R * Q1.transpose()).norm() < tol<Scalar>(1e-12, 1e-5));
  CHECK(std::abs(fit2.residual - fit.residual) <= tol<Scalar>(1e-10, 1e-4) * fit.residual);
}

template <class Scalar, int Dim>
void with_scale() {
  auto p = make_problem<Scalar, Dim>(25, 0, 2.5, 12);
  deform::RigidFitOptions opt;
  opt.with_scale = true;
  const auto fit = deform::fit_rigid(p.A, p.B, Eigen::Matrix<Scalar, Eigen::Dynamic, 1>(), opt);
  REQUIRE(fit.status.ok());
  CHECK(std::abs(fit.scale - Scalar(2.5)) < tol<Scalar>(1e-12, 1e-5));
  CHECK((fit.R - p.R).norm() < tol<Scalar>(1e-12, 1e-5));
  CHECK((fit.t - p.t).norm() < tol<Scalar>(1e-11, 1e-4));
}

template <class Scalar, int Dim>
void degenerate_input() {
  using Pts = typename Problem<Scalar, Dim>::Pts;
  // 3D: collinear points; 2D: coincident points. Rotation not unique.
  Pts A(6, Dim), B(6, Dim);
  for (int i = 0; i < 6; ++i) {
    A.row(i).setConstant(Dim == 3 ? Scalar(i) : Scalar(1));
    B.row(i).setConstant(Dim == 3 ? Scalar(2 * i) : Scalar(-1));
  }
  const auto fit = deform::fit_rigid(A, B);
  REQUIRE(fit.status.ok());
  CHECK(fit.degenerate);
  const auto e = deform_test::rotation_error<Scalar, Dim>(Eigen::Matrix<Scalar, Dim, Dim>::Identity(), fit.R);
  CHECK(e.orth <= bar<Scalar>());
  CHECK(e.det <= bar<Scalar>());
  // a single point, and all-zero-but-one weights: degenerate, still valid
  const auto one = deform::fit_rigid(Pts(A.topRows(1)), Pts(B.topRows(1)));
  REQUIRE(one.status.ok());
  CHECK(one.degenerate);
  CHECK((one.R.transpose() * one.R - Eigen::Matrix<Scalar, Dim, Dim>::Identity()).norm() <= bar<Scalar>());
  CHECK((one.R * A.row(0).transpose() + one.t - B.row(0).transpose()).norm() < tol<Scalar>(1e-12, 1e-5));
  // generic points are not degenerate (3D: coplanar is still unique)
  auto p = make_problem<Scalar, Dim>(10, 0, 1, 4);
  if (Dim == 3) p.A.col(2).setZero();
  for (int i = 0; i < 10; ++i) p.B.row(i) = (p.R * p.A.row(i).transpose() + p.t).transpose();
  const auto ok = deform::fit_rigid(p.A, p.B);
  CHECK_FALSE(ok.degenerate);
  CHECK((ok.R - p.R).norm() < tol<Scalar>(1e-12, 1e-5));
  // coincident at a point whose centroid rounds: still degenerate
  {
    Pts C(7, Dim), D(7, Dim);
    for (int i = 0; i < 7; ++i) {
      C.row(i).setConstant(Scalar(0.1));
      D.row(i).setConstant(Scalar(-0.7));
    }
    const auto fit_point = deform::fit_rigid(C, D);
    CHECK(fit_point.degenerate);
  }
  // 2D: collinear points still fix the rotation
  if (Dim == 2) {
    auto line = make_problem<Scalar, Dim>(10, 0, 1, 5);
    for (int i = 0; i < 10; ++i) {
      line.A.row(i).setConstant(Scalar(i) - Scalar(4.5));
      line.B.row(i) = (line.R * line.A.row(i).transpose() + line.t).transpose();
    }
    const auto fit_line = deform::fit_rigid(line.A, line.B);
    CHECK_FALSE(fit_line.degenerate);
    CHECK((fit_line.R - line.R).norm() < tol<Scalar>(1e-12, 1e-5));
  }
}

template <class Scalar, int Dim>
void bad_input() {
  using Pts = typename Problem<Scalar, Dim>::Pts;
  using Vec = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  auto p = make_problem<Scalar, Dim>(8, 0, 1, 2);
  CHECK(deform::fit_rigid(p.A, Pts(p.B.topRows(7))).status.code() == deform::StatusCode::InvalidInput);
  CHECK(deform::fit_rigid(p.A, p.B, Vec(Vec::Ones(3))).status.code() == deform::StatusCode::InvalidInput);
  CHECK(deform::fit_rigid(p.A, p.B, Vec(Vec::Zero(8))).status.code() == deform::StatusCode::InvalidInput);
  Vec w = Vec::Ones(8);
  w(5) = Scalar(-1);
  const auto neg = deform::fit_rigid(p.A, p.B, w);
  CHECK(neg.status.code() == deform::StatusCode::InvalidInput);
  CHECK(neg.status.message().find("weight 5") != std::string::npos);
  p.A(3, 1) = std::numeric_limits<Scalar>::quiet_NaN();
  const auto nan = deform::fit_rigid(p.A, p.B);
  CHECK(nan.status.code() == deform::StatusCode::InvalidInput);
  CHECK(nan.status.message().find("point 3") != std::string::npos);
  CHECK(nan.R == (Eigen::Matrix<Scalar, Dim, Dim>::Identity()));
  CHECK(deform::fit_rigid(Pts(0, Dim), Pts(0, Dim)).status.code() == deform::StatusCode::InvalidInput);
}

}  // namespace

TEMPLATE_TEST_CASE("fit_rigid: recovers an exact rigid motion", "[procrustes][fit]", float, double) {
  recovers_exact<TestType, 3>();
  recovers_exact<TestType, 2>();
}
TEMPLATE_TEST_CASE("fit_rigid: noise, weights, outliers weighted to zero", "[procrustes][fit]", float, double) {
  recovers_with_noise_weights_outliers<TestType, 3>();
  recovers_with_noise_weights_outliers<TestType, 2>();
}
TEMPLATE_TEST_CASE("fit_rigid: invariant under rigid motion of both point sets", "[procrustes][fit]", float,
                   double) {
  invariant_under_motion<TestType, 3>();
  invariant_under_motion<TestType, 2>();
}
TEMPLATE_TEST_CASE("fit_rigid: uniform scale", "[procrustes][fit]", float, double) {
  with_scale<TestType, 3>();
  with_scale<TestType, 2>();
}
TEMPLATE_TEST_CASE("fit_rigid: degenerate input is flagged and still gives a rotation", "[procrustes][fit]", float,
                   double) {
  degenerate_input<TestType, 3>();
  degenerate_input<TestType, 2>();
}
TEMPLATE_TEST_CASE("fit_rigid: bad input gives InvalidInput naming the problem", "[procrustes][fit]", float,
                   double) {
  bad_input<TestType, 3>();
  bad_input<TestType, 2>();
}

TEST_CASE("fit_rigid: works on Eigen::Map input", "[procrustes][fit]") {
  const double a[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  double b[12];
  for (int i = 0; i < 4; ++i) {  // rotate 90 degrees about z, shift by (1, 2, 3)
    b[3 * i] = -a[3 * i + 1] + 1;
    b[3 * i + 1] = a[3 * i] + 2;
    b[3 * i + 2] = a[3 * i + 2] + 3;
  }
  using MapC = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>;
  const auto fit = deform::fit_rigid(MapC(a, 4, 3), MapC(b, 4, 3));
  REQUIRE(fit.status.ok());
  Eigen::Matrix3d Rz;
  Rz << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  CHECK((fit.R - Rz).norm() < 1e-12);
  CHECK((fit.t - Eigen::Vector3d(1, 2, 3)).norm() < 1e-12);
}

namespace {

// An exact motion b = s R a + t of a problem scaled by `size`, with weights
// all equal to `weight`: the fit must recover R, s and t at any size that
// double holds, however large or small.
template <int Dim>
void recovers_at_scale(double size, double weight, bool fit_scale) {
  INFO("size " << size << ", weight " << weight << ", with_scale " << fit_scale);
  auto p = make_problem<double, Dim>(12, 0, 1, 7);
  const double s = fit_scale ? 3.0 : 1.0;
  p.A *= size;
  p.t *= size;
  for (Eigen::Index i = 0; i < p.A.rows(); ++i) p.B.row(i) = (s * p.R * p.A.row(i).transpose() + p.t).transpose();
  deform::RigidFitOptions o;
  o.with_scale = fit_scale;
  const auto fit = deform::fit_rigid(p.A, p.B, Eigen::VectorXd::Constant(12, weight), o);
  REQUIRE(fit.status.ok());
  CHECK_FALSE(fit.degenerate);
  CHECK((fit.R - p.R).norm() < 1e-12);
  CHECK(std::abs(fit.scale - s) < 1e-12 * s);
  CHECK((fit.t - p.t).norm() < 1e-12 * p.t.norm() + 1e-12 * size);
  const double bound = 1e-20 * weight * size * size * 12;  // rounding only
  if (std::isfinite(bound)) CHECK(fit.residual <= bound);
}

}  // namespace

TEST_CASE("fit_rigid: exact at any size and weight that double holds", "[procrustes][fit]") {
  for (double size : {1e155, 1e-160, 1e-165, 1.0})
    for (double weight : {1.0, 1e300, std::numeric_limits<double>::max() / 4, 1e-300})
      for (bool fit_scale : {false, true}) {
        recovers_at_scale<3>(size, weight, fit_scale);
        recovers_at_scale<2>(size, weight, fit_scale);
      }
}

TEST_CASE("fit_rigid: a flat optimum (every rotation as good) is flagged degenerate", "[procrustes][fit]") {
  // 3D: M = sum b a^T = 0 exactly, with neither set collinear
  Eigen::Matrix<double, 6, 3> A, B;
  A << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  B << 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0;
  const auto fit3 = deform::fit_rigid(A, B);
  REQUIRE(fit3.status.ok());
  CHECK(fit3.degenerate);
  CHECK(std::abs(fit3.R.determinant() - 1) < 1e-12);
  // 2D: M = 0, and a mirror image, whose M is not 0 but has tr(R^T M) the same for every R
  Eigen::Matrix<double, 4, 2> a, b, mirror;
  a << 1, 0, -1, 0, 0, 1, 0, -1;
  b << 1, 0, 1, 0, -1, 0, -1, 0;
  mirror << 1, 0, -1, 0, 0, -1, 0, 1;
  CHECK(deform::fit_rigid(a, b).degenerate);
  CHECK(deform::fit_rigid(a, mirror).degenerate);
  // a proper planar (3D) or collinear (2D) set still fixes the rotation
  Eigen::Matrix<double, 4, 3> plane;
  plane << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;
  CHECK_FALSE(deform::fit_rigid(plane, plane).degenerate);
}
