add_library(LensSimApp STATIC
  CommandApply.cxx
  CommandBench.cxx
  CommandInfo.cxx
  CommandMakeLens.cxx
  CommandRender.cxx
  CommandView.cxx
  GroundTruth.cxx
  HeadlessDisplay.cxx
  HeadPath.cxx
  PowerMaps.cxx
  Scenes.cxx
  Simulator.cxx
  Views.cxx
  WindowCapture.cxx
  Progress.cxx
  LensSource.cxx)
target_include_directories(LensSimApp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(X11 REQUIRED)
target_link_libraries(LensSimApp PUBLIC LensSimFilters CLI11::CLI11 X11::X11
  VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::RenderingAnnotation VTK::InteractionStyle
  VTK::IOImport VTK::IOGeometry VTK::IOPLY VTK::IOXML VTK::ImagingCore VTK::RenderingContextOpenGL2 VTK::ChartsCore VTK::ViewsContext2D
  VTK::FiltersSources VTK::FiltersGeneral VTK::FiltersCore VTK::CommonTransforms VTK::CommonMath)
vtk_module_autoinit(TARGETS LensSimApp MODULES VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::InteractionStyle
  VTK::RenderingContextOpenGL2)

add_executable(lenssim lenssim.cxx)
target_link_libraries(lenssim PRIVATE LensSimApp)
