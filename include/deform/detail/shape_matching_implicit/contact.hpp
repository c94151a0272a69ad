// Contact inside the implicit shape-matching solve: each global step is the
// exact minimiser of the incremental potential over the contact half-spaces
// n_a . x_i >= d_a (the ground and the contact planes), instead of a
// projection after an unconstrained solve, which the solve never sees.
//
// With the rotations of the local step fixed, the global step is the QP
//   min 1/2 x^T (A (x) I) x - b^T x   s.t.  n_a . x_{i_a} >= d_a,
// whose KKT conditions are x = A^-1 (b + sum_a lambda_a e_{i_a} n_a^T) with
// the contact forces lambda >= 0 and the linear complementarity problem
//   g = q + S lambda >= 0,  lambda >= 0,  lambda . g = 0,
// where q_a = n_a . xu_{i_a} - d_a is the gap at the unconstrained solution
// xu = A^-1 b and S_ab = (A^-1)_{i_a i_b} (n_a . n_b) is the Delassus
// operator of the contacts (Moreau 1988). S is symmetric positive
// definite for contacts at distinct particles or with independent normals,
// so the LCP has one solution, which block principal pivoting (Judice &
// Pires 1994) finds, warm-started from the previous solve's active set. Its
// entries of A^-1 come from the columns A^-1 e_i of the particles that meet
// a plane, solved together in blocks (one multi-column solve costs far less
// than as many single ones), kept for as long as the system is (reset()
// when it changes).
//
// Because the global step stays an exact minimiser over the feasible set and
// the local step an exact minimiser over the rotations, the incremental
// potential never rises across the iterations of a step (Bouaziz et al.
// 2014, Sec. 4, with the constraint set of their Eq. 8 made a half-space).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

#include "deform/status.hpp"

namespace deform {
namespace detail {

/// Contact half-spaces n . x >= d in the coordinates of the solve.
template <int Dim>
struct ContactHalfSpaces {
  std::vector<double> normal;   ///< planes by Dim, unit normals
  std::vector<double> tangent;  ///< planes by (Dim - 1) by Dim: an orthonormal basis of each plane
  std::vector<double> offset;   ///< per plane: d
  int count() const noexcept { return static_cast<int>(offset.size()); }
  void clear() noexcept { normal.clear(), tangent.clear(), offset.clear(); }
  /// Adds n . x >= d (n of unit length).
  void add(const double* n, double d) {
    for (int k = 0; k < Dim; ++k) normal.push_back(n[k]);
    offset.push_back(d);
    if constexpr (Dim == 2) {
      tangent.push_back(-n[1]), tangent.push_back(n[0]);
    } else {
      // t1: n x (the axis least aligned with n), t2 = n x t1
      const int axis = std::abs(n[0]) <= std::abs(n[1]) && std::abs(n[0]) <= std::abs(n[2]) ? 0 : std::abs(n[1]) <= std::abs(n[2]) ? 1 : 2;
      double e[3] = {0, 0, 0};
      e[axis] = 1;
      double t1[3] = {n[1] * e[2] - n[2] * e[1], n[2] * e[0] - n[0] * e[2], n[0] * e[1] - n[1] * e[0]};
      const double len = std::sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
      for (double& v : t1) v /= len;
      const double t2[3] = {n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]};
      for (int k = 0; k < 3; ++k) tangent.push_back(t1[k]);
      for (int k = 0; k < 3; ++k) tangent.push_back(t2[k]);
    }
  }
};

/// The contact part of the implicit global step (see the file comment).
/// Positions are n by Dim, column-major (the layout of the solve).
///
/// Friction (Coulomb, coefficient mu): a sticking contact adds the equality
/// constraints t . x_i = t . anchor_i along the plane's tangents (the
/// particle does not slide during the step), whose forces lambda_t are free
/// in sign; when |lambda_t| > mu lambda_n it slides instead, under the known
/// force -mu lambda_n s / |s| against its slip s, and sticks again when the
/// slip turns. With friction the step has no potential: the iteration seeks
/// the fixed point where every contact obeys Coulomb's law (sticking inside
/// the cone, sliding on its boundary against the slip) and the rest of the
/// step is the minimiser given those forces.
template <int Dim>
class ImplicitContacts {
 public:
  /// Forgets the kept entries of A^-1 (the system changed) for n particles;
  /// the columns of new contact particles are then solved up to `batch` at
  /// a time (>= 1).
  void reset(int n, int batch) {
    batch = std::max(1, batch);
    if (n != n_ || batch != batch_) units_.clear(), columns_.clear();  // sized by the first contact
    n_ = n;
    batch_ = batch;
    slot_.assign(static_cast<std::size_t>(n), -1);
    particles_.clear();
    inverse_.clear();
    capacity_ = 0;
    contacts_.clear();
    factored_.clear();
  }
  /// For a change of planes: drops the kept contacts (they name planes by index), keeps A^-1's columns.
  void forget_contacts() {
    contacts_.clear();
    factored_.clear();
  }
  /// Columns a block solve of enforce()'s solve_columns receives at most.
  int batch() const noexcept { return batch_; }

  /// Contacts with a positive normal force after the last enforce().
  int active_contacts() const noexcept { return static_cast<int>(contacts_.size()); }
  /// Largest penetration (d - n . x > 0) left after the last enforce().
  double residual_penetration() const noexcept { return residual_; }

  /// What X holds on entry to enforce(): xu = A^-1 B, or an approximation
  /// of it (a partial CG solve), which enforce() first solves exactly when a
  /// contact is in play: the contact forces are found from the gaps at xu.
  enum class Unconstrained { Exact, Approximate };

  /// X holds xu (`given` says how exactly) on entry (B the unconstrained
  /// right-hand side, both n by Dim column-major). On exit B holds B plus
  /// the contact forces and X its solution. skip[i]: particle i is fixed (pinned) and takes no
  /// contact. anchor: n by Dim, where each particle started the step (the
  /// sticking positions). mu: the Coulomb coefficient (0: frictionless).
  /// solve_columns(E, C, k): C = A^-1 E for the first k <= batch() unit
  /// columns (E and C n by batch() column-major; the columns past k are 0 in
  /// E and may be solved too); solve(B, X): X = A^-1 B for Dim columns.
  /// tol: the gap below which a particle counts as touching. With no contact
  /// in play (none kept from the last call, none violated at X) X is left as
  /// it is and nothing is solved.
  template <class SolveColumns, class Solve>
  Status enforce(const ContactHalfSpaces<Dim>& planes, const char* skip, const double* anchor, double mu, double tol,
                 Unconstrained given, double* B, double* X, SolveColumns&& solve_columns, Solve&& solve) {
    residual_ = 0;
    if (planes.count() == 0) return Status::Ok();
    planes_ = &planes;
    anchor_ = anchor;
    mu_rows_ = mu > 0;
    for (Contact& c : contacts_) c.force_n = 0, c.applied_n = 0, c.applied_t.fill(0.0), c.sliding = c.sliding && mu > 0;
    add_violated(skip, X, -tol);
    if (contacts_.empty()) return measure_penetration(skip, X), Status::Ok();  // none in play: X stands as it is
    if (given == Unconstrained::Approximate) {
      if (Status s = solve(B, X); !s.ok()) return s;
      add_violated(skip, X, -tol);
    }
    for (int round = 0; round < kMaxRounds; ++round) {
      if (Status s = know_particles(solve_columns); !s.ok()) return s;
      if (Status s = solve_lcp(X, tol); !s.ok()) return s;
      bool changed = mu > 0 && coulomb(mu, X);
      // B += the change of every contact force since the last solve
      for (Contact& c : contacts_) {
        double f[Dim];
        force_of(c, mu, f);
        const double* nrm = &planes.normal[c.plane * Dim];
        for (int d = 0; d < Dim; ++d) {
          const double total = f[d] + c.force_n * nrm[d];
          const double delta = total - (c.applied_t[d] + c.applied_n * nrm[d]);
          B[static_cast<std::size_t>(d) * n_ + c.particle] += delta;
          c.applied_t[d] = f[d];
        }
        c.applied_n = c.force_n;
      }
      if (Status s = solve(B, X); !s.ok()) return s;
      const std::size_t before = contacts_.size();
      add_violated(skip, X, -tol);
      if (contacts_.size() == before && !changed) break;
    }
    // contacts that neither push nor were just added leave the set
    std::size_t kept = 0;
    for (const Contact& c : contacts_)
      if (c.applied_n > 0) contacts_[kept] = c, contacts_[kept++].warm = true;
    contacts_.resize(kept);
    measure_penetration(skip, X);
    return Status::Ok();
  }

  /// Bytes held: the kept entries of A^-1 and the block solves' columns.
  std::size_t memory_bytes() const noexcept { return sizeof(double) * (inverse_.size() + units_.size() + columns_.size()); }

 private:
  static constexpr int kMaxRounds = 8;          // solves with new contacts or slip changes in one global step
  static constexpr double kRegularise = 1e-12;  // relative diagonal shift of S (parallel planes at one particle)

  struct Contact {
    int particle;
    int plane;
    bool sliding;
    bool warm;                          // pushed at the end of the last enforce()
    double force_n;                     // normal force of the last LCP
    double applied_n;                   // normal force in B
    std::array<double, Dim> applied_t;  // tangential force in B
    std::array<double, Dim - 1> stick;  // sticking forces along the tangents (last LCP)
    std::array<double, Dim> slide;      // sliding force (unit direction; times mu force_n)
  };
  /// One row of the LCP: the normal of contact c, or its tangent k (sticking).
  struct Row {
    int contact;
    int axis;  // 0: normal (force >= 0); 1..Dim-1: tangent axis - 1 (free sign)
    int particle, plane;  // of the contact: what the row's Delassus entries depend on
    bool operator==(const Row& o) const noexcept { return particle == o.particle && plane == o.plane && axis == o.axis; }
  };

  const double* direction(const Row& r) const {
    const Contact& c = contacts_[r.contact];
    return r.axis == 0 ? &planes_->normal[c.plane * Dim] : &planes_->tangent[(c.plane * (Dim - 1) + r.axis - 1) * Dim];
  }
  double along(const double* u, const double* X, int i) const {
    double v = 0;
    for (int d = 0; d < Dim; ++d) v += u[d] * X[static_cast<std::size_t>(d) * n_ + i];
    return v;
  }
  double gap(int p, const double* X, int i) const { return along(&planes_->normal[p * Dim], X, i) - planes_->offset[p]; }
  /// Constraint value of row r at X: the gap (normal) or the slip (tangent).
  double value(const Row& r, const double* X) const {
    const Contact& c = contacts_[r.contact];
    if (r.axis == 0) return gap(c.plane, X, c.particle);
    const double* u = direction(r);
    return along(u, X, c.particle) - along(u, anchor_, c.particle);
  }

  void measure_penetration(const char* skip, const double* X) {
    residual_ = 0;
    for (int i = 0; i < n_; ++i)
      if (!skip[i])
        for (int p = 0; p < planes_->count(); ++p) residual_ = std::max(residual_, -gap(p, X, i));
  }

  void add_violated(const char* skip, const double* X, double below) {
    for (int i = 0; i < n_; ++i) {
      if (skip[i]) continue;
      for (int p = 0; p < planes_->count(); ++p) {
        if (gap(p, X, i) >= below) continue;
        bool known = false;
        for (const Contact& c : contacts_) known = known || (c.particle == i && c.plane == p);
        if (known) continue;
        Contact c{};
        c.particle = i, c.plane = p;
        contacts_.push_back(c);
      }
    }
  }

  /// Entries of A^-1 between every contact particle and every known one:
  /// the new particles' columns, batch_ at a time.
  template <class SolveColumns>
  Status know_particles(SolveColumns& solve_columns) {
    fresh_.clear();
    for (const Contact& c : contacts_)  // -2: queued (a particle may touch two planes)
      if (slot_[c.particle] == -1) slot_[c.particle] = -2, fresh_.push_back(c.particle);
    if (fresh_.empty()) return Status::Ok();
    const std::size_t n = static_cast<std::size_t>(n_), batch = static_cast<std::size_t>(batch_);
    if (units_.empty()) units_.assign(n * batch, 0.0), columns_.assign(n * batch, 0.0);
    for (std::size_t first = 0; first < fresh_.size(); first += batch) {
      const std::size_t k = std::min(batch, fresh_.size() - first);
      for (std::size_t j = 0; j < k; ++j) units_[j * n + fresh_[first + j]] = 1.0;
      const Status s = solve_columns(units_.data(), columns_.data(), static_cast<int>(k));
      for (std::size_t j = 0; j < k; ++j) units_[j * n + fresh_[first + j]] = 0.0;
      if (!s.ok()) {
        for (std::size_t r = first; r < fresh_.size(); ++r) slot_[fresh_[r]] = -1;
        return s;
      }
      for (std::size_t j = 0; j < k; ++j) {
        const int i = fresh_[first + j];
        const int slot = static_cast<int>(particles_.size());
        if (slot == capacity_) grow();
        particles_.push_back(i);
        slot_[i] = slot;
        const double* column = &columns_[j * n];
        for (int m = 0; m <= slot; ++m) {
          const double v = column[particles_[m]];
          inverse_[static_cast<std::size_t>(slot) * capacity_ + m] = v;
          inverse_[static_cast<std::size_t>(m) * capacity_ + slot] = v;
        }
      }
    }
    return Status::Ok();
  }

  void grow() {
    const int cap = std::max(16, 2 * capacity_);
    std::vector<double> bigger(static_cast<std::size_t>(cap) * cap, 0.0);
    for (int r = 0; r < capacity_; ++r)
      std::copy(inverse_.begin() + static_cast<std::ptrdiff_t>(r) * capacity_,
                inverse_.begin() + static_cast<std::ptrdiff_t>(r + 1) * capacity_, bigger.begin() + static_cast<std::ptrdiff_t>(r) * cap);
    inverse_.swap(bigger);
    capacity_ = cap;
  }

  /// S_ab = (A^-1)_{i_a i_b} (u_a . u_b).
  double delassus(const Row& a, const Row& b) const {
    const double *ua = direction(a), *ub = direction(b);
    double uu = 0;
    for (int d = 0; d < Dim; ++d) uu += ua[d] * ub[d];
    if (uu == 0) return 0;
    const int ia = contacts_[a.contact].particle, ib = contacts_[b.contact].particle;
    return uu * inverse_[static_cast<std::size_t>(slot_[ia]) * capacity_ + slot_[ib]];
  }

  /// Force of contact c other than its LCP normal force: the sliding
  /// friction, or the sticking forces along the tangents.
  void force_of(const Contact& c, double mu, double* f) const {
    for (int d = 0; d < Dim; ++d) f[d] = 0;
    if (mu <= 0) return;
    if (c.sliding) {
      for (int d = 0; d < Dim; ++d) f[d] = mu * c.force_n * c.slide[d];
      return;
    }
    for (int k = 0; k < Dim - 1; ++k) {
      const double* t = &planes_->tangent[(c.plane * (Dim - 1) + k) * Dim];
      for (int d = 0; d < Dim; ++d) f[d] += c.stick[k] * t[d];
    }
  }

  /// Coulomb's law on the last LCP: a sticking contact whose tangential force
  /// leaves the cone slides (along that force, capped); a sliding one whose
  /// slip no longer opposes its force sticks. Sliding directions follow the
  /// slip. True when a contact changed state.
  bool coulomb(double mu, const double* X) {
    bool changed = false;
    for (std::size_t ci = 0; ci < contacts_.size(); ++ci) {
      Contact& c = contacts_[ci];
      if (c.force_n <= 0) {  // no normal force, no friction: the contact is leaving
        if (!c.sliding) c.sliding = true, c.slide.fill(0.0), changed = true;
        continue;
      }
      if (!c.sliding) {
        double t2 = 0;
        for (int k = 0; k < Dim - 1; ++k) t2 += c.stick[k] * c.stick[k];
        if (t2 > (mu * c.force_n) * (mu * c.force_n) * (1 + 1e-9)) {
          const double len = std::sqrt(t2);
          for (int d = 0; d < Dim; ++d) c.slide[d] = 0;
          for (int k = 0; k < Dim - 1; ++k) {
            const double* t = &planes_->tangent[(c.plane * (Dim - 1) + k) * Dim];
            for (int d = 0; d < Dim; ++d) c.slide[d] += c.stick[k] / len * t[d];
          }
          c.sliding = true;
          changed = true;
        }
        continue;
      }
      // slip during the step, along the plane
      double s[Dim], s2 = 0, sf = 0;
      const double* nrm = &planes_->normal[c.plane * Dim];
      double sn = 0;
      for (int d = 0; d < Dim; ++d) s[d] = X[static_cast<std::size_t>(d) * n_ + c.particle] - anchor_[static_cast<std::size_t>(d) * n_ + c.particle];
      for (int d = 0; d < Dim; ++d) sn += s[d] * nrm[d];
      for (int d = 0; d < Dim; ++d) s[d] -= sn * nrm[d], s2 += s[d] * s[d], sf += s[d] * c.slide[d];
      if (!(sf < 0)) {  // the force no longer opposes the slip: the contact holds
        c.sliding = false;
        for (double& v : c.stick) v = 0;
        changed = true;
        continue;
      }
      const double len = std::sqrt(s2);
      for (int d = 0; d < Dim; ++d) c.slide[d] = -s[d] / len;
    }
    return changed;
  }

  /// Cholesky of S over the passive rows (Eigen's in-place LLT on factor_,
  /// which then holds L in its lower triangle), reused while they are the same.
  bool factor_passive() {
    if (passive_rows_.empty()) return true;
    if (passive_rows_ == factored_) return factored_ok_;
    const Eigen::Index m = static_cast<Eigen::Index>(passive_rows_.size());
    factor_.resize(static_cast<std::size_t>(m * m));
    Eigen::Map<Eigen::MatrixXd> S(factor_.data(), m, m);
    for (Eigen::Index c = 0; c < m; ++c) {
      for (Eigen::Index r = c; r < m; ++r) S(r, c) = delassus(passive_rows_[r], passive_rows_[c]);
      S(c, c) = S(c, c) * (1 + kRegularise) + 1e-300;
    }
    factored_ = passive_rows_;
    const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(S);
    factored_ok_ = llt.info() == Eigen::Success;
    return factored_ok_;
  }

  /// trial = the solution of S_PP s = -q_P (0 off P).
  bool solve_passive() {
    list_passive();
    if (!factor_passive()) return false;
    const Eigen::Index m = static_cast<Eigen::Index>(passive_rows_.size());
    rhs_.resize(static_cast<std::size_t>(m));
    for (Eigen::Index r = 0; r < m; ++r) rhs_[r] = -q_[passive_index_[r]];
    const Eigen::Map<const Eigen::MatrixXd> L(factor_.data(), m, m);
    Eigen::Map<Eigen::VectorXd> x(rhs_.data(), m);
    L.triangularView<Eigen::Lower>().solveInPlace(x);
    L.triangularView<Eigen::Lower>().transpose().solveInPlace(x);
    std::fill(trial_.begin(), trial_.end(), 0.0);
    for (Eigen::Index r = 0; r < m; ++r) trial_[passive_index_[r]] = rhs_[r];
    return true;
  }

  void list_passive() {
    passive_rows_.clear();
    passive_index_.clear();
    for (std::size_t a = 0; a < rows_.size(); ++a)
      if (passive_[a]) passive_rows_.push_back(rows_[a]), passive_index_.push_back(a);
  }

  /// The LCP over the contacts' rows (block principal pivoting; the sticking
  /// rows along the tangents are free and always passive); sets each
  /// contact's normal and sticking forces. X: the solution for the forces now in B.
  Status solve_lcp(const double* X, double tol) {
    rows_.clear();
    for (std::size_t c = 0; c < contacts_.size(); ++c) {
      const int i = contacts_[c].particle, p = contacts_[c].plane;
      rows_.push_back({static_cast<int>(c), 0, i, p});
      if (!contacts_[c].sliding && mu_rows_)
        for (int k = 1; k < Dim; ++k) rows_.push_back({static_cast<int>(c), k, i, p});
    }
    const std::size_t m = rows_.size();
    // q = the constraint values at xu: at X less S times the forces in B
    q_.assign(m, 0.0);
    applied_.assign(m, 0.0);
    for (std::size_t a = 0; a < m; ++a) {
      const Contact& c = contacts_[rows_[a].contact];
      applied_[a] = rows_[a].axis == 0 ? c.applied_n : dot_tangent(c, rows_[a].axis - 1, c.applied_t.data());
    }
    for (std::size_t a = 0; a < m; ++a) {
      double v = value(rows_[a], X);
      for (std::size_t b = 0; b < m; ++b)
        if (applied_[b] != 0) v -= delassus(rows_[a], rows_[b]) * applied_[b];
      // a sliding contact's friction is a known force: its effect is in X already
      q_[a] = v;
    }
    lambda_.assign(m, 0.0);
    trial_.assign(m, 0.0);
    passive_.assign(m, 0);
    // warm start: the free rows and the normals that pushed last time
    for (std::size_t a = 0; a < m; ++a)
      passive_[a] = rows_[a].axis != 0 || contacts_[rows_[a].contact].applied_n > 0 || contacts_[rows_[a].contact].warm;
    // Block principal pivoting (Judice & Pires 1994): solve on the passive
    // rows, then move every infeasible row across at once (a passive normal
    // that would pull, an inactive one with a negative gap); when that stops
    // reducing the infeasible count, move only the last one (Murty's rule,
    // finite for the positive definite S).
    const double force_tol = 1e-14;
    std::size_t best = m + 1;
    int backup = 3;
    for (std::size_t pivot = 0; pivot < 10 * m + 20; ++pivot) {
      if (!solve_passive()) return Status::numerical_issue("implicit contact: the contacts' Delassus matrix is not positive definite");
      join_.clear();
      for (std::size_t a = 0; a < m; ++a) {
        if (rows_[a].axis != 0) continue;  // free rows stay
        if (passive_[a]) {
          if (trial_[a] < -force_tol) join_.push_back(a);
          continue;
        }
        double g = q_[a];
        for (std::size_t b = 0; b < m; ++b)
          if (trial_[b] != 0) g += delassus(rows_[a], rows_[b]) * trial_[b];
        if (g < -tol) join_.push_back(a);
      }
      if (join_.empty()) break;
      if (join_.size() < best) {
        best = join_.size(), backup = 3;
      } else if (backup > 0) {
        --backup;
      } else {
        join_.erase(join_.begin(), join_.end() - 1);
      }
      for (const std::size_t a : join_) passive_[a] = !passive_[a];
    }
    for (std::size_t a = 0; a < m; ++a) lambda_[a] = rows_[a].axis != 0 ? trial_[a] : std::max(0.0, trial_[a]);
    for (Contact& c : contacts_) c.force_n = 0;
    for (std::size_t a = 0; a < m; ++a) {
      Contact& c = contacts_[rows_[a].contact];
      if (rows_[a].axis == 0) c.force_n = std::max(0.0, lambda_[a]);
      else c.stick[rows_[a].axis - 1] = lambda_[a];
    }
    return Status::Ok();
  }

  double dot_tangent(const Contact& c, int k, const double* f) const {
    const double* t = &planes_->tangent[(c.plane * (Dim - 1) + k) * Dim];
    double v = 0;
    for (int d = 0; d < Dim; ++d) v += t[d] * f[d];
    return v;
  }

  int n_ = 0, batch_ = 1;
  const ContactHalfSpaces<Dim>* planes_ = nullptr;
  const double* anchor_ = nullptr;
  bool mu_rows_ = false;
  std::vector<int> slot_;        // per particle: index into particles_, or -1
  std::vector<int> particles_;   // particles whose entries of A^-1 are kept
  std::vector<double> inverse_;  // capacity_ by capacity_: (A^-1)_{particles_[r], particles_[c]}
  int capacity_ = 0;
  std::vector<int> fresh_;               // contact particles whose columns are not known yet
  std::vector<double> units_, columns_;  // n by batch_: the unit columns e_i and A^-1 e_i
  std::vector<Contact> contacts_;
  std::vector<Row> rows_, passive_rows_, factored_;
  std::vector<std::size_t> passive_index_, join_;
  bool factored_ok_ = false;
  std::vector<double> lambda_, applied_, q_, trial_, factor_, rhs_;
  std::vector<unsigned char> passive_;
  double residual_ = 0;
};

}  // namespace detail
}  // namespace deform
