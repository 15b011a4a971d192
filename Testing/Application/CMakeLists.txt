# Command-line tests: lenssim as a user runs it, exit code and message.
set(EXPECT ${CMAKE_CURRENT_SOURCE_DIR}/ExpectOutput.cmake)
set(LENSSIM $<TARGET_FILE:lenssim>)
set(DATA ${PROJECT_SOURCE_DIR}/Data)

function(lenssim_cli_test name rc regex)
  add_test(NAME cli.${name}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};${ARGN}" -DEXPECT_RC=${rc} "-DEXPECT_REGEX=${regex}"
            -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
  set_tests_properties(cli.${name} PROPERTIES LABELS "cli"
    ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
endfunction()

lenssim_cli_test(help 0 "info.*make-lens" --help)
lenssim_cli_test(version 0 "lenssim [0-9]+\\.[0-9]+\\.[0-9]+" --version)
lenssim_cli_test(unknown-subcommand 2 "" frobnicate)
lenssim_cli_test(info-help 0 "--display.*--fov-h.*--psf-eps.*--psf-scale" info --help)
lenssim_cli_test(info-sample 0 "RMS radius.*80x80" info ${DATA}/Lenses/paper)
lenssim_cli_test(info-manifest-path 0 "lens:        paper" info ${DATA}/Lenses/paper/lens.json)
lenssim_cli_test(info-json 0 "\"nodes\": \\[.*\"rms_radius_arcmin\"" info --json ${DATA}/Lenses/paper)
lenssim_cli_test(info-display 0 "support 55 x 55 px" info ${DATA}/Lenses/paper --display 1024 --fov-h 40)
lenssim_cli_test(info-display-uniform 0 "uniform scale.*support 49 x 49 px" info ${DATA}/Lenses/paper --display 1024 --fov-h 40 --psf-scale uniform)
lenssim_cli_test(info-display-needs-fov 2 "--fov-h" info ${DATA}/Lenses/paper --display 1024)
lenssim_cli_test(info-fov-out-of-range 2 "fov-h" info ${DATA}/Lenses/paper --display 1024 --fov-h 180)
lenssim_cli_test(info-builtin 0 "lens:        eye" info builtin:eye)
lenssim_cli_test(info-builtin-unknown 1 "no built-in lens named 'nope' \\(built-in lenses: progressive, paper" info builtin:nope)
lenssim_cli_test(info-missing 1 "lens manifest not found" info /nonexistent/lens)
lenssim_cli_test(make-lens-help 0 "--pupil-mm.*--rgb.*--zernike.*--h-angles.*--add" make-lens --help)
lenssim_cli_test(make-lens-no-out 2 "--out" make-lens paper)
lenssim_cli_test(make-lens-bad-preset 2 "PRESET" make-lens toric --out x)
lenssim_cli_test(make-lens-too-small 1 "does not fit a 40-sample PSF.*--psf-size" make-lens paper --psf-size 40 --out too-small)
lenssim_cli_test(make-lens-rgb-and-wavelength 1 "contradict" make-lens eye --rgb --wavelength-nm 500 --out x)
lenssim_cli_test(make-lens-eye 0 "1 x 1 x 7 nodes" make-lens eye --out eye-lens)

# The committed corpus of bad lens models: each folder's expected.txt holds
# the message (a regular expression) that `lenssim info` must print, with
# exit code 1.
file(GLOB bad_cases LIST_DIRECTORIES true ${PROJECT_SOURCE_DIR}/Testing/Data/BadLenses/*)
foreach(dir ${bad_cases})
  if(IS_DIRECTORY ${dir})
    get_filename_component(case ${dir} NAME)
    add_test(NAME badlens.${case}
      COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};info;${dir}" -DEXPECT_RC=1 -DEXPECT_FILE=${dir}/expected.txt
              -P ${EXPECT})
    set_tests_properties(badlens.${case} PROPERTIES LABELS "badinput")
  endif()
endforeach()

foreach(name TestCommandApply TestCommandLine TestHeadPath TestLensSource)
  add_executable(${name} ${name}.cxx)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/Testing)
  target_link_libraries(${name} PRIVATE LensSimApp PkgConfig::OIIO GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "app"
    ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
endforeach()

# apply through the executable: messages and exit codes.
set(IMG ${DATA}/Images)
lenssim_cli_test(apply-help 0 "--method.*--mode.*--psf-scale.*--depth-kind" apply --help)
lenssim_cli_test(apply-testcard 0 "method fft, mode gather.*nodes used" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --out testcard-blurred.png)
lenssim_cli_test(apply-layered 0 "mode layered" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --mode layered --out testcard-layered.exr)
# A corrected -3 D myope's single-vision lens minifies: the eye sees beyond the input's border.
lenssim_cli_test(apply-distortion-outside 0 "distortion: [1-9][0-9.]*% of pixels look beyond the input" apply --lens builtin:single-vision --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --out testcard-sv.png)
lenssim_cli_test(apply-no-distortion 0 "no distortion \\(--no-distortion\\)" apply --lens builtin:single-vision --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --no-distortion --out testcard-sv-nd.png)
lenssim_cli_test(apply-paper-no-map 0 "no distortion \\(the lens has no deviation map\\)" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --out testcard-paper.png)
lenssim_cli_test(info-deviation 0 "format: +lenssim-psf-grid version 2.*deviation: +201 x 201 directions.*largest prism [0-9.]+ prism D, magnification 0\\.9[0-9]* to 1\\.0" info builtin:progressive)
lenssim_cli_test(make-lens-material 0 "wrote mat-lens/lens.json" make-lens single-vision --sphere -2 --material polycarbonate --prism 2,270 --h-angles 0 --v-angles 0 --depths 0 --out mat-lens)
lenssim_cli_test(make-lens-bad-prism 1 "--prism '2': expected AMOUNT,BASE_DEG" make-lens single-vision --prism 2 --out bad-prism-lens)
lenssim_cli_test(make-lens-bad-thinning 1 "--thinning-prism 'lots'" make-lens progressive --thinning-prism lots --out bad-thin-lens)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/yaw-path.csv "# lenssim-path 1\ntime_s,yaw_deg,pitch_deg,roll_deg\n0,0,0,0\n0.2,6,0,0\n")
lenssim_cli_test(render-path 0 "scene grid through progressive.*path: 6 frames at 25 fps into frames/ and video.mp4" render --scene builtin:grid --size 64x48 --path ${CMAKE_CURRENT_BINARY_DIR}/yaw-path.csv --out render-path)
lenssim_cli_test(render-path-odd-size 1 "--size 63x48: a video needs an even width and height" render --scene builtin:grid --size 63x48 --path ${CMAKE_CURRENT_BINARY_DIR}/yaw-path.csv --out render-path-odd)
lenssim_cli_test(render-path-missing 1 "cannot open the head path" render --scene builtin:grid --size 64x48 --path /nonexistent/path.csv --out render-path-missing)
lenssim_cli_test(render-grid-distorted 0 "wrote render-grid/ \\(original, distorted, lens-maps/, blurred.*scene grid through progressive" render --scene builtin:grid --size 96x96 --out render-grid)
lenssim_cli_test(apply-lowrank 0 "rank 4, error bound" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --method lowrank --rank 4 --out testcard-lowrank.exr)
# TIFF goes through OpenImageIO's module, found beside the executable; the
# executable itself does not link OpenImageIO (its 261 libraries cost 0.2 s
# of every start: Benchmarks.md).
lenssim_cli_test(apply-tiff-through-the-module 0 "apply: testcard-blurred.tif \\(320 x 240, 3 ch\\)" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --out testcard-blurred.tif)
add_test(NAME cli.start-without-openimageio
  COMMAND sh -c "readelf -d \"$1\" | grep NEEDED | grep -q OpenImageIO && echo 'lenssim links OpenImageIO' && exit 1; exit 0" sh $<TARGET_FILE:lenssim>)
set_tests_properties(cli.start-without-openimageio PROPERTIES LABELS "cli")
lenssim_cli_test(apply-adaptive 0 "method adaptive, mode gather, tolerance 0.01, error bound 0\\.00[0-9]+ x max colour, [0-9]+% of fft's kernel transforms \\([0-9]+/[0-9]+ tiles on their own basis \\([0-9]+ on colour axes, [0-9]+ flat axes\\), [0-9]+/[0-9]+ in space, [0-9]+/[0-9]+ flat\\).*eps 0.000167: error <= 0.0005 x" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --tolerance 1e-2 --out testcard-adaptive.exr)
lenssim_cli_test(apply-adaptive-no-tolerance 1 "--method adaptive needs --tolerance T" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --method adaptive --out x.exr)
lenssim_cli_test(apply-tolerance-exact-method 1 "--tolerance is for --method adaptive \\(or auto\\); --method fft has no tolerance" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --method fft --tolerance 1e-3 --out x.exr)
lenssim_cli_test(apply-tolerance-below-crop 1 "--tolerance 0.0001 is below what the pixel PSFs already allow: their crop bound 3 eps = 0.003" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --tolerance 1e-4 --psf-eps 1e-3 --out x.exr)
lenssim_cli_test(apply-size-mismatch 1 "depth map is 320 x 240.*must match" apply --lens builtin:paper --color ${DATA}/Lenses/paper/psf_h0_v0_d1.exr --depth ${IMG}/testcard-depth.exr --fov-h 20 --out x.exr)
lenssim_cli_test(apply-color-as-depth 1 "depth map has one channel" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard.png --fov-h 20 --out x.exr)
lenssim_cli_test(apply-bad-fov 2 "fov-h" apply --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 200 --out x.exr)
# Numbers that are not finite, on options with a range and without (Application/CommandLine.h).
lenssim_cli_test(apply-tolerance-nan 2 "--tolerance: nan is not a finite number" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --tolerance nan --out x.exr)
lenssim_cli_test(apply-tolerance-zero 2 "--tolerance: 0 is not in \\[1e-09, 1\\]" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --tolerance 0 --out x.exr)
lenssim_cli_test(make-lens-sphere-nan 2 "--sphere: nan is not a finite number" make-lens single-vision --sphere nan --out sphere-nan-lens)
# A field of view so narrow that the pixel PSFs would not fit: refused up front, not std::bad_alloc.
lenssim_cli_test(apply-fov-tiny 1 "making the lens's PSFs at the pixel size of a display 320 px wide over 1e-05 deg \\(up to [0-9]+ x [0-9]+ px each.*more than the limit" apply --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 1e-5 --out x.exr)
lenssim_cli_test(view-frames-zero 2 "--frames: 0 is not in \\[1, 100000\\]" view --screenshot x.png --frames 0)
lenssim_cli_test(render-fov-inf 2 "--fov-h: inf is not a finite number" render --fov-h inf --out x)
lenssim_cli_test(apply-missing-color 2 "File does not exist" apply --color nope.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --out x.exr)
lenssim_cli_test(apply-overwrite-input 1 "never overwrites its inputs" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --out ${IMG}/testcard.png)

# Tests that render (VTK regression tests against Testing/Data/Baseline/):
# skipped (125) without an X display.
find_package(X11 REQUIRED)
foreach(name TestViews TestGroundTruth TestvtkAssimpImporter TestModelCorpus TestSimulator TestPowerMaps)
  add_executable(${name} ${name}.cxx ${PROJECT_SOURCE_DIR}/Testing/RenderTestMain.cxx)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/Testing)
  target_link_libraries(${name} PRIVATE LensSimApp GTest::gtest X11::X11 VTK::IOImage VTK::ImagingCore VTK::FiltersSources VTK::FiltersCore VTK::IOXML)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "display" SKIP_RETURN_CODE 125
    ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
endforeach()

# render and view through the executable (they start a private Xvfb where no
# display is reachable; the view test gives it none on purpose).
lenssim_cli_test(render-help 0 "--scene.*--lens.*--size.*--eye.*--look.*--out" render --help)
lenssim_cli_test(view-help 0 "shift\\+click" view --help)
lenssim_cli_test(render-cubes 0 "scene cubes through paper.*depths 0\\.[0-9]+ to [0-9.]+ m" render --scene builtin:cubes --lens builtin:paper --size 128x96 --out render-cubes)
# summary.json says what the frame used: nodes, planes and the PSF windows
# (per tile for fft: sharp parts of the progressive lens get narrower ones).
add_test(NAME cli.render-summary-says-what-was-used
  COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};render;--size;192x144;--method;fft;--out;render-used" -DEXPECT_RC=0
          "-DEXPECT_REGEX=windows [0-9]+-[0-9]+ x [0-9]+-?[0-9]* px, nodes [0-9]+/[0-9]+.*\"psf_windows_px\": [{][^}]*\"width\": [[][^]]+[]].*\"per\": \"tile\".*\"nodes_used\": [1-9].*\"planes_used\": [[][^]]*[0-9]"
          -DALSO_FILE=render-used/summary.json -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
set_tests_properties(cli.render-summary-says-what-was-used PROPERTIES LABELS "cli"
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
add_test(NAME cli.render-adaptive
  COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};render;--size;160x120;--tolerance;1e-2;--out;render-adaptive" -DEXPECT_RC=0
          "-DEXPECT_REGEX=adaptive/gather.*\\(tolerance 0.01, error bound 0\\.00[0-9]+ x max colour.*\"psf_eps\": 0.0001666.*\"adaptive\": [{][^}]*\"tolerance_rel_max_colour\": 0.01,[^}]*\"error_bound_rel_max_colour\": 0\\.00[0-9]+,[^}]*\"tiles_in_space\": [0-9]+,[^}]*\"tiles_flat\": [0-9]+"
          -DALSO_FILE=render-adaptive/summary.json -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
set_tests_properties(cli.render-adaptive PROPERTIES LABELS "cli"
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
lenssim_cli_test(render-unknown-scene 1 "no built-in scene of that name \\(built-in scenes: calibration, cubes, grid, optometry\\)" render --scene builtin:moon --out x)
lenssim_cli_test(render-missing-file 1 "no such file" render --scene /nonexistent.obj --out x)
lenssim_cli_test(render-bad-size 1 "--size '10x10'" render --size 10x10 --out x)
lenssim_cli_test(render-bad-eye 1 "--eye '1,2'" render --eye 1,2 --out x)
lenssim_cli_test(render-nothing-visible 1 "nothing visible" render --scene builtin:cubes --look 0,0,1 --size 64x64 --out x)
add_test(NAME cli.view-without-display
  COMMAND ${CMAKE_COMMAND} -E env DISPLAY=:98765 ${CMAKE_COMMAND} "-DCMD=${LENSSIM};view" -DEXPECT_RC=1
          "-DEXPECT_REGEX=no X display reachable" -P ${EXPECT})
add_test(NAME cli.view-screenshot
  COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};view;--size;128x128;--frames;2;--screenshot;view.png" -DEXPECT_RC=0
          "-DEXPECT_REGEX=saved view.png after 2 frame" -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
add_test(NAME cli.default-job
  COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM}" -DEXPECT_RC=0 "-DEXPECT_REGEX=scene optometry through progressive"
          -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
set_tests_properties(cli.view-without-display cli.view-screenshot cli.default-job PROPERTIES LABELS "cli"
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")

# Imported real models (Debian's assimp-testmodels; bootstrap.sh installs it).
set(ASSIMP /usr/share/assimp/models)
foreach(entry "glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb|mm" "OBJ/WusonOBJ.obj|m" "PLY/Wuson.ply|m"
              "STL/Spider_binary.stl|cm" "3DS/fels.3ds|m")
  string(REPLACE "|" ";" parts "${entry}")
  list(GET parts 0 model)
  list(GET parts 1 units)
  get_filename_component(short ${model} NAME_WE)
  # The nearest point of the model is placed at 1 m (the depth map's nearest
  # is that or, where the nearest point is off screen, a little farther).
  lenssim_cli_test(import-${short} 0 "render: wrote.*depths (0\\.99[5-9]|1\\.0[0-2])[0-9]* to [0-9.]+ m" render --scene ${ASSIMP}/${model}
    --units ${units} --size 128x128 --out import-${short})
endforeach()
# Model files through assimp, guarded: refusals name the file and leave no
# output folder; cameras are listed and rendered from; summary.json says
# what was read.
set(MODELS ${PROJECT_SOURCE_DIR}/Testing/Data/Models)
function(lenssim_import_refused name regex)
  add_test(NAME cli.${name}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};${ARGN};--lens;builtin:eye;--size;64x64;--out;${name}-out" -DEXPECT_RC=1
            "-DEXPECT_REGEX=${regex}" -DABSENT=${name}-out -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
  set_tests_properties(cli.${name} PROPERTIES LABELS "badinput"
    ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
endfunction()
lenssim_import_refused(import-malformed-obj "malformed.obj: assimp [0-9.]+ cannot import it: OBJ: Invalid face index" render --scene ${ASSIMP}/invalid/malformed.obj)
lenssim_import_refused(import-out-of-memory "OutOfMemory.off: the import needed more memory than the limit and was stopped \\(limits: 300 MB, --max-memory" --max-memory 300 render --scene ${ASSIMP}/invalid/OutOfMemory.off)
lenssim_import_refused(import-unknown-extension "Testing/Data/Models/README.txt: no importer for '.txt' files" render --scene ${MODELS}/README.txt)
lenssim_import_refused(import-camera-unknown "--camera nope: no camera of that name or index in .*Cameras.gltf \\(0 'nodes\\[1\\]', 1 'nodes\\[2\\]'\\)" render --scene ${ASSIMP}/glTF2/cameras/Cameras.gltf --camera nope)
lenssim_import_refused(import-camera-orthographic "--camera 1: an orthographic camera" render --scene ${ASSIMP}/glTF2/cameras/Cameras.gltf --camera 1)
lenssim_import_refused(import-camera-builtin "--camera 0: only a single model file" render --scene builtin:cubes --camera 0)
lenssim_cli_test(import-list-cameras 0 "Cameras.gltf \\(assimp [0-9.]+ \\(glTF2\\)\\): 2 camera\\(s\\).*0 'nodes\\[1\\]': fov-h 40.11 deg \\(glTF 2: yfov x aspect\\).*1 'nodes\\[2\\]': orthographic" render --scene ${ASSIMP}/glTF2/cameras/Cameras.gltf --list-cameras)
lenssim_cli_test(import-list-cameras-collada 0 "0 'Camera': fov-h 49.13 deg \\(Collada: full horizontal angle\\)" view --scene ${ASSIMP}/Collada/cameras.dae --list-cameras)
lenssim_cli_test(import-render-file-camera 0 "scene quad-camera-cm.dae through eye, 96x64 at 40.000 deg; depths 3.00[0-9]* to" render --scene ${MODELS}/quad-camera-cm.dae --camera cam-node --lens builtin:eye --size 96x64 --out import-file-camera)
add_test(NAME cli.import-summary-says-what-was-read
  COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};render;--scene;${ASSIMP}/OBJ/spider.obj;--units;cm;--lens;builtin:eye;--size;64x64;--out;import-summary"
          -DEXPECT_RC=0 -DALSO_FILE=import-summary/summary.json
          "-DEXPECT_REGEX=\"reader\": \"assimp [0-9.]+ \\(OBJ\\)\",.*\"import_s\":.*\"metres_per_unit\": 0.01,.*\"units_from\": \"given: cm\".*\"textures_found\": \\[.*SpiderTex.jpg"
          -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
set_tests_properties(cli.import-summary-says-what-was-read PROPERTIES LABELS "cli"
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")

# Scene files: the documented example (a model on the optometry table)
# and one with a screen image, lights and text, their paths relative to it.
lenssim_cli_test(scene-example 0 "scene optometry with a duck through eye.*depths 0\\.3[0-9]* to" render --scene ${PROJECT_SOURCE_DIR}/Documentation/examples/duck-on-the-table.json --lens builtin:eye --size 96x96 --out scene-example)
lenssim_cli_test(scene-screen-lights 0 "scene screen and lights through eye, 96x64 at 40.000 deg; depths 0\\.6[0-9]* to" render --scene ${PROJECT_SOURCE_DIR}/Testing/Data/Scenes/screen-and-lights.json --lens builtin:eye --size 96x64 --out scene-screen)

# Both eyes: the pair's outputs and what each eye looks through.
lenssim_cli_test(render-stereo 0 "render --stereo: wrote render-stereo/ \\(left/, right/, side-by-side.png, anaglyph.png, summary.json\\): IPD 62.00 mm, fixation 0.00,-0.19,-0.35 m; lens points left \\([0-9.]+, -[0-9.]+\\) mm, right \\(-[0-9.]+, -[0-9.]+\\) mm" render --stereo --ipd-mm 62 --fixation 0,-0.19,-0.35 --size 96x64 --out render-stereo)
lenssim_cli_test(render-stereo-bad-ipd 1 "--ipd-mm 20: expected 40 to 80 mm" render --stereo --ipd-mm 20 --size 64x64 --out render-stereo-bad)
lenssim_cli_test(render-stereo-fixation-behind 1 "--fixation: the point is not in front of the eyes" render --stereo --fixation 0,0,1 --lens builtin:eye --size 64x64 --out render-stereo-behind)

# A calibrated display: where to sit, the pixel angle, and the warning when
# some of the lens's blur is under half a display pixel.
lenssim_cli_test(render-calibrated-display 0 "display 300.0 mm wide, 128 x 96 px: sit with your eye 500.0 mm from the screen \\(field of view 33.40 deg, a pixel 16.1[0-9] arcmin\\)" render --lens builtin:paper --display-width-mm 300 --display-px 128x96 --viewing-distance-mm 500 --out render-display)
# summary.json records the calibrated display and the head path.
add_test(NAME cli.render-summary-records-display-and-path
  COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};render;--scene;builtin:grid;--lens;builtin:paper;--display-width-mm;300;--display-px;128x96;--viewing-distance-mm;500;--path;${CMAKE_CURRENT_BINARY_DIR}/yaw-path.csv;--out;render-display-path" -DEXPECT_RC=0
          "-DEXPECT_REGEX=\"display\": [{][^}]*\"width_mm\": 300[.0]*,.*\"private_xvfb\".*\"path\": [{][^}]*\"frames\": 6"
          -DALSO_FILE=render-display-path/summary.json -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
set_tests_properties(cli.render-summary-records-display-and-path PROPERTIES LABELS "cli"
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
lenssim_cli_test(render-display-warns 0 "warning: 50% of the lens's nodes have a PSF RMS radius under half a display pixel" render --lens builtin:paper --display-width-mm 300 --display-px 128x96 --viewing-distance-mm 500 --out render-display-warn)
lenssim_cli_test(render-display-incomplete 1 "a calibrated display needs all of --display-width-mm, --display-px and --viewing-distance-mm" render --display-width-mm 300 --out render-display-bad)
lenssim_cli_test(render-display-and-fov 1 "--fov-h and a calibrated display contradict each other" render --display-width-mm 300 --display-px 128 --viewing-distance-mm 500 --fov-h 40 --out render-display-bad2)
lenssim_cli_test(apply-where-to-sit 0 "shown 300.0 mm wide: sit with your eye 850.7 mm from the screen" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --display-width-mm 300 --out testcard-sit.png)

lenssim_cli_test(render-calibration 0 "scene calibration through eye, 96x72 at 30.000 deg; depths 1\\.00[0-9]* to" render --scene builtin:calibration --lens builtin:eye --size 96x72 --out render-calibration)

# A recorded session replays frame by frame.
lenssim_cli_test(view-record 0 "view: saved view-record.png after 4 frame\\(s\\)" view --scene builtin:grid --lens builtin:paper --size 64x48 --screenshot view-record.png --frames 4 --record view-record.csv)
lenssim_cli_test(render-replay 0 "path: 5 frames at 25 fps into frames/ and video.mp4" render --scene builtin:grid --lens builtin:paper --size 64x48 --path ${CMAKE_CURRENT_BINARY_DIR}/view-record.csv --as-recorded --out render-replay)
set_tests_properties(cli.view-record PROPERTIES FIXTURES_SETUP session)
set_tests_properties(cli.render-replay PROPERTIES FIXTURES_REQUIRED session)
lenssim_cli_test(view-blind-needs-compare 1 "--blind needs --compare LENS_B" view --blind --screenshot x.png)

foreach(mode side-by-side anaglyph interlaced)
  lenssim_cli_test(view-stereo-${mode} 0 "view: saved view-stereo-${mode}.png after 2 frame" view --stereo --stereo-mode ${mode} --size 96x64 --frames 2 --screenshot view-stereo-${mode}.png)
endforeach()
lenssim_cli_test(view-stereo-and-compare 1 "--stereo and --compare: not together yet" view --stereo --compare builtin:eye --screenshot x.png)

lenssim_cli_test(render-stereo-fixed-focus 0 "left: render: wrote render-stereo-fixed/left/.*through eye \\(left eye, focused at 0.40[0-9]* m\\).*right: render: wrote render-stereo-fixed/right/.*through eye \\(right eye, focused at 0.40[0-9]* m\\)" render --stereo --focus fixed --lens builtin:eye --fixation 0,0,-0.4 --size 64x48 --out render-stereo-fixed)
lenssim_cli_test(render-stereo-fixed-file 1 "a lens file's PSFs are what they are" render --stereo --focus fixed --lens ${DATA}/Lenses/paper --size 64x48 --out render-stereo-fixed-file)

# The corpus of bad scene files: NAME.expected.txt holds the message (a
# regular expression) that rendering NAME.json must print, with exit code 1.
file(GLOB bad_scenes ${PROJECT_SOURCE_DIR}/Testing/Data/BadScenes/*.json)
foreach(file ${bad_scenes})
  get_filename_component(case ${file} NAME_WE)
  add_test(NAME badscene.${case}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};render;--scene;${file};--lens;builtin:eye;--size;64x64;--out;badscene-${case}"
            -DEXPECT_RC=1 -DEXPECT_FILE=${PROJECT_SOURCE_DIR}/Testing/Data/BadScenes/${case}.expected.txt
            -DABSENT=badscene-${case} -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
  set_tests_properties(badscene.${case} PROPERTIES LABELS "badinput"
    ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
endforeach()
lenssim_cli_test(make-lens-maps 0 "mean-add.png, cylinder.png.*max add (1\\.99|2\\.00)[0-9]* D.*swim.png: distortion within 20 mm.*largest prism [0-9.]+ prism D; magnification 1\\.0[0-9]* to 1\\.0[0-9]*;.*design soft.*largest cylinder [0-9.]+ D.*near reference point \\(-2.50, -14.00\\) mm: mean power 1.9[0-9] D.*Minkwitz" make-lens progressive --h-angles 0 --v-angles 0 --depths 0 --out maps-lens --maps maps)
lenssim_cli_test(make-lens-maps-hard 0 "design hard, add 2.00 D" make-lens progressive --design hard --h-angles 0 --v-angles 0 --depths 0 --out maps-hard-lens --maps maps-hard)
lenssim_cli_test(make-lens-bad-design 2 "--design: .*soft" make-lens progressive --design medium --out bad-design-lens)
lenssim_cli_test(make-lens-maps-eye 1 "has no spectacle lens design to map" make-lens eye --out eye-maps-lens --maps eye-maps)
lenssim_cli_test(bench-tiny 0 "fft +gather.*eps=0.0001 unpruned.*lowrank.*against the ground truth.*layered +max [0-9.e+-]+  rms [0-9.e+-]+  rms at edges.*wrote bench-out/bench.csv and pareto.png" bench --sizes 64 --repetitions 1 --out bench-out)
# --quick keeps the sizes the user gave (and only those).
add_test(NAME cli.bench-quick-keeps-sizes
  COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};bench;--quick;--sizes;48;--no-ground-truth;--out;bench-quick-out" -DEXPECT_RC=0
          "-DEXPECT_REGEX=\n48 +direct +gather" "-DREJECT_REGEX=\n(256|512) " -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
set_tests_properties(cli.bench-quick-keeps-sizes PROPERTIES LABELS "cli"
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
lenssim_cli_test(bench-bad-size 1 "--sizes: each size 32 to 4096" bench --sizes 8 --out bench-out)
lenssim_cli_test(apply-max-memory 1 "blurring a 320 x 240 frame .* needs about [0-9]+ MB, more than the limit of 4 MB \\(--max-memory" apply --lens builtin:paper --color ${IMG}/testcard.png --depth ${IMG}/testcard-depth.exr --fov-h 20 --out mm.png --max-memory 4)

# The committed corpus of bad colour images and depth maps (cases.txt).
file(STRINGS ${PROJECT_SOURCE_DIR}/Testing/Data/BadImages/cases.txt bad_images REGEX "^[^#]")
# Read when configuring: an edited case configures again on the next build.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/Testing/Data/BadImages/cases.txt)
foreach(line ${bad_images})
  string(REPLACE "|" ";" parts "${line}")
  list(GET parts 0 file)
  list(GET parts 1 kind)
  list(GET parts 2 regex)
  set(bad ${PROJECT_SOURCE_DIR}/Testing/Data/BadImages/${file})
  if(kind STREQUAL "depth")
    set(args "apply;--lens;builtin:paper;--color;${IMG}/testcard.png;--depth;${bad};--fov-h;20;--out;bad-out.png")
  else()
    set(args "apply;--lens;builtin:paper;--color;${bad};--depth;${IMG}/testcard-depth.exr;--fov-h;20;--out;bad-out.png")
  endif()
  add_test(NAME badimage.${file}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};${args}" -DEXPECT_RC=1 "-DEXPECT_REGEX=${regex}"
            -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
  set_tests_properties(badimage.${file} PROPERTIES LABELS "badinput"
    ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
endforeach()

add_test(NAME cli.kill-midway COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/KillMidway.sh $<TARGET_FILE:lenssim>)
set_tests_properties(cli.kill-midway PROPERTIES LABELS "cli"
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")

# Studies (lenssim sweep): serial, --jobs 2 and mpirun -n 3 give the same
# outputs; failures recorded; --dry-run writes nothing; a killed sweep
# resumes (Sweep.sh says how).
add_test(NAME cli.sweep COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/Sweep.sh $<TARGET_FILE:lenssim>)
set_tests_properties(cli.sweep PROPERTIES LABELS "cli" TIMEOUT 600
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
lenssim_cli_test(sweep-no-study 2 "STUDY is required" sweep --out sweep-none)
lenssim_cli_test(sweep-bad-jobs 2 "--jobs: 0 is not in \\[1, 1024\\]" sweep ${DATA}/Studies/adds-and-designs.json --jobs 0 --out sweep-bad-jobs)
lenssim_cli_test(sweep-dry-run 0 "sweep --dry-run: .*adds-and-designs.json: study adds-and-designs, 12 jobs .*to do +lens +lenses/prog_add_D-1_design-soft-.*to do +reference +references/optometry__reading__512x512-.*nothing written" sweep ${DATA}/Studies/adds-and-designs.json --dry-run --out sweep-dry-run)

# The corpus of bad study files: NAME.expected.txt holds the message that
# `lenssim sweep NAME.json` must print, with exit code 1 and nothing written.
file(GLOB bad_studies ${PROJECT_SOURCE_DIR}/Testing/Data/BadStudies/*.json)
foreach(file ${bad_studies})
  get_filename_component(case ${file} NAME_WE)
  add_test(NAME badstudy.${case}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${LENSSIM};sweep;${file};--out;badstudy-${case}"
            -DEXPECT_RC=1 -DEXPECT_FILE=${PROJECT_SOURCE_DIR}/Testing/Data/BadStudies/${case}.expected.txt
            -DABSENT=badstudy-${case} -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR} -P ${EXPECT})
  set_tests_properties(badstudy.${case} PROPERTIES LABELS "badinput")
endforeach()
# An image sequence in one process, killed midway and resumed with
# --skip-existing (ApplyResume.sh says how).
add_test(NAME cli.apply-resume COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ApplyResume.sh $<TARGET_FILE:lenssim> ${DATA})
set_tests_properties(cli.apply-resume PROPERTIES LABELS "cli"
  ENVIRONMENT "LENSSIM_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/lens-cache")
lenssim_cli_test(apply-sequence-needs-outputs 2 "--color, --depth and --out \\(or --list\\) is required" apply --lens builtin:paper --fov-h 20)
lenssim_cli_test(apply-sequence-no-frames 1 "--color nowhere_%04d.png: no file matches the pattern" apply --lens builtin:paper --color nowhere_%04d.png --depth d_%04d.exr --fov-h 20 --out o_%04d.png)
