// Settings of the sparse Cholesky factor (CHOLMOD) behind ARAP's global step
// (ArapOptions::cholmod_mode, ArapOptions::ordering). Needs no CHOLMOD header.
#pragma once

namespace deform {

/// Which CHOLMOD factorization to use. Supernodal runs dense BLAS kernels on
/// supernodes and wins on large 3D-like patterns when BLAS is optimized
/// (OpenBLAS); simplicial has less overhead on small or 2D-like patterns.
enum class CholmodMode {
  Auto,        ///< CHOLMOD's own choice from the analysis (flop count per nonzero)
  Simplicial,  ///< up-looking LDL^T
  Supernodal   ///< supernodal LL^T (BLAS-3)
};

/// Fill-reducing ordering of the CHOLMOD analysis. Less fill means faster
/// factorizations and solves; nested dissection gives the least fill on
/// mesh Laplacians but its analysis costs several times AMD's.
enum class CholmodOrdering {
  Auto,  ///< CHOLMOD's default: AMD, and METIS as well when AMD's fill is poor
  Amd,   ///< approximate minimum degree: fastest analysis
  Metis  ///< METIS nested dissection: least fill on large mesh Laplacians; slower analysis
};

}  // namespace deform
