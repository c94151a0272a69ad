// ArapSolver's model build (compute()): options check, weights, components and
// the ROI, the active set, assembly of the Laplacian and its factor.
//
// Part of deform/arap.hpp, which includes it after declaring ArapSolver;
// not a standalone header.
#pragma once

#ifndef DEFORM_ARAP_HPP_DECLARED
#error "include <deform/arap.hpp>, not detail/arap/build.hpp"
#endif

namespace deform {

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::validate(const ArapOptions& o) {
  using std::to_string;
  if (o.max_iterations < 0) return Status::invalid_input("ARAP: max_iterations must be >= 0, got " + to_string(o.max_iterations));
  if (!(o.tolerance >= 0)) return Status::invalid_input("ARAP: tolerance must be >= 0 (0 disables it)");
  if (!(o.displacement_tolerance >= 0))
    return Status::invalid_input("ARAP: displacement_tolerance must be >= 0 (0 disables it)");
  if (!(o.max_seconds >= 0)) return Status::invalid_input("ARAP: max_seconds must be >= 0 (0: no budget)");
  if (o.anderson_window < 1 || o.anderson_window > detail::Anderson<Scalar>::kMaxWindow)
    return Status::invalid_input("ARAP: anderson_window must be in 1.." + to_string(detail::Anderson<Scalar>::kMaxWindow) + ", got " +
                                 to_string(o.anderson_window));
  if (o.lbfgs_memory < 1 || o.lbfgs_memory > detail::Lbfgs<Scalar>::kMaxMemory)
    return Status::invalid_input("ARAP: lbfgs_memory must be in 1.." + to_string(detail::Lbfgs<Scalar>::kMaxMemory) + ", got " +
                                 to_string(o.lbfgs_memory));
  if (o.threads < 0) return Status::invalid_input("ARAP: threads must be >= 0 (0: the default count), got " + to_string(o.threads));
  if (!(o.degenerate_tolerance >= 0) || !std::isfinite(o.degenerate_tolerance))
    return Status::invalid_input("ARAP: degenerate_tolerance must be finite and >= 0");
  // enumerators cast from outside their range (a file, a binding)
  const auto within = [](auto e, auto last) { return int(e) >= 0 && int(e) <= int(last); };
  const char* bad_enum = !within(o.energy, ArapEnergy::Elements)                        ? "energy"
                         : !within(o.acceleration, ArapAcceleration::Nesterov)          ? "acceleration"
                         : !within(o.cholmod_mode, CholmodMode::Supernodal)             ? "cholmod_mode"
                         : !within(o.ordering, CholmodOrdering::Metis)                  ? "ordering"
                         : !within(o.unhandled_components, ArapUnhandledComponents::FollowNearest) ? "unhandled_components"
                         : !within(o.rotation_method, RotationMethod::Mueller)           ? "rotation_method"
                         : !within(o.initial_rotations, ArapInitialRotations::FromGuess) ? "initial_rotations"
                                                                                         : nullptr;
  if (bad_enum) return Status::invalid_input(std::string("ARAP: ") + bad_enum + " is not one of its enumerators");
  return Status::Ok();
}

template <class Scalar, int Dim>
void ArapSolver<Scalar, Dim>::reserve_bfix(const detail::ArapOperator<Scalar, Dim>& op, const std::vector<unsigned char>& free,
                                     std::vector<int>& rows, std::vector<double>& vals) {
  std::size_t count = 0;
  for (int i = 0; i < op.n; ++i) {
    bool touched = !free[i];
    for (int s = op.L.ptr[i]; s < op.L.ptr[i + 1] && !touched; ++s) touched = !free[op.L.idx[s]];
    count += touched;
  }
  rows.reserve(count);
  vals.reserve(count * Dim);
}

// The special members are defined here, not in the class, so that
// deform::compiled's instantiation holds them (and the model's) too.
template <class Scalar, int Dim>
ArapSolver<Scalar, Dim>::ArapSolver() = default;
template <class Scalar, int Dim>
ArapSolver<Scalar, Dim>::~ArapSolver() = default;
// A moved-from solver is not ready: it holds no model.
template <class Scalar, int Dim>
ArapSolver<Scalar, Dim>::ArapSolver(ArapSolver&& o) noexcept
    : model_(std::move(o.model_)),
      info_(std::exchange(o.info_, Status::not_initialized("moved from"))),  // short: no allocation
      ready_(std::exchange(o.ready_, false)) {}
template <class Scalar, int Dim>
ArapSolver<Scalar, Dim>& ArapSolver<Scalar, Dim>::operator=(ArapSolver&& o) noexcept {
  if (this == &o) return *this;
  model_ = std::move(o.model_);
  info_ = std::exchange(o.info_, Status::not_initialized("moved from"));
  ready_ = std::exchange(o.ready_, false);
  return *this;
}

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::replace_model(const Eigen::MatrixXd& V, const IndexMatrix& F, const std::vector<int>& handles,
                                              const ArapOptions& o) {
  auto trial = std::make_unique<Model>();
  const Status s = build(V, F, handles, o, *trial);
  if (s.ok()) {
    model_ = std::move(trial);
    ready_ = true;
  }
  return s;
}

template <class Scalar, int Dim>
Status ArapSolver<Scalar, Dim>::build(const Eigen::MatrixXd& V, const IndexMatrix& F, const std::vector<int>& handles,
                                      const ArapOptions& o, Model& m) {
  using std::to_string;
  using VecD = Eigen::Matrix<double, Dim, 1>;
  const Eigen::Index nV = V.rows(), nF = F.rows();
  if (nV == 0) return Status::invalid_input("ARAP: empty mesh (V has no rows)");
  if (nF == 0) return Status::invalid_input("ARAP: empty mesh (F has no rows)");
  if (V.cols() != Dim) return Status::invalid_input("ARAP: V must be #V by " + to_string(Dim) + ", got " + to_string(V.cols()) + " columns");
  if (F.cols() != 3 && !(F.cols() == 4 && Dim == 3))
    return Status::invalid_input("ARAP: F must be #F by 3 (triangles) or, in 3D, #F by 4 (tets); got " + to_string(F.cols()) + " columns");
  if (nV >= std::numeric_limits<int>::max() / 16) return Status::invalid_input("ARAP: too many vertices");
  if (const Status bad = validate(o); !bad.ok()) return bad;
  const int n = static_cast<int>(nV), nv = static_cast<int>(F.cols()), ne = detail::simplex_edge_count(nv);
  const std::size_t ns = static_cast<std::size_t>(nF);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < Dim; ++d)
      if (!std::isfinite(static_cast<double>(V(i, d))))
        return Status::invalid_input("ARAP: V(" + to_string(i) + ", " + to_string(d) + ") is not finite");
  if constexpr (!std::is_same_v<Scalar, double>) {
    // The local step forms products of two coordinates in Scalar.
    double extent = 0;
    for (int d = 0; d < Dim && n > 0; ++d)
      extent = std::max(extent, static_cast<double>(V.col(d).maxCoeff()) - static_cast<double>(V.col(d).minCoeff()));
    const double limit = std::sqrt(static_cast<double>(std::numeric_limits<Scalar>::max())) / 16;
    if (extent > limit)
      return Status::invalid_input("ARAP: the mesh spans " + to_string(extent) + ", beyond what a " +
                                   "single-precision solver can square (" + to_string(limit) + "); use double");
  }
  std::vector<int> S(ns * nv);
  for (std::size_t s = 0; s < ns; ++s)
    for (int c = 0; c < nv; ++c) {
      const auto idx = F(static_cast<Eigen::Index>(s), c);
      if (idx < 0 || idx >= nV)
        return Status::invalid_input("ARAP: F(" + to_string(s) + ", " + to_string(c) + ") = " + to_string(static_cast<long long>(idx)) +
                                     " is out of range [0, " + to_string(n) + ")");
      S[s * nv + c] = static_cast<int>(idx);
    }
  std::vector<unsigned char> in_roi(static_cast<std::size_t>(n), o.roi.empty() ? 1 : 0);
  for (std::size_t r = 0; r < o.roi.size(); ++r) {
    const int v = o.roi[r];
    if (v < 0 || v >= n)
      return Status::invalid_input("ARAP: roi[" + to_string(r) + "] = " + to_string(v) + " is out of range [0, " + to_string(n) + ")");
    in_roi[v] = 1;
  }
  std::vector<int> handle_of;
  const Status hs = index_handles(handles, n, o.roi, handle_of);
  if (!hs.ok()) return hs;

  // Cotangent weights; degenerate simplices are skipped.
  std::vector<double> w(ns * ne);
  std::vector<unsigned char> good(ns);
  int degenerate = 0;
  long long first_degenerate = -1;
  for (std::size_t s = 0; s < ns; ++s) {
    VecD p[4];
    for (int c = 0; c < nv; ++c) p[c] = V.row(S[s * nv + c]).transpose().template cast<double>();
    good[s] = detail::simplex_cotangent_weights<Dim>(nv, p, o.degenerate_tolerance, &w[s * ne]);
    if (!good[s]) {
      if (first_degenerate < 0) first_degenerate = static_cast<long long>(s);
      ++degenerate;
    } else if (o.clamp_negative_weights) {
      for (int e = 0; e < ne; ++e) w[s * ne + e] = std::max(w[s * ne + e], 0.0);
    }
  }
  std::vector<int> Sg;  // good simplices
  std::vector<std::size_t> good_index;
  Sg.reserve(S.size());
  for (std::size_t s = 0; s < ns; ++s)
    if (good[s]) {
      Sg.insert(Sg.end(), S.begin() + s * nv, S.begin() + (s + 1) * nv);
      good_index.push_back(s);
    }
  const std::size_t nsg = good_index.size();

  // A component entirely inside the ROI without a handle is singular.
  // Vertices in no good simplex are singleton components.
  using RowMatI = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Map<const RowMatI> Fg(Sg.data(), static_cast<Eigen::Index>(nsg), nv);
  Eigen::VectorXi comp;
  int ncomp = mesh::connected_components(Fg, n, comp);
  std::vector<unsigned char> referenced(static_cast<std::size_t>(n), 0), in_some_row(static_cast<std::size_t>(n), 0);
  for (const int v : S) in_some_row[v] = 1;
  int unreferenced = 0;  // in no row of F: never an unknown, never an error
  for (int v = 0; v < n; ++v) {
    referenced[v] = comp[v] >= 0;
    if (comp[v] < 0) comp[v] = ncomp++;
    unreferenced += !in_some_row[v];
  }
  std::vector<int> comp_size(ncomp, 0), comp_first(ncomp, -1), comp_anchors(ncomp, 0);
  for (int v = 0; v < n; ++v) {
    const int c = comp[v];
    if (comp_first[c] < 0) comp_first[c] = v;
    ++comp_size[c];
    comp_anchors[c] += handle_of[v] >= 0 || !in_roi[v];
  }
  std::vector<unsigned char> excluded(ncomp, 0);
  int n_excluded = 0;
  std::vector<int> follower_components;
  // Followers need something solved to follow: with no anchored component
  // at all, FollowNearest reports the mesh as Error does.
  bool any_anchored = false;
  for (int v = 0; v < n && !any_anchored; ++v) any_anchored = referenced[v] && comp_anchors[comp[v]] > 0;
  for (int c = 0; c < ncomp; ++c) {
    if (comp_anchors[c]) continue;
    const int v = comp_first[c];
    excluded[c] = 1;
    if (!in_some_row[v]) continue;  // an unreferenced vertex
    if (o.unhandled_components == ArapUnhandledComponents::KeepInPlace) {
      ++n_excluded;
      continue;
    }
    if (o.unhandled_components == ArapUnhandledComponents::FollowNearest && any_anchored) {
      follower_components.push_back(c);
      continue;
    }
    if (!referenced[v])
      return Status::invalid_input("ARAP: vertex " + to_string(v) + " is referenced by no" +
                                   " non-degenerate simplex and is not a handle (the system is singular; "
                                   "ArapUnhandledComponents::FollowNearest or KeepInPlace handle such vertices)");
    return Status::invalid_input("ARAP: connected component " + to_string(c) + " of " + to_string(ncomp) + " (" +
                                 to_string(comp_size[c]) + " vertices, including vertex " + to_string(v) +
                                 ") has no handle: the system is singular " +
                                 (o.unhandled_components == ArapUnhandledComponents::FollowNearest
                                      ? "and no component has one to follow (add a handle)"
                                      : "(add a handle there, or set ArapOptions::unhandled_components to FollowNearest "
                                        "or KeepInPlace)"));
  }

  // Free vertices; simplices that affect them; the active vertex set.
  const detail::CellModel model = o.energy == ArapEnergy::Spokes          ? detail::CellModel::Spokes
                                  : o.energy == ArapEnergy::SpokesAndRims ? detail::CellModel::SpokesAndRims
                                                                           : detail::CellModel::Elements;
  // Cells are chosen from the problem's vertices, handles included, so that
  // they do not depend on the handle set (handle changes keep them).
  std::vector<unsigned char> in_problem(static_cast<std::size_t>(n), 0), near(static_cast<std::size_t>(n), 0);
  for (int v = 0; v < n; ++v) in_problem[v] = in_roi[v] && !excluded[comp[v]] && referenced[v];
  auto touches = [&](const std::vector<unsigned char>& flag, std::size_t s) {
    for (int c = 0; c < nv; ++c)
      if (flag[Sg[s * nv + c]]) return true;
    return false;
  };
  if (model == detail::CellModel::Elements) {
    near = in_problem;
  } else {  // a vertex cell matters if it touches a vertex of the problem
    for (std::size_t s = 0; s < nsg; ++s)
      if (touches(in_problem, s))
        for (int c = 0; c < nv; ++c) near[Sg[s * nv + c]] = 1;
  }
  std::vector<int> glob2act(static_cast<std::size_t>(n), -1);
  std::vector<int> Sa;
  std::vector<double> wa;
  Sa.reserve(nsg * nv);
  wa.reserve(nsg * ne);
  m.act2glob.clear();
  m.act2glob.reserve(static_cast<std::size_t>(n));
  for (std::size_t s = 0; s < nsg; ++s) {
    if (!touches(near, s)) continue;
    for (int c = 0; c < nv; ++c) {
      const int v = Sg[s * nv + c];
      if (glob2act[v] < 0) {
        glob2act[v] = static_cast<int>(m.act2glob.size());
        m.act2glob.push_back(v);
      }
      Sa.push_back(glob2act[v]);
    }
    wa.insert(wa.end(), w.begin() + good_index[s] * ne, w.begin() + (good_index[s] + 1) * ne);
  }
  const int na = static_cast<int>(m.act2glob.size());
  std::vector<double> rest(static_cast<std::size_t>(na) * Dim);  // active rest positions, row-major (cells only)
  m.free.assign(static_cast<std::size_t>(na), 0);
  m.n_free = 0;
  for (int i = 0; i < na; ++i) {
    const int v = m.act2glob[i];
    for (int d = 0; d < Dim; ++d) rest[i * Dim + d] = static_cast<double>(V(v, d));
    m.free[i] = in_problem[v] && handle_of[v] < 0;
    m.n_free += m.free[i];
  }
  m.handle_act.resize(handles.size());
  for (std::size_t h = 0; h < handles.size(); ++h) m.handle_act[h] = glob2act[handles[h]];

  const std::size_t n_active_simplices = Sa.size() / nv;
  detail::build_arap_laplacian<Scalar, Dim>(model, Sa.data(), n_active_simplices, nv, wa.data(), na, m.op);
  reserve_bfix(m.op, m.free, m.bfix_rows, m.bfix_vals);

  // The system: L on free rows and columns, identity on fixed ones (lower triangle, CSC).
  const auto& P = m.op.L;
  // A plain step's energy takes (L x)_i = B_i - bfix_i from the solve. The
  // solve's residual grows with the spread of L's diagonal, and needle
  // simplices carry cotangents of 1e8 and more, enough to make the energy
  // history rise (tests/arap/conditioning_test.cpp). Past
  // kSolvedEnergySpread the energy is taken with L x instead.
  double diag_lo = std::numeric_limits<double>::infinity(), diag_hi = 0;
  for (int j = 0; j < na; ++j)
    for (int s = P.ptr[j]; s < P.ptr[j + 1]; ++s)
      if (P.idx[s] == j) diag_lo = std::min(diag_lo, std::abs(m.op.L_val[s])), diag_hi = std::max(diag_hi, std::abs(m.op.L_val[s]));
  m.energy_from_solve = !(diag_hi > kSolvedEnergySpread * diag_lo);
  using SpMat = detail::CholmodLLT::SparseMatrix;
  SpMat A(na, na);
  std::size_t nnz = 0;
  for (int j = 0; j < na; ++j)
    for (int s = P.ptr[j]; s < P.ptr[j + 1]; ++s)
      nnz += P.idx[s] == j || (P.idx[s] > j && m.free[j] && m.free[P.idx[s]]);
  A.resizeNonZeros(static_cast<Eigen::Index>(nnz));
  int* outer = A.outerIndexPtr();
  int* inner = A.innerIndexPtr();
  double* val = A.valuePtr();
  int t = 0;
  for (int j = 0; j < na; ++j) {
    outer[j] = t;
    for (int s = P.ptr[j]; s < P.ptr[j + 1]; ++s) {
      const int i = P.idx[s];
      if (i == j) {
        inner[t] = i, val[t++] = m.free[j] ? m.op.L_val[s] : 1.0;
      } else if (i > j && m.free[j] && m.free[i]) {
        inner[t] = i, val[t++] = m.op.L_val[s];
      }
    }
  }
  outer[na] = t;
  m.llt.set_layout(o.cholmod_mode == CholmodMode::Simplicial   ? detail::FactorLayout::Simplicial
                   : o.cholmod_mode == CholmodMode::Supernodal ? detail::FactorLayout::Supernodal
                                                                : detail::FactorLayout::Auto);
  m.llt.set_ordering(o.ordering == CholmodOrdering::Amd     ? detail::FillOrdering::Amd
                     : o.ordering == CholmodOrdering::Metis ? detail::FillOrdering::Metis
                                                            : detail::FillOrdering::Auto);
  const int threads = detail::arap_thread_count(o);
  if (threads > 1 && na >= kThreadsFrom) detail::reserve_threads(threads);
  m.llt.set_threads(threads);
  // The analysis runs on one thread: the cells, the per-solve buffers and
  // the mesh notes are built beside it.
  Status fs = Status::Ok();
  std::size_t non_manifold = 0;
  std::pair<int, int> first_non_manifold{std::numeric_limits<int>::max(), 0};
  auto cells = [&] {
    detail::build_arap_cells<Scalar, Dim>(model, Sa.data(), n_active_simplices, nv, wa.data(), rest.data(), m.op);
    m.V_in.resize(static_cast<std::size_t>(n) * Dim);
    for (int i = 0; i < n; ++i)
      for (int d = 0; d < Dim; ++d) m.V_in[static_cast<std::size_t>(i) * Dim + d] = static_cast<double>(V(i, d));
    std::vector<unsigned char> followed(static_cast<std::size_t>(n));
    for (int v = 0; v < n; ++v) followed[v] = referenced[v] && !excluded[comp[v]];
    m.followers.build(m.V_in.data(), n, comp.data(), follower_components, followed,
                      [](const Eigen::Matrix<double, Dim, Dim>& C, double moment) {
                        return detail::spans_too_little<Dim>(C, moment);
                      });
    m.diagonal = 0;
    {
      VecD lo = VecD::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
      for (int v = 0; v < n; ++v)
        if (in_some_row[v])
          for (int d = 0; d < Dim; ++d)
            lo[d] = std::min(lo[d], m.V_in[std::size_t(v) * Dim + d]), hi[d] = std::max(hi[d], m.V_in[std::size_t(v) * Dim + d]);
      if (lo[0] <= hi[0]) m.diagonal = (hi - lo).norm();
    }
    m.F_in = std::move(S);
    const std::size_t nd = static_cast<std::size_t>(na) * Dim;
    m.ws.size_for(threads, m.op);
    m.x.assign(nd, Scalar(0));
    m.x0.assign(nd, Scalar(0));
    m.g.assign(nd, Scalar(0));
    m.B.assign(nd, 0.0);
    m.X.assign(std::is_same_v<Scalar, double> ? 0 : nd, 0.0);  // float only: the double solution
    m.warm.reset(static_cast<std::size_t>(m.op.n_cells));
    if (o.acceleration == ArapAcceleration::Anderson) m.aa.init(static_cast<Eigen::Index>(nd), o.anderson_window);
    if (o.acceleration == ArapAcceleration::Lbfgs) m.lbfgs.init(static_cast<Eigen::Index>(nd), o.lbfgs_memory, threads);
    if (o.acceleration == ArapAcceleration::Nesterov) m.nesterov.init(static_cast<Eigen::Index>(nd), threads);
    if (nv != 3) return;
    // Triangles per edge of the problem, counted on L's slots (no sort).
    std::vector<unsigned char> uses(m.op.L.idx.size(), 0);
    for (std::size_t s = 0; s < Sa.size(); s += 3)
      for (int e = 0; e < 3; ++e) {
        const int a = Sa[s + e], b = Sa[s + (e + 1) % 3];
        unsigned char& u = uses[m.op.L.find(std::min(a, b), std::max(a, b))];
        if (u < 3 && ++u == 3) {
          ++non_manifold;
          const int ga = m.act2glob[a], gb = m.act2glob[b];
          first_non_manifold = std::min(first_non_manifold, std::make_pair(std::min(ga, gb), std::max(ga, gb)));
        }
      }
  };
  if (na > 0) {  // na == 0: every vertex is fixed, nothing to solve
    detail::run_both(threads > 1 && na >= detail::CholmodLLT::kMinSplitSize, [&] { fs = m.llt.analyze(A); }, cells);
    if (fs.ok()) fs = m.llt.factorize(A);
    if (fs.ok()) fs = m.llt.prepare_solves(Dim);  // the first iteration allocates nothing either
    if (!fs.ok() && fs.code() == StatusCode::NumericalIssue && !o.clamp_negative_weights)
      return Status(fs.code(), "ARAP: " + fs.message() + ": negative cotangent weights (obtuse simplices) make the "
                               "Laplacian indefinite on the free vertices; set ArapOptions::clamp_negative_weights");
    if (!fs.ok()) return Status(fs.code(), "ARAP: " + fs.message());
  } else {
    cells();
  }

  m.n_input = n;
  m.nv = nv;
  m.opts = o;
  m.handles = handles;
  m.handle_of = std::move(handle_of);
  m.glob2act = std::move(glob2act);
  m.comp.assign(comp.data(), comp.data() + n);
  m.comp_anchors = std::move(comp_anchors);
  m.comp_excluded = std::move(excluded);
  m.in_problem = std::move(in_problem);
  m.degenerate = degenerate;
  m.unreferenced = unreferenced;
  m.kept_in_place = n_excluded + m.followers.kept();
  m.threads = threads;

  std::string note;
  if (non_manifold)
    note += to_string(non_manifold) + " non-manifold edges (first: " + to_string(first_non_manifold.first) + "-" +
            to_string(first_non_manifold.second) + ") handled as ordinary edges";
  if (!note.empty() && degenerate) note += "; ";
  if (degenerate)
    note += "skipped " + to_string(degenerate) + " degenerate simplices (first: F row " + to_string(first_degenerate) + ")";
  auto add = [&note](const std::string& part) { note += (note.empty() ? "" : "; ") + part; };
  if (n_excluded) add("kept " + to_string(n_excluded) + " components without handles in place");
  if (const int f = m.followers.count(); f > 0) {
    const int kept = m.followers.kept();
    if (f > kept) add(to_string(f - kept) + " components without handles follow the geometry nearest them");
    if (kept)
      add(to_string(kept) + (Dim == 3 ? " kept in place (the vertices nearest them are collinear)"
                                      : " kept in place (the vertices nearest them coincide)"));
  }
  if (unreferenced) add(to_string(unreferenced) + " vertices referenced by no simplex left as they are");
  m.note = note;
  return Status(StatusCode::Ok, note);
}

}  // namespace deform
