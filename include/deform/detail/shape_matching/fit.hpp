// ShapeMatching's cluster fits: each cluster's optimal rotation (Mueller et al.
// 2005, Eq. 7-9) or linear map (Sec. 4.2-4.3) and the goal positions that
// blend them (Eq. 3).
//
// Part of deform/shape_matching.hpp, which includes it after declaring the class;
// not a standalone header.
#pragma once

#ifndef DEFORM_SHAPE_MATCHING_HPP_DECLARED
#error "include <deform/shape_matching.hpp>, not detail/shape_matching/fit.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
typename ShapeMatching<Scalar, Dim>::Vec ShapeMatching<Scalar, Dim>::cluster_centroid(const PointMatrix& y, int c) const {
  const Vec ref = y.row(member_[offset_[c]]).transpose();
  Vec cm = Vec::Zero();
  for (int j = offset_[c]; j < offset_[c + 1]; ++j) cm += w_[member_[j]] * (y.row(member_[j]).transpose() - ref);
  return ref + cm / W_[c];
}

template <class Scalar, int Dim>
void ShapeMatching<Scalar, Dim>::fit_clusters(const PointMatrix& y, int n_active, double dt) {
  const bool quad = opt_.mode == ShapeMatchingMode::Quadratic;
  const bool all = n_active == num_clusters();
  // sum_i w_i (y_i - cm) q_i^T = sum_i w_i y_i q_i^T since sum_i w_i q_i = 0:
  // one pass gives both the centroid and Apq.
  if (all && !quad && lattice_.enabled()) {
    // With u_i = y_i - x0_i - T (T: mean displacement) and centred rest
    // positions: Apq_c = sum w u x0c^T - (sum w u) c0c^T + Aqq_c.
    constexpr int ch = Dim + Dim * Dim;
    Scalar* in = lattice_.input(ch);
    const Vec T = (y.colwise().mean() - x0_.colwise().mean()).transpose();
    detail::parallel_for(n_, threads_, [&](int i) {
      Scalar* p = in + static_cast<std::ptrdiff_t>(lattice_.cell(i)) * ch;
      const Vec wu = w_[i] * (y.row(i) - x0_.row(i) - T.transpose()).transpose();
      for (int r = 0; r < Dim; ++r) {
        p[r] = wu(r);
        for (int k = 0; k < Dim; ++k) p[Dim + r * Dim + k] = wu(r) * x0c_(i, k);
      }
    });
    const Scalar* S = lattice_.sum(ch, threads_);
    detail::parallel_for(n_active, threads_, [&](int c) {
      const Scalar* p = S + static_cast<std::ptrdiff_t>(lattice_.cell(c)) * ch;
      const Vec s1 = Eigen::Map<const Vec>(p);
      const Mat s2 = Eigen::Map<const Eigen::Matrix<Scalar, Dim, Dim, Eigen::RowMajor>>(p + Dim);
      cm_[c] = s1 / W_[c] + c0_[c] + T;
      const Mat A = s2 - s1 * c0c_[c].transpose() + Aqq_[c];
      Apq_[c] = opt_.plasticity ? Mat(A * Sp_[c].transpose()) : A;
      Abuf_[c] = Apq_[c];
      Rbuf_[c] = R_[c];
    }, detail::kCostlyItems);
  } else {
    detail::parallel_for(n_active, threads_, [&](int a) {
      const int c = all ? a : active_[a];
      // relative to the first member: small values, less rounding
      const Vec ref = y.row(member_[offset_[c]]).transpose();
      Vec cm = Vec::Zero();
      if (quad) {
        QMat A2 = QMat::Zero();
        for (int j = offset_[c]; j < offset_[c + 1]; ++j) {
          const Vec wy = w_[member_[j]] * (y.row(member_[j]).transpose() - ref);
          cm += wy;
          A2.noalias() += wy * qq_[j].transpose();
        }
        GQ_[c] = A2;  // Apq~ for now, the goal matrix below
        Apq_[c] = A2.template leftCols<Dim>();
      } else {
        Mat A = Mat::Zero();
        for (int j = offset_[c]; j < offset_[c + 1]; ++j) {
          const Vec wy = w_[member_[j]] * (y.row(member_[j]).transpose() - ref);
          cm += wy;
          A.noalias() += wy * q_[j].transpose();
        }
        Apq_[c] = opt_.plasticity ? Mat(A * Sp_[c].transpose()) : A;
      }
      cm_[c] = ref + cm / W_[c];
      Abuf_[a] = Apq_[c];
      Rbuf_[a] = R_[c];
    }, detail::kCostlyItems);
  }
  // Explicit: the certified batch method, whose exact optimum (Apq R^T
  // symmetric) is what makes the goals torque-free (angular momentum to
  // rounding). Implicit: warm-started from the last iteration/step.
  const bool warm = opt_.integrator == ShapeMatchingIntegrator::Implicit;
  detail::parallel_chunks(n_active, threads_, [&](int b, int e) {
    if (warm) closest_rotations_warm<Scalar, Dim>(Abuf_.data() + b, Rbuf_.data() + b, static_cast<std::size_t>(e - b));
    else closest_rotations<Scalar, Dim>(Abuf_.data() + b, Rbuf_.data() + b, static_cast<std::size_t>(e - b));
  });
  const Scalar beta = static_cast<Scalar>(opt_.beta);
  detail::parallel_for(n_active, threads_, [&](int a) {
    const int c = all ? a : active_[a];
    Mat R = Rbuf_[a];
    if (!R.allFinite()) R = R_[c];  // keep the last good rotation
    R_[c] = R;
    if (quad) {
      quadratic_goal(c, R, beta);
      return;
    }
    if (!opt_.plasticity) {
      G_[c] = (opt_.mode == ShapeMatchingMode::Linear && linear_ok_[c])
                  ? Mat((Scalar(1) - beta) * R + beta * linear_goal(Apq_[c] * Aqq_inv_[c], R))
                  : R;
      return;
    }
    plastic_goal(c, R, beta, dt);
  }, detail::kCostlyItems);
}

template <class Scalar, int Dim>
void ShapeMatching<Scalar, Dim>::quadratic_goal(int c, const Mat& R, Scalar beta) {
  QMat G = QMat::Zero();
  G.template leftCols<Dim>() = (Scalar(1) - beta) * R;
  if (quad_ok_[c]) {
    // G += beta Apq~ Aqq~^-1 (Sec. 4.3); loops, because Eigen's fixed
    // 3x9 by 9x9 product expression is slow to instantiate
    constexpr int T = detail::quadratic_terms<Dim>();
    for (int r = 0; r < Dim; ++r)
      for (int k = 0; k < T; ++k) {
        Scalar sum = 0;
        for (int l = 0; l < T; ++l) sum += GQ_[c](r, l) * Aqq_quad_inv_[c](l, k);
        G(r, k) += beta * sum;
      }
  } else if (linear_ok_[c]) {
    G.template leftCols<Dim>() += beta * linear_goal(Apq_[c] * Aqq_inv_[c], R);
  } else {
    G.template leftCols<Dim>() += beta * R;
  }
  GQ_[c] = G;
}

template <class Scalar, int Dim>
void ShapeMatching<Scalar, Dim>::plastic_goal(int c, const Mat& R, Scalar beta, double dt) {
  // Plastic rest state S_p: q_eff = S_p q; Apq_ already holds Apq S_p^T.
  if (!linear_ok_[c]) {
    G_[c] = R * Sp_[c];
    return;
  }
  const Mat Spinv = Sp_[c].inverse();
  // A relative to the plastic rest shape: Apq_eff Aqq_eff^-1 = Apq Aqq^-1 Sp^-1
  Mat A = (Apq_[c] * Spinv.transpose()) * Aqq_inv_[c] * Spinv;
  const Mat Ab = linear_goal(A, R);
  const Mat Gm = opt_.mode == ShapeMatchingMode::Linear ? Mat((Scalar(1) - beta) * R + beta * Ab) : R;
  G_[c] = Gm * Sp_[c];
  const Mat S = R.transpose() * Ab - Mat::Identity();
  if (S.norm() > Scalar(opt_.plastic_yield)) {
    Mat Sp = (Mat::Identity() + Scalar(dt * opt_.plastic_creep) * S) * Sp_[c];
    const Scalar d = Sp.determinant();
    if (d > Scalar(0)) {
      Sp /= std::pow(d, Scalar(1) / Scalar(Dim));
      const Scalar dev = (Sp - Mat::Identity()).norm();
      if (dev > Scalar(opt_.plastic_max)) Sp = Mat::Identity() + (Sp - Mat::Identity()) * (Scalar(opt_.plastic_max) / dev);
      if (Sp.allFinite()) Sp_[c] = Sp;
    }
  }
}

template <class Scalar, int Dim>
typename ShapeMatching<Scalar, Dim>::Mat ShapeMatching<Scalar, Dim>::linear_goal(Mat A, const Mat& R) {
  if (!detail::normalize_volume(A)) return R;  // inverted or flat: rigid
  return A;
}

template <class Scalar, int Dim>
const Scalar* ShapeMatching<Scalar, Dim>::lattice_goal_sums(LatticeGoalSums kind, const Vec& z) {
  const bool uniform = opt_.cluster_stiffness.empty();
  const bool implicit = kind == LatticeGoalSums::ImplicitRhs;
  const bool with_cm = !implicit, with_coef = !implicit && !uniform;
  const int ch = Dim * Dim + Dim + (with_coef ? 1 : 0);
  Scalar* in = lattice_.input(ch);
  detail::parallel_for(num_clusters(), threads_, [&](int c) {
    Scalar* p = in + static_cast<std::ptrdiff_t>(lattice_.cell(c)) * ch;
    const Scalar a = implicit || !uniform ? Scalar(cluster_k(c)) : Scalar(1);
    const Mat G = a * G_[c];
    const Vec t = (with_cm ? Vec(a * (cm_[c] - z)) : Vec::Zero()) - G * c0c_[c];
    for (int r = 0; r < Dim; ++r) {
      for (int k = 0; k < Dim; ++k) p[r * Dim + k] = G(r, k);
      p[Dim * Dim + r] = t(r);
    }
    if (with_coef) p[Dim * Dim + Dim] = a;
  }, detail::kCostlyItems);
  return lattice_.sum(ch, threads_);
}

template <class Scalar, int Dim>
typename ShapeMatching<Scalar, Dim>::Vec ShapeMatching<Scalar, Dim>::goal(int j, bool quad) const {
  const int c = inc_cluster_[j];
  return quad ? Vec(GQ_[c] * qq_[j] + cm_[c]) : Vec(G_[c] * q_[j] + cm_[c]);
}

}  // namespace deform
