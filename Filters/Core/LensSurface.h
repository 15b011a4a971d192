#pragma once
// A lens as one smooth function f(x, y) on a grid (brief section 6): its
// Hessian is the local power matrix (D), its gradient the ray deviation
// (radians; -grad f deviates a ray). Lens coordinates are millimetres in the
// wearer's frame, origin at the prism reference point. Plain C++.
//
// Surfaces are found by weighted linear least squares in the curvatures,
// solved with Eigen's sparse Cholesky (the normal equations of a sparse
// second-difference operator): a progressive design (Loos, Greiner and Seidel,
// CAD 1998; Wang, Gulliver and Santosa, SIAM J. Appl. Math. 2003; see
// Documentation/Optics.md) and the integration of a measured power map.
#include <glm/glm.hpp>

#include <functional>
#include <vector>

namespace lenssim
{
class LensSurface
{
public:
  LensSurface() = default;
  // n x n nodes spaced `spacingMm`, centred on the prism reference point;
  // f in metres (f = (n - 1) z for a thin lens of index n), row-major, y up.
  LensSurface(int n, double spacingMm, std::vector<double> f);

  int size() const { return mN; }
  double spacingMm() const { return mH; }
  double halfWidthMm() const { return 0.5 * (mN - 1) * mH; }
  double nodeX(int i) const { return (i - 0.5 * (mN - 1)) * mH; }
  double at(int i, int j) const { return mF[static_cast<size_t>(j) * mN + i]; }

  // Bicubic (Catmull-Rom) interpolation of f (metres); for tests and checks.
  double sag(double xMm, double yMm) const;
  // Gradient of f (dimensionless, radians of deviation): central differences
  // at the nodes, bilinear between them; clamped at the grid's edge.
  glm::dvec2 gradient(double xMm, double yMm) const;
  // Hessian of f (D): the power matrix, the same way.
  glm::dmat2 hessian(double xMm, double yMm) const;
  bool contains(double xMm, double yMm) const
  {
    return std::abs(xMm) <= halfWidthMm() && std::abs(yMm) <= halfWidthMm();
  }

private:
  int mN = 0;
  double mH = 1;
  std::vector<double> mF;
  std::vector<glm::dvec2> mGrad;
  std::vector<glm::dvec3> mHess; // (fxx, fxy, fyy)
};

// One linear condition on the curvatures at a node, in the least-squares sense:
// weight * (cxx fxx + cxy fxy + cyy fyy - target)^2.
struct CurvatureTerm
{
  double cxx = 0, cxy = 0, cyy = 0, target = 0, weight = 0;
};
// Minimises the sum over the grid's interior nodes of the terms `terms` gives
// for each node (x, y in mm), plus `thinPlate` (fxx^2 + 2 fxy^2 + fyy^2) at
// every node, with f, f_x and f_y zero at the prism reference point (the
// functional does not see affine parts, so fixing them changes nothing else).
// `n` must be odd so that a node lies on the prism reference point.
LensSurface solveCurvatureLeastSquares(int n, double spacingMm, double thinPlate,
  const std::function<void(double xMm, double yMm, std::vector<CurvatureTerm>& terms)>& terms);

// The least-squares surface whose power matrices best match `power` where
// `covered` (a measured power map), thin-plate elsewhere so the surface is
// smooth across gaps. Grid as above.
LensSurface integratePowerField(int n, double spacingMm, const std::function<bool(double, double)>& covered,
  const std::function<glm::dmat2(double, double)>& power);
} // namespace lenssim
