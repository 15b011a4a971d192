#pragma once
// VTK-style image baselines: a picture is compared with
// Testing/Data/Baseline/NAME.png through vtkImageDifference (the comparison
// vtkRegressionTestImage makes), with VTK's default threshold of 10. When the
// baseline is missing the test fails and writes the candidate beside the
// build; LENSSIM_UPDATE_BASELINES=1 writes it into the source tree instead
// (then review the picture and commit it).
#include "ImageFile.h"
#include "LensSimVersion.h"

#include <vtkImageData.h>
#include <vtkImageDifference.h>
#include <vtkSmartPointer.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace lenssim::test
{
inline vtkSmartPointer<vtkImageData> toVTK8(const PlanarImage& p)
{
  auto img = vtkSmartPointer<vtkImageData>::New();
  img->SetDimensions(p.width, p.height, 1);
  img->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  for (int j = 0; j < p.height; ++j)
    for (int i = 0; i < p.width; ++i)
      for (int k = 0; k < 3; ++k)
        img->SetScalarComponentFromDouble(i, j, 0, k,
          std::lround(std::clamp(static_cast<double>(p.at(std::min(k, p.channels - 1), p.height - 1 - j, i)), 0.0, 1.0) * 255));
  return img;
}

// A picture as a float VTK image (VTK's rows bottom-up), as a pipeline of
// linear light or depths holds it: every channel, each value as it is.
inline vtkSmartPointer<vtkImageData> toVTKFloat(const PlanarImage& p)
{
  auto img = vtkSmartPointer<vtkImageData>::New();
  img->SetDimensions(p.width, p.height, 1);
  img->AllocateScalars(VTK_FLOAT, p.channels);
  auto* d = static_cast<float*>(img->GetScalarPointer());
  for (int j = 0; j < p.height; ++j)
    for (int i = 0; i < p.width; ++i)
      for (int k = 0; k < p.channels; ++k)
        d[(static_cast<size_t>(j) * p.width + i) * p.channels + k] = p.at(k, p.height - 1 - j, i);
  return img;
}

// Returns an empty string when the picture matches, else what went wrong.
inline std::string compareWithBaseline(const PlanarImage& picture, const std::string& name, double threshold = 10.0)
{
  namespace fs = std::filesystem;
  const fs::path baseline = fs::path(LENSSIM_SOURCE_DIR) / "Testing" / "Data" / "Baseline" / (name + ".png");
  const char* update = std::getenv("LENSSIM_UPDATE_BASELINES");
  if (update && std::string(update) == "1")
  {
    writeImageFile(baseline.string(), picture, { "R", "G", "B" });
    return {};
  }
  if (!fs::exists(baseline))
  {
    const std::string candidate = (fs::current_path() / (name + ".candidate.png")).string();
    writeImageFile(candidate, picture, { "R", "G", "B" });
    return "no baseline " + baseline.string() + "; the candidate is " + candidate +
      " (review it, then rerun with LENSSIM_UPDATE_BASELINES=1)";
  }
  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(baseline.string().c_str());
  reader->Update();
  vtkNew<vtkImageDifference> diff;
  diff->SetInputData(toVTK8(picture));
  diff->SetImageConnection(reader->GetOutputPort());
  diff->Update();
  const double error = diff->GetThresholdedError();
  if (error > threshold)
  {
    const std::string candidate = (fs::current_path() / (name + ".failed.png")).string();
    writeImageFile(candidate, picture, { "R", "G", "B" });
    return "image differs from " + baseline.string() + " by " + std::to_string(error) + " (threshold " +
      std::to_string(threshold) + "); this run's picture: " + candidate;
  }
  return {};
}
} // namespace lenssim::test
