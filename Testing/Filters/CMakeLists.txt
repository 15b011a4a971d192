foreach(name TestPixelPSF TestPSFMoments TestDisplayGeometry TestZernike TestRefraction TestWavefrontPSF TestLensSurface TestLensDesign TestDistortion TestDistortionWarp TestLensGenerator TestDepthDependentConvolution TestFFTConvolution TestLowRankConvolution TestAdaptiveConvolution TestDepthBuffer TestPSFMosaic TestDepthDependentConvolutionExtremes TestFFTWPlans TestColorScale TestFigureLayout TestBinocular TestImageQuality TestLensFigures TestSimdKernels TestConvolutionWeights TestInvariantConvolution)
  add_executable(${name} Core/${name}.cxx)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/Testing)
  target_link_libraries(${name} PRIVATE LensSimCore GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "unit")
endforeach()
# The engine's tests once more on the scalar path (the default run takes
# the default vector path; TestSimdKernels compares every path).
foreach(name TestDepthDependentConvolution TestFFTConvolution TestLowRankConvolution TestAdaptiveConvolution)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST TEST_PREFIX "simd-scalar."
    PROPERTIES LABELS "unit" ENVIRONMENT "LENSSIM_SIMD=scalar")
endforeach()
gtest_discover_tests(TestSimdKernels DISCOVERY_MODE PRE_TEST TEST_PREFIX "simd-scalar."
  PROPERTIES LABELS "unit" ENVIRONMENT "LENSSIM_SIMD=scalar")
# The similarity index's independent reference is scikit-image, run by
# Debian's own Python (python3-skimage, a test dependency of the bootstrap).
find_program(LENSSIM_DEBIAN_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT LENSSIM_DEBIAN_PYTHON)
  set(LENSSIM_DEBIAN_PYTHON python3)
endif()
target_compile_definitions(TestImageQuality PRIVATE LENSSIM_PYTHON="${LENSSIM_DEBIAN_PYTHON}"
  LENSSIM_SSIM_REFERENCE="${CMAKE_CURRENT_SOURCE_DIR}/Core/ssim_reference.py")

foreach(name TestvtkPixelPSFSource TestvtkDepthDependentConvolution TestvtkDistortionWarp TestvtkPictureRows)
  add_executable(${name} ${name}.cxx)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/Testing)
  target_link_libraries(${name} PRIVATE LensSimFilters GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "filter")
endforeach()

# Filter tests that render: skipped (125) without an X display.
find_package(X11 REQUIRED)
foreach(name TestvtkZBufferToDistance)
  add_executable(${name} ${name}.cxx ${PROJECT_SOURCE_DIR}/Testing/RenderTestMain.cxx)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/Testing)
  target_link_libraries(${name} PRIVATE LensSimFilters GTest::gtest X11::X11 VTK::RenderingOpenGL2 VTK::FiltersSources)
  vtk_module_autoinit(TARGETS ${name} MODULES VTK::RenderingOpenGL2)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "display" SKIP_RETURN_CODE 125)
endforeach()
