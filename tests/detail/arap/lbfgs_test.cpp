// detail::Lbfgs against a dense evaluation of the same compact form
// (Byrd, Nocedal & Schnabel 1994, eq. 3.1) on a convex quadratic, where the
// class takes the old pairs' s.y and z.y from differences of its running
// sums and the reference takes every product directly.
#include <catch2/catch.hpp>

#include <deform/detail/arap/lbfgs.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace {

using Vec = Eigen::VectorXd;

/// E(x) = x^T A x - 2 b^T x with A = tridiag(-1, 2 + d_i, -1): gradient
/// 2 (A x - b). The "global step" uses P = diag(A) instead of A, so that
/// the plain step f = -(2P)^-1 grad is not Newton's and the pairs matter.
struct Quadratic {
  Vec diag, b;
  Vec gradient(const Vec& x) const {
    const Eigen::Index n = x.size();
    Vec Ax = diag.cwiseProduct(x);
    for (Eigen::Index i = 0; i + 1 < n; ++i) Ax(i) -= x(i + 1), Ax(i + 1) -= x(i);
    return 2.0 * (Ax - b);
  }
  Vec plain_step(const Vec& grad) const { return -grad.cwiseQuotient(2.0 * diag); }
};

Vec rounded(const Vec& v) { return v.cast<float>().cast<double>(); }

/// d = f - S p + Z c, c = R^-1 a, p = R^-T ((D + Y^T Z) c - b), from the
/// pairs (oldest first): R_ij = s_i.y_j (i <= j), (Y^T Z)_ij = z_min.y_max
/// (the class fills it when the newer pair arrives), a = S^T grad, b = Z^T grad.
Vec reference_direction(const std::vector<Vec>& S, const std::vector<Vec>& Z, const std::vector<Vec>& Y,
                        const Vec& grad, const Vec& f) {
  const int k = static_cast<int>(S.size());
  if (k == 0) return f;
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(k, k), YZ(k, k);
  Vec a(k), b(k);
  for (int i = 0; i < k; ++i) {
    a(i) = S[i].dot(grad);
    b(i) = Z[i].dot(grad);
    for (int j = 0; j < k; ++j) {
      if (i <= j) R(i, j) = S[i].dot(Y[j]);
      YZ(i, j) = Z[std::min(i, j)].dot(Y[std::max(i, j)]);
    }
  }
  const Vec c = R.triangularView<Eigen::Upper>().solve(a);
  Vec w = YZ * c - b;
  w.array() += R.diagonal().array() * c.array();
  const Vec p = R.triangularView<Eigen::Upper>().transpose().solve(w);
  Vec d = f;
  for (int i = 0; i < k; ++i) d += Z[i] * c(i) - S[i] * p(i);
  return d;
}

}  // namespace

TEST_CASE("L-BFGS: directions equal the dense compact form of the same pairs") {
  constexpr int kMemory = 3;
  for (int threads : {1, 2}) {
    for (const Eigen::Index n : {Eigen::Index(500), Eigen::Index(6000)}) {  // one thread, and two from 2048
      CAPTURE(threads, n);
      std::mt19937 rng(11);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      Quadratic q{Vec(n), Vec(n)};
      for (Eigen::Index i = 0; i < n; ++i) q.diag(i) = 2.0 + 3.0 * u(rng), q.b(i) = u(rng) - 0.5;
      deform::detail::Lbfgs<double> lbfgs;
      lbfgs.init(n, kMemory, threads);

      std::vector<double> x(static_cast<std::size_t>(n), 0.0);
      Vec xv = Vec::Zero(n), grad = q.gradient(xv);
      std::copy(grad.data(), grad.data() + n, lbfgs.gradient());
      std::vector<Vec> S, Z, Y;  // pairs, oldest first, as the class stores them (s and z in float)
      Vec x_prev, grad_prev, f_prev;
      for (int it = 0; it < 10; ++it) {
        const Vec f = q.plain_step(grad);
        if (it > 0) {
          S.push_back(rounded(xv - x_prev));
          Z.push_back(rounded(f_prev - f));
          Y.push_back(grad - grad_prev);
          if (static_cast<int>(S.size()) > kMemory) S.erase(S.begin()), Z.erase(Z.begin()), Y.erase(Y.begin());
        }
        const Vec g = xv + f;  // the plain local-global step's point, G(x)
        const double slope = lbfgs.direction(x.data(), g.data());
        const Vec d = reference_direction(S, Z, Y, grad, f);
        const Eigen::Map<const Vec> trial(lbfgs.trial(), n);
        REQUIRE((trial - xv - d).norm() <= 1e-9 * d.norm());
        CHECK(slope == Approx(grad.dot(d)).epsilon(1e-9));
        CHECK(slope < 0);  // a descent direction on a convex quadratic

        // Full steps (the caller's line search is not under test).
        const Vec x_next = trial;
        const Vec grad_next = q.gradient(x_next);
        std::copy(grad_next.data(), grad_next.data() + n, lbfgs.trial_gradient());
        lbfgs.accept(x);
        x_prev = xv, grad_prev = grad, f_prev = f;
        xv = x_next, grad = grad_next;
        REQUIRE(std::equal(x.begin(), x.end(), xv.data()));
      }
      // The last pairs are kMemory deep, so the comparison covered a full, wrapped history.
      CHECK(S.size() == static_cast<std::size_t>(kMemory));
    }
  }
}
