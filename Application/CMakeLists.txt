add_library(LensSimApp STATIC
  CommandApply.cxx
  CommandInfo.cxx
  CommandMakeLens.cxx
  Progress.cxx
  LensSource.cxx)
target_include_directories(LensSimApp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(LensSimApp PUBLIC LensSimFilters CLI11::CLI11)

add_executable(lenssim lenssim.cxx)
target_link_libraries(lenssim PRIVATE LensSimApp)
