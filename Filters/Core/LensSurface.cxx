#include "LensSurface.h"

#include "LensError.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <string>

namespace lenssim
{
namespace
{
double catmullRom(double p0, double p1, double p2, double p3, double t)
{
  return p1 + 0.5 * t * (p2 - p0 + t * (2 * p0 - 5 * p1 + 4 * p2 - p3 + t * (3 * (p1 - p2) + p3 - p0)));
}

// Grid cell and fraction for a coordinate, clamped to the grid.
void locate(double v, int n, double h, int& i, double& t)
{
  const double u = std::clamp(v / h + 0.5 * (n - 1), 0.0, static_cast<double>(n - 1));
  i = std::min(static_cast<int>(std::floor(u)), n - 2);
  t = u - i;
}
} // namespace

LensSurface::LensSurface(int n, double spacingMm, std::vector<double> f)
  : mN(n), mH(spacingMm), mF(std::move(f))
{
  if (n < 5 || mF.size() != static_cast<size_t>(n) * n)
    throw LensError("lens surface: expected at least 5 x 5 nodes and n x n values");
  // Derivatives at the nodes with the solver's own stencils (metres), so the
  // power read back is the power that was optimised; the edge nodes take
  // their inner neighbour's.
  const double h = mH * 1e-3;
  mGrad.assign(mF.size(), glm::dvec2(0));
  mHess.assign(mF.size(), glm::dvec3(0));
  auto F = [&](int i, int j) { return at(i, j); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
    {
      const int ic = std::clamp(i, 1, n - 2), jc = std::clamp(j, 1, n - 2);
      const double fxx = (F(ic + 1, jc) - 2 * F(ic, jc) + F(ic - 1, jc)) / (h * h);
      const double fyy = (F(ic, jc + 1) - 2 * F(ic, jc) + F(ic, jc - 1)) / (h * h);
      const double fxy =
        (F(ic + 1, jc + 1) - F(ic + 1, jc - 1) - F(ic - 1, jc + 1) + F(ic - 1, jc - 1)) / (4 * h * h);
      mHess[static_cast<size_t>(j) * n + i] = { fxx, fxy, fyy };
      const double gx = (F(ic + 1, j) - F(ic - 1, j)) / (2 * h);
      const double gy = (F(i, jc + 1) - F(i, jc - 1)) / (2 * h);
      mGrad[static_cast<size_t>(j) * n + i] = { gx, gy };
    }
}

double LensSurface::sag(double x, double y) const
{
  int i, j;
  double tx, ty;
  locate(x, mN, mH, i, tx);
  locate(y, mN, mH, j, ty);
  auto F = [&](int a, int b) { return at(std::clamp(a, 0, mN - 1), std::clamp(b, 0, mN - 1)); };
  double rows[4];
  for (int k = 0; k < 4; ++k)
    rows[k] = catmullRom(F(i - 1, j - 1 + k), F(i, j - 1 + k), F(i + 1, j - 1 + k), F(i + 2, j - 1 + k), tx);
  return catmullRom(rows[0], rows[1], rows[2], rows[3], ty);
}

namespace
{
// Bilinear interpolation of per-node values, clamped at the grid's edge.
template <typename T>
T bilinearAt(const std::vector<T>& v, int n, double h, double x, double y)
{
  int i, j;
  double tx, ty;
  locate(x, n, h, i, tx);
  locate(y, n, h, j, ty);
  auto V = [&](int a, int b) { return v[static_cast<size_t>(b) * n + a]; };
  return (1 - ty) * ((1 - tx) * V(i, j) + tx * V(i + 1, j)) + ty * ((1 - tx) * V(i, j + 1) + tx * V(i + 1, j + 1));
}
} // namespace

glm::dvec2 LensSurface::gradient(double x, double y) const
{
  return bilinearAt(mGrad, mN, mH, x, y);
}

glm::dmat2 LensSurface::hessian(double x, double y) const
{
  const glm::dvec3 v = bilinearAt(mHess, mN, mH, x, y);
  return glm::dmat2(v.x, v.y, v.y, v.z);
}

LensSurface solveCurvatureLeastSquares(int n, double spacingMm, double thinPlate,
  const std::function<void(double, double, std::vector<CurvatureTerm>&)>& termsAt)
{
  if (n < 5 || n % 2 == 0)
    throw LensError("lens surface: the grid needs an odd number of nodes (at least 5), got " + std::to_string(n));
  const double h = spacingMm * 1e-3;
  const double s = 1.0 / (h * h);
  auto idx = [n](int i, int j) { return static_cast<int>(static_cast<size_t>(j) * n + i); };
  // Accumulate the normal equations row by row: each row is a combination of
  // the three second-difference stencils at one node.
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n) * n);
  std::vector<CurvatureTerm> terms;
  int cols[9];
  double coef[9];
  auto addRow = [&](int count, double w, double target) {
    for (int a = 0; a < count; ++a)
    {
      rhs[cols[a]] += w * coef[a] * target;
      for (int b = 0; b < count; ++b)
        trip.emplace_back(cols[a], cols[b], w * coef[a] * coef[b]);
    }
  };
  trip.reserve(static_cast<size_t>(n) * n * 81 * 2);
  for (int j = 1; j < n - 1; ++j)
    for (int i = 1; i < n - 1; ++i)
    {
      const double x = (i - 0.5 * (n - 1)) * spacingMm, y = (j - 0.5 * (n - 1)) * spacingMm;
      terms.clear();
      termsAt(x, y, terms);
      // The thin-plate term as three rows of its own.
      terms.push_back({ 1, 0, 0, 0, thinPlate });
      terms.push_back({ 0, 1, 0, 0, 2 * thinPlate });
      terms.push_back({ 0, 0, 1, 0, thinPlate });
      for (const CurvatureTerm& t : terms)
      {
        if (!(t.weight > 0))
          continue;
        // 3 x 3 stencil around (i, j): fxx, fyy and fxy combined.
        int k = 0;
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di)
          {
            double c = 0;
            if (dj == 0)
              c += t.cxx * (di == 0 ? -2 : 1);
            if (di == 0)
              c += t.cyy * (dj == 0 ? -2 : 1);
            if (di != 0 && dj != 0)
              c += t.cxy * 0.25 * di * dj;
            if (c != 0)
            {
              cols[k] = idx(i + di, j + dj);
              coef[k] = c * s;
              ++k;
            }
          }
        addRow(k, t.weight, t.target);
      }
    }
  // The gauge: f = 0 at the prism reference point and its +x and +y
  // neighbours (any affine part is invisible to the functional); scaled like
  // the curvature rows so the system stays well conditioned.
  const int c0 = (n - 1) / 2;
  for (int q : { idx(c0, c0), idx(c0 + 1, c0), idx(c0, c0 + 1) })
    trip.emplace_back(q, q, s * s);
  Eigen::SparseMatrix<double> A(static_cast<Eigen::Index>(n) * n, static_cast<Eigen::Index>(n) * n);
  A.setFromTriplets(trip.begin(), trip.end());
  trip = {};
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success)
    throw LensError("lens surface: the least-squares system is singular (are all weights zero?)");
  Eigen::VectorXd f = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !f.allFinite())
    throw LensError("lens surface: the least-squares solve failed");
  // Remove the affine part so that f, f_x, f_y (central differences) vanish
  // at the prism reference point.
  const double f0 = f[idx(c0, c0)];
  const double gx = (f[idx(c0 + 1, c0)] - f[idx(c0 - 1, c0)]) / (2 * h);
  const double gy = (f[idx(c0, c0 + 1)] - f[idx(c0, c0 - 1)]) / (2 * h);
  std::vector<double> out(static_cast<size_t>(n) * n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      out[idx(i, j)] = f[idx(i, j)] - f0 - gx * (i - c0) * h - gy * (j - c0) * h;
  return LensSurface(n, spacingMm, std::move(out));
}

LensSurface integratePowerField(int n, double spacingMm, const std::function<bool(double, double)>& covered,
  const std::function<glm::dmat2(double, double)>& power)
{
  // |Hessian - P|^2 in the Frobenius norm: fxx, fyy and (twice) fxy each
  // against the measured component.
  return solveCurvatureLeastSquares(n, spacingMm, 1e-4, [&](double x, double y, std::vector<CurvatureTerm>& t) {
    if (!covered(x, y))
      return;
    const glm::dmat2 P = power(x, y);
    t.push_back({ 1, 0, 0, P[0][0], 1 });
    t.push_back({ 0, 1, 0, 0.5 * (P[0][1] + P[1][0]), 2 });
    t.push_back({ 0, 0, 1, P[1][1], 1 });
  });
}
} // namespace lenssim
