// detail::Nesterov: the extrapolation against its formula, and the scheme
// with function restart on an ill-conditioned convex quadratic, where
// momentum must beat the plain preconditioned gradient step by the square
// root of the condition number's order.
#include <catch2/catch.hpp>

#include <deform/detail/arap/nesterov.hpp>

#include <Eigen/Core>
#include <cmath>
#include <vector>

namespace {

using Vec = Eigen::VectorXd;

/// E(x) = x^T A x - 2 b^T x, A = tridiag(-1, 2 + eps, -1) (a 1D Laplacian
/// made definite). The plain step minimises the majoriser with Hessian
/// 2 (4 + eps) I >= 2 A, as the local-global step minimises E(., R(y)):
/// G(y) = y - (A y - b) / (4 + eps), rate 1 - lambda_min(A) / (4 + eps).
struct Quadratic {
  double eps;
  Vec b;
  Vec apply(const Vec& x) const {
    const Eigen::Index n = x.size();
    Vec Ax = (2 + eps) * x;
    for (Eigen::Index i = 0; i + 1 < n; ++i) Ax(i) -= x(i + 1), Ax(i + 1) -= x(i);
    return Ax;
  }
  double energy(const Vec& x) const { return x.dot(apply(x)) - 2 * b.dot(x); }
  Vec plain(const Vec& y) const { return y - (apply(y) - b) / (4 + eps); }
};

/// Iterations until a step lowers E by at most tol |E|: plain steps, or
/// Nesterov's with the solver's restart rule and its plain-step check.
int iterations_to(const Quadratic& q, bool momentum, double tol, Vec& x_out, int* restarts = nullptr) {
  const Eigen::Index n = q.b.size();
  deform::detail::Nesterov<double> nesterov;
  nesterov.init(n, 1);
  std::vector<double> y(static_cast<std::size_t>(n), 0.0), g(y);
  double E = 0;  // E(0)
  for (int it = 1; it <= 100000; ++it) {
    const Vec gv = q.plain(Eigen::Map<const Vec>(y.data(), n));
    bool accelerated = false;
    if (momentum) {
      Eigen::Map<Vec>(g.data(), n) = gv;
      accelerated = nesterov.extrapolate(g, y.data()) > 0;
    } else {
      Eigen::Map<Vec>(y.data(), n) = gv;
    }
    double En = q.energy(Eigen::Map<const Vec>(y.data(), n));
    if (accelerated && !(En <= E)) {
      nesterov.fall_back(y);
      if (restarts) ++*restarts;
      accelerated = false;
      En = q.energy(Eigen::Map<const Vec>(y.data(), n));
      CHECK(Eigen::Map<const Vec>(y.data(), n) == gv);  // the fallback is the plain step
    }
    CHECK(En <= E);
    const double drop = E - En;
    E = En;
    if (drop <= tol * std::abs(E + drop)) {
      if (accelerated) {
        nesterov.restart();
        continue;
      }
      x_out = Eigen::Map<const Vec>(y.data(), n);
      return it;
    }
  }
  return -1;
}

}  // namespace

TEST_CASE("Nesterov extrapolation: y = g + k / (k + 3) (g - x_prev), restart, fall back") {
  deform::detail::Nesterov<double> nesterov;
  nesterov.init(3, 1);
  std::vector<double> g = {1, 2, 3}, y(3, -7.0);
  CHECK(nesterov.extrapolate(g, y.data()) == 0);  // first step: y = g, x_prev unread
  CHECK(y == std::vector<double>{1, 2, 3});
  g = {2, 2, 5};
  CHECK(nesterov.extrapolate(g, y.data()) == 0.25);
  CHECK(y == std::vector<double>{2.25, 2, 5.5});
  CHECK(g == std::vector<double>{1, 2, 3});  // g got the old iterate's storage
  g = {3, 1, 5};
  CHECK(nesterov.extrapolate(g, y.data()) == Approx(2.0 / 5));
  CHECK(y[0] == Approx(3.4));
  CHECK(y[1] == Approx(0.6));
  CHECK(y[2] == Approx(5));
  nesterov.fall_back(y);  // y = the last plain iterate; the next beta is 0
  CHECK(y == std::vector<double>{3, 1, 5});
  g = {9, 9, 9};
  CHECK(nesterov.extrapolate(g, y.data()) == 0);
  CHECK(y == std::vector<double>{9, 9, 9});
}

TEST_CASE("Nesterov with restart: monotone, far fewer iterations than plain, ends no higher") {
  for (const double eps : {1e-2, 1e-3}) {
    Quadratic q{eps, Vec::Zero(200)};
    for (Eigen::Index i = 0; i < 200; ++i) q.b(i) = std::sin(0.05 * static_cast<double>(i)) + 0.3;
    Vec xp, xn;
    int restarts = 0;
    const int plain = iterations_to(q, false, 1e-10, xp);
    const int fast = iterations_to(q, true, 1e-10, xn, &restarts);
    INFO("eps " << eps << ": plain " << plain << ", Nesterov " << fast << " (restarts " << restarts << ")");
    REQUIRE(plain > 0);
    REQUIRE(fast > 0);
    // Plain's rate is ~1 - eps / 4, momentum's ~1 - sqrt(eps) / 2: at least
    // 4x (eps 1e-2) and 10x (1e-3) fewer.
    CHECK(fast * (eps > 5e-3 ? 4 : 10) <= plain);
    // Both stop on a plain step's drop; Nesterov ends at least as low.
    CHECK(q.energy(xn) <= q.energy(xp) + 1e-12 * std::abs(q.energy(xp)));
  }
}
