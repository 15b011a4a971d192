#pragma once
// The simulator's four views (paper figures 6 to 10): original, blurred,
// depth-band map (figure 9 generalised, with a legend naming the planes) and
// PSF slices (the grid's PSFs at one depth plane laid out by angle, a slice
// through the angle-depth volume by vtkImageReslice, and the interpolated
// PSF at a picked pixel). Each view is a vtkRenderer: the window of
// `lenssim view` shows all four in viewports, `lenssim render` renders each
// alone to a PNG.
#include "Simulator.h"

#include <vtkSmartPointer.h>

#include <string>

class vtkImageActor;
class vtkImageData;
class vtkLegendBoxActor;
class vtkRenderer;
class vtkTextActor;

namespace lenssim
{
// A picture (top-down) as a VTK unsigned char RGB image (bottom-up); linear
// pictures are sRGB-encoded, `encoded` ones taken as they are.
vtkSmartPointer<vtkImageData> pictureToVTK(const PlanarImage& picture, bool encoded);
// The name of each depth band of a lens (nd + 1, nearest first; the band
// beyond an infinite last plane is "", it never holds anything).
std::vector<std::string> depthBandLabels(const LensModel& lens);

class Views
{
public:
  explicit Views(Simulator& simulator);
  ~Views();

  // Refreshes every view from the simulator's last frame.
  void update();
  vtkRenderer* original() const;
  vtkRenderer* blurred() const;
  vtkRenderer* depthBands() const;
  vtkRenderer* psfSlices() const;

  // The depth plane shown in the PSF view, and the pixel whose
  // interpolated PSF it shows (picture coordinates).
  void setPlane(int plane);
  int plane() const { return mPlane; }
  void setPickedPixel(int col, int row);
  void setStatusText(const std::string& text);
  // Shows `linear` (linear light) in the blurred view instead of the
  // frame's own (view --stereo: the composed pair).
  void setBlurredPicture(const PlanarImage& linear);
  // The blurred view's title (`view --compare --blind` hides the lens's name).
  void setBlurredTitle(const std::string& text);

  // The PSF view's text about the picked pixel: position, distance, RMS
  // radius, and the grid nodes with their weights.
  const std::string& psfPanelText() const { return mPsfPanelText; }

  // Renders one view alone, offscreen, into a picture (8-bit sRGB / 255).
  PlanarImage snapshot(vtkRenderer* view, int width, int height);

  // The depth-band view's legend (entries: the bands present, with shares).
  vtkLegendBoxActor* depthBandLegend() const;
  // Places the depth-band picture and its legend strip (bandsLayout) for
  // the view's current size in its window.
  void layoutBands();

private:
  void updatePSFView();
  Simulator& mSim;
  int mPlane = 0;
  int mPickCol = -1, mPickRow = -1;
  std::string mPsfPanelText;
  struct Parts;
  std::unique_ptr<Parts> mParts;
};
} // namespace lenssim
