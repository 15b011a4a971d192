# The built-in scenes are the scene files of Data/Scenes, compiled in, so
# that builtin:NAME works from any folder; editing one re-runs CMake.
file(GLOB LENSSIM_SCENE_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/Data/Scenes/*.json)
list(SORT LENSSIM_SCENE_FILES)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${LENSSIM_SCENE_FILES})
set(_scenes "")
foreach(_file ${LENSSIM_SCENE_FILES})
  get_filename_component(_name ${_file} NAME_WE)
  file(READ ${_file} _text)
  string(APPEND _scenes "{ \"${_name}\", R\"lenssimscene(${_text})lenssimscene\" },\n")
endforeach()
file(WRITE ${PROJECT_BINARY_DIR}/generated/BuiltinScenes.inc.new "${_scenes}")
configure_file(${PROJECT_BINARY_DIR}/generated/BuiltinScenes.inc.new
  ${PROJECT_BINARY_DIR}/generated/BuiltinScenes.inc COPYONLY)

add_library(LensSimApp STATIC
  CommandApply.cxx
  CommandLine.cxx
  CommandBench.cxx
  CommandInfo.cxx
  CommandMakeLens.cxx
  CommandRender.cxx
  CommandSweep.cxx
  StudyTasks.cxx
  CommandView.cxx
  GroundTruth.cxx
  HeadlessDisplay.cxx
  HeadPath.cxx
  PowerMaps.cxx
  Scenes.cxx
  vtkAssimpImporter.cxx
  Simulator.cxx
  Views.cxx
  WindowCapture.cxx
  Progress.cxx
  LensSource.cxx)
target_include_directories(LensSimApp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${PROJECT_BINARY_DIR}/generated)
find_package(X11 REQUIRED)
target_link_libraries(LensSimApp PUBLIC LensSimFilters CLI11::CLI11 X11::X11 MPI::MPI_C
  VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::RenderingAnnotation VTK::InteractionStyle
  VTK::IOImport VTK::IOGeometry VTK::IOPLY VTK::IOXML VTK::ImagingCore VTK::RenderingContextOpenGL2 VTK::ChartsCore VTK::ViewsContext2D
  VTK::FiltersSources VTK::FiltersGeneral VTK::FiltersCore VTK::CommonTransforms VTK::CommonMath)
vtk_module_autoinit(TARGETS LensSimApp MODULES VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::InteractionStyle
  VTK::RenderingContextOpenGL2)

add_executable(lenssim lenssim.cxx)
target_link_libraries(lenssim PRIVATE LensSimApp)
