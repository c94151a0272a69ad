// detail::ImplicitContacts on a small chain: the constrained global step it
// returns satisfies the contact conditions it claims. Without friction: every
// gap >= 0, every force along the normal and pushing, force only where the
// gap is 0, and X solves A X = B with the forces in B. With Coulomb friction,
// at its fixed point: forces inside the cone, no slip where strictly inside,
// and on its boundary a force against the slip.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "deform/detail/shape_matching_implicit/contact.hpp"

namespace {

constexpr int kDim = 2;
constexpr int kN = 12;

struct Chain {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(kN, kN);
  Eigen::LDLT<Eigen::MatrixXd> ldlt;
  Chain() {
    for (int i = 0; i < kN; ++i) A(i, i) = 100.0;  // mass / dt^2
    for (int i = 0; i + 1 < kN; ++i) {            // springs, k = 1e3
      A(i, i) += 1e3, A(i + 1, i + 1) += 1e3;
      A(i, i + 1) -= 1e3, A(i + 1, i) -= 1e3;
    }
    ldlt.compute(A);
  }
  deform::Status solve(const double* b, double* x, int k) const {
    const Eigen::Map<const Eigen::MatrixXd> B(b, kN, k);
    Eigen::Map<Eigen::MatrixXd>(x, kN, k) = ldlt.solve(B);
    return deform::Status::Ok();
  }
};

/// A right-hand side whose unconstrained solution dips below y = 0 in the
/// middle and sweeps sideways.
Eigen::MatrixXd sagging(const Chain& c) {
  Eigen::MatrixXd X(kN, kDim);
  for (int i = 0; i < kN; ++i) X(i, 0) = 0.1 * i + 0.05, X(i, 1) = 0.02 - 0.06 * std::sin(M_PI * i / (kN - 1));
  return c.A * X;
}

using Given = deform::detail::ImplicitContacts<kDim>::Unconstrained;

/// How enforce() is driven: the columns of A^-1 a block solve takes, and
/// whether X enters as the exact unconstrained solution or a perturbed one.
struct Driver {
  int batch = 1;
  Given given = Given::Exact;
};

/// Runs `rounds` global steps with the same right-hand side B0 (as the
/// iterations of a step whose rotations have settled); returns B and X.
void enforce(const Chain& chain, const deform::detail::ContactHalfSpaces<kDim>& planes, double mu, int rounds,
             const Eigen::MatrixXd& B0, const Eigen::MatrixXd& anchor, Eigen::MatrixXd& B, Eigen::MatrixXd& X,
             Driver driver = {}) {
  deform::detail::ImplicitContacts<kDim> contacts;
  contacts.reset(kN, driver.batch);
  REQUIRE(contacts.batch() == driver.batch);
  const std::vector<char> skip(kN, 0);
  int widest = 0;  // the most columns one block solve was given
  auto columns = [&](const double* e, double* c, int k) {
    widest = std::max(widest, k);
    return chain.solve(e, c, k);
  };
  auto all = [&](const double* b, double* x) { return chain.solve(b, x, kDim); };
  for (int r = 0; r < rounds; ++r) {
    B = B0;
    X = chain.ldlt.solve(B);
    if (driver.given == Given::Approximate) X.col(1).array() -= 0.01;  // short of xu, as a partial solve leaves it
    REQUIRE(contacts.enforce(planes, skip.data(), anchor.data(), mu, 1e-12, driver.given, B.data(), X.data(), columns, all).ok());
  }
  CHECK(widest <= driver.batch);
  CHECK(contacts.residual_penetration() <= 1e-9);
}

/// The ground y >= 0.
deform::detail::ContactHalfSpaces<kDim> ground() {
  deform::detail::ContactHalfSpaces<kDim> planes;
  const double up[2] = {0.0, 1.0};
  planes.add(up, 0.0);
  return planes;
}

}  // namespace

TEST_CASE("implicit contacts without friction meet the complementarity conditions") {
  const Chain chain;
  const auto planes = ground();
  const Eigen::MatrixXd B0 = sagging(chain);
  REQUIRE(Eigen::MatrixXd(chain.ldlt.solve(B0)).col(1).minCoeff() < -0.02);  // it does cross the plane
  Eigen::MatrixXd B, X;
  const Eigen::MatrixXd anchor = Eigen::MatrixXd::Zero(kN, kDim);
  enforce(chain, planes, 0.0, 1, B0, anchor, B, X);
  CHECK((chain.A * X - B).cwiseAbs().maxCoeff() <= 1e-9);
  int touching = 0;
  for (int i = 0; i < kN; ++i) {
    const Eigen::Vector2d f = (B - B0).row(i).transpose();
    INFO("particle " << i);
    CHECK(X(i, 1) >= -1e-10);          // gap >= 0
    CHECK(std::abs(f.x()) <= 1e-9);    // along the normal
    CHECK(f.y() >= -1e-9);             // pushing
    if (f.y() > 1e-9) {  // only where it touches
      CHECK(std::abs(X(i, 1)) <= 1e-10);
      ++touching;
    }
  }
  CHECK(touching >= 3);
}

TEST_CASE("implicit contacts with Coulomb friction reach the Coulomb fixed point") {
  const Chain chain;
  const auto planes = ground();
  const Eigen::MatrixXd B0 = sagging(chain);
  Eigen::MatrixXd anchor(kN, kDim);  // the step started to the left: the chain slides right
  for (int i = 0; i < kN; ++i) anchor(i, 0) = 0.1 * i + 0.01 + 0.004 * i, anchor(i, 1) = 0.0;
  for (const double mu : {0.05, 0.3, 2.0}) {
    INFO("mu " << mu);
    Eigen::MatrixXd B, X;
    enforce(chain, planes, mu, 40, B0, anchor, B, X);
    CHECK((chain.A * X - B).cwiseAbs().maxCoeff() <= 1e-9);
    int sticking = 0, sliding = 0;
    for (int i = 0; i < kN; ++i) {
      INFO("particle " << i);
      const double fn = (B - B0)(i, 1), ft = (B - B0)(i, 0), slip = X(i, 0) - anchor(i, 0);
      CHECK(X(i, 1) >= -1e-10);
      CHECK(fn >= -1e-9);
      CHECK(std::abs(ft) <= mu * fn * (1 + 1e-6) + 1e-9);  // inside the cone
      if (fn <= 1e-9) continue;
      if (std::abs(ft) < mu * fn * (1 - 1e-6)) {
        CHECK(std::abs(slip) <= 1e-9);  // strictly inside: it sticks
        ++sticking;
      } else {
        CHECK(ft * slip <= 1e-12);  // on the boundary: against the slip
        ++sliding;
      }
    }
    if (mu >= 2.0) CHECK(sliding == 0);
    if (mu <= 0.05) CHECK(sticking == 0);
    CHECK(sticking + sliding >= 3);
  }
}

TEST_CASE("implicit contacts give the same step for every column batch and from an approximate unconstrained solution") {
  const Chain chain;
  const auto planes = ground();
  const Eigen::MatrixXd B0 = sagging(chain);
  const Eigen::MatrixXd anchor = Eigen::MatrixXd::Zero(kN, kDim);
  Eigen::MatrixXd B, X;
  enforce(chain, planes, 0.0, 1, B0, anchor, B, X);
  for (const Driver driver : {Driver{3, Given::Exact}, Driver{64, Given::Exact}, Driver{1, Given::Approximate}, Driver{4, Given::Approximate}}) {
    INFO("batch " << driver.batch << (driver.given == Given::Exact ? ", exact" : ", approximate"));
    Eigen::MatrixXd Bb, Xb;
    enforce(chain, planes, 0.0, 1, B0, anchor, Bb, Xb, driver);
    CHECK((Xb - X).cwiseAbs().maxCoeff() <= 1e-12);
    CHECK((Bb - B).cwiseAbs().maxCoeff() <= 1e-9);
  }
}
