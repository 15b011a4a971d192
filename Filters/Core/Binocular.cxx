#include "Binocular.h"

#include "LensError.h"

#include <algorithm>
#include <cmath>

namespace lenssim
{
HeadFrame headFrame(const double eye[3], const double look[3])
{
  HeadFrame h;
  h.origin = glm::dvec3(eye[0], eye[1], eye[2]);
  const glm::dvec3 f = glm::normalize(glm::dvec3(look[0], look[1], look[2]) - h.origin);
  h.back = -f;
  glm::dvec3 r = glm::cross(f, glm::dvec3(0, 1, 0));
  if (glm::length(r) < 1e-9) // looking straight up or down: x stays x
    r = glm::dvec3(1, 0, 0);
  h.right = glm::normalize(r);
  h.up = glm::cross(h.right, f);
  return h;
}

glm::dvec3 eyeCentre(const HeadFrame& head, double ipdMm, bool rightEye)
{
  return head.origin + (rightEye ? 0.5 : -0.5) * ipdMm * 1e-3 * head.right;
}

Gaze gazeAt(const DeviationModel* lens, const HeadFrame& head, glm::dvec3 eye, glm::dvec3 fixation, double leverMm)
{
  Gaze g;
  const glm::dvec3 v = head.toHead(fixation) - head.toHead(eye);
  g.distanceM = glm::length(v);
  if (!(v.z < 0))
    throw LensError("--fixation: the point is not in front of the eyes");
  g.objectTangents = glm::dvec2(v.x / -v.z, v.y / -v.z);
  g.eyeTangents = g.objectTangents;
  if (lens)
  {
    // Newton on objectTangents(t, d) = target, with the lens's deviation
    // Jacobian (the parallax term's derivative is small and left out; the
    // iteration converges to the exact root all the same).
    glm::dvec2 t = g.objectTangents;
    if (!lens->eyeTangents(g.objectTangents, t))
      t = g.objectTangents;
    g.converged = false;
    for (int it = 0; it < 50; ++it)
    {
      const glm::dvec2 r = lens->objectTangents(t, g.distanceM) - g.objectTangents;
      if (glm::length(r) < 1e-12)
      {
        g.converged = true;
        break;
      }
      t -= glm::inverse(lens->deviationJacobian(t)) * r;
      if (!std::isfinite(t.x) || !std::isfinite(t.y))
        break;
    }
    g.eyeTangents = t;
    g.lensPointMm = lens->lensPoint(t);
    g.prismD = 100.0 * (lens->exitTangents(t) - t);
  }
  else
    g.lensPointMm = leverMm * g.eyeTangents;
  return g;
}

LensModel mirroredLens(const LensModel& in)
{
  LensModel out = in;
  const size_t nh = in.nh();
  out.hAnglesDeg.assign(nh, 0);
  for (size_t h = 0; h < nh; ++h)
    out.hAnglesDeg[h] = -in.hAnglesDeg[nh - 1 - h];
  for (size_t d = 0; d < in.nd(); ++d)
    for (size_t v = 0; v < in.nv(); ++v)
      for (size_t h = 0; h < nh; ++h)
      {
        const size_t from = in.nodeIndex(nh - 1 - h, v, d), to = out.nodeIndex(h, v, d);
        const PSFImage& p = in.psfs[from];
        PSFImage q = p;
        for (int c = 0; c < p.channels; ++c)
          for (int r = 0; r < p.height; ++r)
            for (int x = 0; x < p.width; ++x)
              q.at(c, r, x) = p.at(c, r, p.width - 1 - x);
        out.psfs[to] = q;
        if (from < in.files.size())
          out.files[to] = in.files[from];
        if (from < in.nodeExtentMm.size())
          out.nodeExtentMm[to] = in.nodeExtentMm[from];
      }
  if (in.deviation)
  {
    const DeviationMap& m = *in.deviation;
    DeviationMap& o = *out.deviation;
    const size_t mh = m.hAnglesDeg.size();
    for (size_t h = 0; h < mh; ++h)
      o.hAnglesDeg[h] = -m.hAnglesDeg[mh - 1 - h];
    for (int c = 0; c < m.data.channels; ++c)
      for (int r = 0; r < m.data.height; ++r)
        for (int x = 0; x < m.data.width; ++x)
          o.data.at(c, r, x) = (c % 2 == 0 ? -1.0f : 1.0f) * m.data.at(c, r, m.data.width - 1 - x);
  }
  out.name = in.name + " (mirrored for the left eye)";
  return out;
}

PlanarImage duboisAnaglyph(const PlanarImage& L, const PlanarImage& R)
{
  if (L.width != R.width || L.height != R.height || L.channels < 3 || R.channels < 3)
    throw LensError("anaglyph: the two eyes' pictures differ in size or are not RGB");
  // Dubois (2001), red-cyan, the matrices as published for linear RGB.
  static const double Ml[3][3] = { { 0.437, 0.449, 0.164 }, { -0.062, -0.062, -0.024 }, { -0.048, -0.050, -0.017 } };
  static const double Mr[3][3] = { { -0.011, -0.032, -0.007 }, { 0.377, 0.761, 0.009 }, { -0.026, -0.093, 1.234 } };
  PlanarImage out(L.width, L.height, 3);
  for (size_t i = 0; i < out.planeSize(); ++i)
    for (int k = 0; k < 3; ++k)
    {
      double v = 0;
      for (int j = 0; j < 3; ++j)
        v += Ml[k][j] * L.channel(j)[i] + Mr[k][j] * R.channel(j)[i];
      out.channel(k)[i] = static_cast<float>(std::clamp(v, 0.0, 1.0));
    }
  return out;
}

PlanarImage sideBySide(const PlanarImage& L, const PlanarImage& R, int gap, float background)
{
  const int channels = std::max(L.channels, R.channels);
  PlanarImage out(L.width + gap + R.width, std::max(L.height, R.height), channels);
  std::fill(out.data.begin(), out.data.end(), background);
  for (int c = 0; c < channels; ++c)
  {
    for (int r = 0; r < L.height; ++r)
      for (int x = 0; x < L.width; ++x)
        out.at(c, r, x) = L.at(std::min(c, L.channels - 1), r, x);
    for (int r = 0; r < R.height; ++r)
      for (int x = 0; x < R.width; ++x)
        out.at(c, r, L.width + gap + x) = R.at(std::min(c, R.channels - 1), r, x);
  }
  return out;
}
} // namespace lenssim
