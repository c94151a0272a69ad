// The accelerator interface of ARAP's solve loop (detail/arap/accelerator.hpp),
// driven by a copy of the loop's safeguard on a convex quadratic whose plain
// step is a majoriser step, as the local-global step is: every accelerator's
// accepted energies never rise, each reaches the minimum, and the
// accelerated ones get there in fewer iterations than the plain step.
#include <catch2/catch.hpp>

#include <deform/detail/arap/anderson_accelerator.hpp>
#include <deform/detail/arap/lbfgs.hpp>
#include <deform/detail/arap/nesterov.hpp>

#include <Eigen/Core>
#include <cmath>
#include <type_traits>
#include <vector>

namespace {

using deform::detail::ArapTrial;

/// E(x) = x^T A x - 2 b^T x, A = tridiag(-1, 2 + eps, -1); the plain step
/// G(y) = y - (A y - b) / (4 + eps) minimises the majoriser with Hessian
/// 2 (4 + eps) I >= 2 A.
struct Quadratic {
  double eps = 1e-3;
  int n = 200;
  std::vector<double> Ax(const double* x) const {
    std::vector<double> y(n);
    for (int i = 0; i < n; ++i) y[i] = (2 + eps) * x[i] - (i > 0 ? x[i - 1] : 0) - (i + 1 < n ? x[i + 1] : 0);
    return y;
  }
  double b(int i) const { return std::sin(0.1 * i); }
  double energy(const double* x) const {
    const std::vector<double> y = Ax(x);
    double e = 0;
    for (int i = 0; i < n; ++i) e += x[i] * y[i] - 2 * b(i) * x[i];
    return e;
  }
  void gradient(const double* x, double* grad) const {  // 2 (A x - b)
    const std::vector<double> y = Ax(x);
    for (int i = 0; i < n; ++i) grad[i] = 2 * (y[i] - b(i));
  }
  void plain_step(const std::vector<double>& x, std::vector<double>& g) const {
    const std::vector<double> y = Ax(x.data());
    for (int i = 0; i < n; ++i) g[i] = x[i] - (y[i] - b(i)) / (4 + eps);
  }
};

struct Outcome {
  int iterations = 0;
  int rejected = 0;
  bool monotone = true;
  double energy = 0;
};

/// The solve loop's accelerated iteration (ArapSolver::accelerated_step)
/// and its energy-tolerance stop.
template <class Acc>
Outcome run(Acc& acc, const Quadratic& q, int max_iterations) {
  constexpr bool with_gradient = std::is_same_v<Acc, deform::detail::Lbfgs<double>>;
  auto default_gradient = [&]() -> double* {
    if constexpr (with_gradient) return acc.gradient();
    return nullptr;
  };
  std::vector<double> x(q.n, 0.0), g(q.n, 0.0);
  auto evaluate = [&](const double* at, double* grad) {
    if (grad) q.gradient(at, grad);
    return q.energy(at);
  };
  Outcome out;
  acc.start();
  double E = evaluate(x.data(), default_gradient());
  for (int it = 0; it < max_iterations; ++it) {
    q.plain_step(x, g);
    double En = 0;
    bool taken = false;
    ArapTrial<double> t;
    if (acc.propose(x, g, E, t)) {
      do {
        En = evaluate(t.point, t.gradient ? t.gradient : default_gradient());
        if (!t.guarded || En <= t.accept_below) {
          acc.accept(x);
          taken = true;
          break;
        }
      } while (acc.retry(x, t));
    }
    if (!taken) {
      ++out.rejected;
      acc.reject(x, g);
      En = evaluate(x.data(), default_gradient());
    }
    out.monotone = out.monotone && En <= E + 1e-12 * std::abs(E);
    out.iterations = it + 1;
    const double drop = E - En;
    E = En;
    if (drop <= 1e-12 * std::abs(E)) {
      if (acc.restart_if_momentum()) continue;
      break;
    }
  }
  out.energy = E;
  return out;
}

/// The minimum, -b^T A^-1 b: A x = b by the tridiagonal (Thomas) elimination.
double minimum_energy(const Quadratic& q) {
  std::vector<double> c(q.n), d(q.n);
  const double a = 2 + q.eps;
  c[0] = -1 / a;
  d[0] = q.b(0) / a;
  for (int i = 1; i < q.n; ++i) {
    const double m = a + c[i - 1];
    c[i] = -1 / m;
    d[i] = (q.b(i) + d[i - 1]) / m;
  }
  for (int i = q.n - 2; i >= 0; --i) d[i] -= c[i] * d[i + 1];
  double e = 0;
  for (int i = 0; i < q.n; ++i) e -= q.b(i) * d[i];
  return e;
}

}  // namespace

TEST_CASE("every ARAP accelerator keeps the energy monotone and beats the plain step", "[arap][accelerator]") {
  const Quadratic q;
  const double E_min = minimum_energy(q);
  const int cap = 200000;
  deform::detail::PlainStep<double> plain;
  const Outcome base = run(plain, q, cap);
  CHECK(base.rejected == 0);  // the plain step is never guarded
  CHECK(base.monotone);
  CHECK(std::abs(base.energy - E_min) <= 1e-6 * std::abs(E_min));

  deform::detail::ArapAnderson<double> anderson;
  anderson.init(q.n, 5);
  deform::detail::Lbfgs<double> lbfgs;
  lbfgs.init(q.n, 5, 1);
  deform::detail::Nesterov<double> nesterov;
  nesterov.init(q.n, 1);
  const Outcome results[] = {run(anderson, q, cap), run(lbfgs, q, cap), run(nesterov, q, cap)};
  const char* names[] = {"Anderson", "L-BFGS", "Nesterov"};
  for (int k = 0; k < 3; ++k) {
    INFO(names[k] << ": " << results[k].iterations << " iterations (plain " << base.iterations << "), "
                  << results[k].rejected << " rejected, energy " << results[k].energy << " vs " << E_min);
    CHECK(results[k].monotone);
    CHECK(std::abs(results[k].energy - E_min) <= 1e-6 * std::abs(E_min));
    CHECK(results[k].iterations * 10 < base.iterations);
  }
}

TEST_CASE("Anderson restarts its window after two rejections in a row", "[arap][accelerator]") {
  deform::detail::ArapAnderson<double> acc;
  acc.init(3, 4);
  acc.start();
  std::vector<double> x{0, 0, 0}, g{1, 1, 1};
  ArapTrial<double> t;
  // The first proposal of a fresh window is the plain image itself.
  REQUIRE(acc.propose(x, g, 0.0, t));
  CHECK(x == g);
  acc.accept(x);
  // Two iterations whose extrapolations are turned down: x falls back to g each time.
  for (int k = 0; k < 2; ++k) {
    std::vector<double> g2{2.0 + k, 3.0 - k, 1.5};
    acc.propose(x, g2, 0.0, t);
    acc.reject(x, g2);
    CHECK(x == g2);
  }
  // After the second rejection the window is empty: the next proposal is plain again.
  std::vector<double> g3{0.5, 0.25, 4};
  REQUIRE(acc.propose(x, g3, 0.0, t));
  CHECK(x == g3);
}
