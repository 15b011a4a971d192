// Lowrank (`--method lowrank --rank K`): a K-term basis of the grid's PSFs,
// per PSF channel, from their SVD (through the Gram matrix, Eigen), and each
// node's coefficients on it, with the bound on the error it gives. The
// tiled engine (FFTConvolution.cxx) convolves the terms; the weights mix
// the nodes' coefficients.
#include "ConvolutionMethods.h"

#include "LensError.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <string>

namespace lenssim
{
double buildLowRankBasis(DepthDependentConvolution::Impl& I, int rank)
{
  double bound = 0;
  if (rank < 1)
    throw LensError("--rank " + std::to_string(rank) + ": expected at least 1");
  I.lowRank = true;
  const size_t n = I.g.nodeCount();
  I.K = static_cast<int>(std::min<size_t>(rank, n));
  const size_t S = static_cast<size_t>(I.Sw) * I.Sh;
  I.basis.assign(static_cast<size_t>(I.Cp) * I.K, std::vector<float>(S));
  I.coeff.assign(I.Cp, std::vector<double>(n * I.K));
  bound = 0;
  for (int cp = 0; cp < I.Cp; ++cp)
  {
    // SVD through the Gram matrix of the PSFs (n x n, n = nodes): the
    // left singular vectors are its eigenvectors.
    Eigen::MatrixXd M(n, S);
    for (size_t k = 0; k < n; ++k)
    {
      const float* p = I.g.psf(k, cp);
      for (size_t i = 0; i < S; ++i)
        M(k, i) = p[i];
    }
    Eigen::MatrixXd G = M * M.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
    double channelBound = 0;
    Eigen::MatrixXd B(I.K, S);
    for (int k = 0; k < I.K; ++k)
    {
      const int col = static_cast<int>(n) - 1 - k; // eigenvalues ascend
      const double sigma2 = std::max(es.eigenvalues()(col), 0.0);
      Eigen::VectorXd u = es.eigenvectors().col(col);
      if (sigma2 <= 1e-30)
      {
        B.row(k).setZero();
        continue;
      }
      B.row(k) = (M.transpose() * u / std::sqrt(sigma2)).transpose();
      for (size_t i = 0; i < S; ++i)
        I.basis[cp * I.K + k][i] = static_cast<float>(B(k, i));
    }
    // Coefficients by projection (exact least squares on the orthonormal basis).
    Eigen::MatrixXd A = M * B.transpose(); // n x K
    for (size_t c = 0; c < n; ++c)
    {
      double l1 = 0;
      Eigen::RowVectorXd approx = A.row(c) * B;
      for (size_t i = 0; i < S; ++i)
        l1 += std::abs(M(c, i) - approx(i));
      channelBound = std::max(channelBound, l1);
      for (int k = 0; k < I.K; ++k)
        I.coeff[cp][c * I.K + k] = A(c, k);
    }
    // Float basis and rounding add a little: a margin of 1e-5.
    bound = std::max(bound, channelBound + 1e-5);
  }
  return bound;
}
} // namespace lenssim
