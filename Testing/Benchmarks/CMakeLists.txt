# Benchmarks: built with the tests, run by hand (never timed in CTest).
find_package(benchmark REQUIRED)
add_executable(BenchConvolution BenchConvolution.cxx)
target_link_libraries(BenchConvolution PRIVATE LensSimApp benchmark::benchmark)
add_executable(BenchLensGenerator BenchLensGenerator.cxx)
target_link_libraries(BenchLensGenerator PRIVATE LensSimCore benchmark::benchmark)
add_executable(BenchDistortion BenchDistortion.cxx)
target_link_libraries(BenchDistortion PRIVATE LensSimApp benchmark::benchmark)
