// CholmodLLT's split factor: one level of nested dissection (George 1973)
// cuts the graph into two halves and a separator, whose rows two threads
// factor (cholmod_rowfac) and solve at once.
//
// Part of detail/sparse/cholmod.hpp, which includes it after declaring CholmodLLT;
// not a standalone header.
#pragma once

#ifndef DEFORM_DETAIL_CHOLMOD_HPP_DECLARED
#error "include \"deform/detail/sparse/cholmod.hpp\", not detail/sparse/cholmod_split.hpp"
#endif

namespace deform {
namespace detail {

inline bool CholmodLLT::split_ordering(const SparseMatrix& A, std::vector<int>& perm, int& k1, int& k2) {
  const int n = static_cast<int>(A.rows());
  const int* ap = A.outerIndexPtr();
  const int* ai = A.innerIndexPtr();
  // Adjacency of the full symmetric pattern, diagonal left out.
  std::vector<int> ptr(static_cast<std::size_t>(n) + 1, 0), adj;
  for (int j = 0; j < n; ++j)
    for (int t = ap[j]; t < ap[j + 1]; ++t)
      if (ai[t] != j) ++ptr[ai[t] + 1], ++ptr[j + 1];
  for (int i = 0; i < n; ++i) ptr[i + 1] += ptr[i];
  adj.resize(static_cast<std::size_t>(ptr[n]));
  {
    std::vector<int> fill(ptr.begin(), ptr.end() - 1);
    for (int j = 0; j < n; ++j)
      for (int t = ap[j]; t < ap[j + 1]; ++t)
        if (ai[t] != j) adj[fill[ai[t]]++] = j, adj[fill[j]++] = ai[t];
  }
  // Breadth-first levels from root over its component (level must be -1
  // there); returns the component's size, its last vertex is queue[size - 1].
  std::vector<int> level(static_cast<std::size_t>(n), -1), queue(static_cast<std::size_t>(n));
  auto bfs = [&](int root) {
    int head = 0, tail = 0;
    level[root] = 0;
    queue[tail++] = root;
    while (head < tail) {
      const int v = queue[head++];
      for (int t = ptr[v]; t < ptr[v + 1]; ++t)
        if (level[adj[t]] < 0) level[adj[t]] = level[v] + 1, queue[tail++] = adj[t];
    }
    return tail;
  };
  // Start in the largest component (a multi-part model's small parts
  // would give a lopsided cut), from a pseudo-peripheral vertex: the
  // farthest from a first sweep.
  int root = -1, largest = 0;
  for (int v = 0; v < n; ++v)
    if (level[v] < 0 && ptr[v + 1] > ptr[v]) {
      const int size = bfs(v);
      if (size > largest) largest = size, root = v;
    }
  if (root < 0) return false;
  std::fill(level.begin(), level.end(), -1);
  const int far = queue[bfs(root) - 1];
  std::fill(level.begin(), level.end(), -1);
  bfs(far);
  const int depth = 1 + *std::max_element(level.begin(), level.end());
  std::vector<int> count(static_cast<std::size_t>(depth), 0);
  int unreached = 0;  // other components: they join half 1
  for (int v = 0; v < n; ++v) level[v] < 0 ? ++unreached : ++count[level[v]];
  // The separating level that balances the halves best.
  int best = -1;
  long best_gap = n;
  for (int l = 0, below = unreached; l < depth; below += count[l], ++l) {
    const long gap = std::labs(static_cast<long>(below) - (n - below - count[l]));
    if (gap < best_gap) best_gap = gap, best = l;
  }
  int n1 = unreached, ns = count[best];
  for (int l = 0; l < best; ++l) n1 += count[l];
  const int n2 = n - n1 - ns;
  if (std::min(n1, n2) < n / 4 || ns > n / 16) return false;  // lopsided or a fat cut: not worth it
  std::vector<int> member(static_cast<std::size_t>(n));
  for (int v = 0; v < n; ++v) member[v] = level[v] < best ? 0 : level[v] == best ? 2 : 1;
  perm.resize(static_cast<std::size_t>(n));
  cholmod_sparse a = view(A);
  if (!cholmod_camd(&a, nullptr, 0, member.data(), perm.data(), &common_) || common_.status < CHOLMOD_OK) return false;
  k1 = n1;
  k2 = n1 + n2;
  return true;
}

inline int CholmodLLT::split_factorize(cholmod_sparse& a) {
  int* perm = static_cast<int*>(factor_->Perm);
  cholmod_sparse* C = cholmod_ptranspose(&a, 2, perm, nullptr, 0, &common_);  // A(p, p)', upper
  if (!C) return 0;
  if (factor_->xtype == CHOLMOD_PATTERN) {
    // rowfac fills each column to exactly the analysis's count: no slack
    // (by default each column gets 20% + 5 more), so a quarter less memory
    // to fault in here and to stream in every solve. Row updates grow the
    // columns they need to (CHOLMOD reallocates those, with the defaults).
    const double grow1 = common_.grow1;
    const size_t grow2 = common_.grow2;
    common_.grow1 = 1.0, common_.grow2 = 0;
    cholmod_change_factor(CHOLMOD_REAL, 0, 0, 0, 1, factor_, &common_);
    common_.grow1 = grow1, common_.grow2 = grow2;
  } else {  // refactorization: empty every column, as rowfac does for a full range
    factor_->minor = static_cast<size_t>(n_);
    int* nz = static_cast<int*>(factor_->nz);
    std::fill(nz, nz + n_, 1);
  }
  int ok = common_.status >= CHOLMOD_OK;
  double beta[2] = {0, 0};
  const size_t k1 = static_cast<size_t>(split_[0]), k2 = static_cast<size_t>(split_[1]);
  if (ok) {
    int ok1 = 1, ok2 = 1;
    run_both(threads_ > 1, [&] { ok1 = cholmod_rowfac(C, nullptr, beta, 0, k1, factor_, &common_); },
             [&] { ok2 = cholmod_rowfac(C, nullptr, beta, k1, k2, factor_, &helper_common_); });
    if (helper_common_.status == CHOLMOD_NOT_POSDEF) common_.status = CHOLMOD_NOT_POSDEF;
    ok = ok1 && ok2 && helper_common_.status >= CHOLMOD_OK;
    if (ok && common_.status >= CHOLMOD_OK) ok = cholmod_rowfac(C, nullptr, beta, k2, static_cast<size_t>(n_), factor_, &common_);
  }
  cholmod_free_sparse(&C, &common_);
  return ok;
}

template <int K, bool Interleaved>
void CholmodLLT::split_solve(const double* B, double* X) {
  const int n = static_cast<int>(n_), k1 = split_[0], k2 = split_[1], ns = n - k2;
  const std::size_t N = static_cast<std::size_t>(n);
  const int* Lp = static_cast<const int*>(factor_->p);
  const int* Li = static_cast<const int*>(factor_->i);
  const int* Lnz = static_cast<const int*>(factor_->nz);
  const double* Lx = static_cast<const double*>(factor_->x);
  const int* perm = static_cast<const int*>(factor_->Perm);
  double* y = split_work_.data();  // n by K, row-major, in factor order
  double* separator_updates[2] = {y + N * K, y + (N + static_cast<std::size_t>(ns)) * K};
  auto element = [N](int row, int c) {
    return Interleaved ? static_cast<std::size_t>(row) * K + c : static_cast<std::size_t>(row) + c * N;
  };
  auto forward = [&](int j0, int j1, double* updates) {  // unit L; rows >= k2 go to `updates` if given
    for (int j = j0; j < j1; ++j) {
      const double* yj = y + static_cast<std::size_t>(j) * K;
      for (int p = Lp[j] + 1, end = Lp[j] + Lnz[j]; p < end; ++p) {
        const int i = Li[p];
        double* yi = updates && i >= k2 ? updates + static_cast<std::size_t>(i - k2) * K : y + static_cast<std::size_t>(i) * K;
        for (int c = 0; c < K; ++c) yi[c] -= Lx[p] * yj[c];
      }
    }
  };
  auto backward = [&](int j0, int j1) {  // D^-1, then unit L^T
    for (int j = j1 - 1; j >= j0; --j) {
      double* yj = y + static_cast<std::size_t>(j) * K;
      double acc[K];
      for (int c = 0; c < K; ++c) acc[c] = yj[c] / Lx[Lp[j]];
      for (int p = Lp[j] + 1, end = Lp[j] + Lnz[j]; p < end; ++p)
        for (int c = 0; c < K; ++c) acc[c] -= Lx[p] * y[static_cast<std::size_t>(Li[p]) * K + c];
      for (int c = 0; c < K; ++c) yj[c] = acc[c];
    }
  };
  auto gather = [&](int j0, int j1) {
    for (int j = j0; j < j1; ++j)
      for (int c = 0; c < K; ++c) y[static_cast<std::size_t>(j) * K + c] = B[element(perm[j], c)];
  };
  auto scatter = [&](int j0, int j1) {
    for (int j = j0; j < j1; ++j)
      for (int c = 0; c < K; ++c) X[element(perm[j], c)] = y[static_cast<std::size_t>(j) * K + c];
  };
  auto half_forward = [&](int h) {
    const int j0 = h == 0 ? 0 : k1, j1 = h == 0 ? k1 : k2;
    gather(j0, j1);
    std::fill(separator_updates[h], separator_updates[h] + static_cast<std::size_t>(ns) * K, 0.0);
    forward(j0, j1, separator_updates[h]);
  };
  auto separator = [&] {
    gather(k2, n);
    for (std::size_t t = 0; t < static_cast<std::size_t>(ns) * K; ++t)
      y[static_cast<std::size_t>(k2) * K + t] += separator_updates[0][t] + separator_updates[1][t];
    forward(k2, n, nullptr);
    backward(k2, n);
    scatter(k2, n);
  };
  auto half_backward = [&](int h) {
    const int j0 = h == 0 ? 0 : k1, j1 = h == 0 ? k1 : k2;
    backward(j0, j1);
    scatter(j0, j1);
  };
  const int threads = threads_ > 1 ? 2 : 1;
  parallel_parts(threads, 2, half_forward);
  separator();
  parallel_parts(threads, 2, half_backward);
}

}  // namespace detail
}  // namespace deform
