find_package(GTest REQUIRED)
include(GoogleTest)

# One test file per library module, in the folders of src/nephele (tests/nephele mirrors it).
add_executable(nephele_tests
  nephele/test_util.h nephele/test_util.cpp
  nephele/util/file_io_test.cpp
  nephele/util/flag_check_test.cpp
  nephele/util/max_tracker_test.cpp
  nephele/util/module_test.cpp
  nephele/util/simd_test.cpp
  nephele/core/geo_test.cpp
  nephele/core/metaball_test.cpp
  nephele/core/model_test.cpp
  nephele/core/noise_test.cpp
  nephele/core/synthesis_test.cpp
  nephele/core/volume_test.cpp
  nephele/io/image_io_test.cpp
  nephele/io/netcdf_header_test.cpp
  nephele/io/colour_table_test.cpp
  nephele/io/vdb_export_test.cpp
  nephele/fit/background_test.cpp
  nephele/fit/classify_test.cpp
  nephele/fit/detail_test.cpp
  nephele/fit/fit_test.cpp
  nephele/fit/heights_test.cpp
  nephele/fit/overlay_mask_test.cpp
  nephele/fit/paper_fit_test.cpp
  nephele/fit/refined_fit_test.cpp
  nephele/fit/surface_grid_test.cpp
  nephele/render/atmosphere_test.cpp
  nephele/render/globe_test.cpp
  nephele/render/geostationary_test.cpp
  nephele/render/render_test.cpp
  nephele/render/light_reference_test.cpp
  nephele/render/slab_factor_test.cpp
  nephele/render/viewer_export_test.cpp
  nephele/animate/animate_test.cpp
  nephele/animate/coherent_test.cpp
  nephele/animate/flow_test.cpp
)
target_include_directories(nephele_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/nephele)
find_package(ZLIB REQUIRED)
target_link_libraries(nephele_tests PRIVATE nephele_lib GDAL::GDAL ZLIB::ZLIB OpenEXR::OpenEXR GTest::gtest GTest::gtest_main nephele_warnings)
target_compile_definitions(nephele_tests PRIVATE
  NEPHELE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  NEPHELE_SAMPLES="${PROJECT_SOURCE_DIR}/data/samples")
gtest_discover_tests(nephele_tests DISCOVERY_TIMEOUT 60)

# GDAL, OpenVDB and OpenCV are opened on first use (util/module.h), never linked into the
# program: each would add its share of ~150 ms of relocations to every run (docs/reliability.md).
add_test(NAME lazy_libraries COMMAND bash -c "! readelf -d \"$1\" | grep -E 'NEEDED.*(libgdal|libopenvdb|libopencv)'"
         lazy_libraries $<TARGET_FILE:nephele>)

# The command line: exit codes, messages and no partial outputs (tests/cli/cli_test.sh).
add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:nephele>
         ${PROJECT_SOURCE_DIR}/data/samples)

# A real client: Blender imports the OpenVDB export and renders it (skipped without Blender).
add_test(NAME blender COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/blender/blender_test.sh $<TARGET_FILE:nephele>
         ${PROJECT_SOURCE_DIR}/data/samples ${PROJECT_SOURCE_DIR}/scripts/blender_render_vdb.py)
set_tests_properties(blender PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# The light check live: nephele against Blender Cycles on one real crop (skipped without Blender).
add_test(NAME light_check COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/blender/light_check_test.sh $<TARGET_FILE:nephele>
         ${PROJECT_SOURCE_DIR})
set_tests_properties(light_check PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)

# OpenVDB's own renderer reads the export's cubic voxels (skipped without libopenvdb-tools).
add_test(NAME vdb_render COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vdb_render/vdb_render_test.sh $<TARGET_FILE:nephele>
         ${PROJECT_SOURCE_DIR}/data/samples)
set_tests_properties(vdb_render PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# The catalogue of bad inputs (tests/bad/catalogue.txt): one ctest per line, bad/NAME.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/bad/catalogue.txt bad_cases REGEX "^[a-z_0-9]+ \\| ")
foreach(line IN LISTS bad_cases)
  string(REGEX MATCH "^[a-z_0-9]+" case "${line}")
  add_test(NAME bad/${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bad/run_case.sh $<TARGET_FILE:nephele>
           ${PROJECT_SOURCE_DIR} ${case})
  set_tests_properties(bad/${case} PROPERTIES SKIP_RETURN_CODE 77)  # an option's tool missing (goesr)
endforeach()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bad/catalogue.txt)

# The browser viewer in headless Chromium through playwright-core (tests/viewer): skipped without
# Chromium, node or the npm modules, and in the sanitized build (the page is the same; the
# C++ path it exercises is covered by the cli and bad-input tests there).
if(NEPHELE_VIEWER_NODE_MODULES AND NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  add_test(NAME viewer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.sh $<TARGET_FILE:nephele>
           ${PROJECT_SOURCE_DIR}/data/samples ${NEPHELE_VIEWER_NODE_MODULES})
  set_tests_properties(viewer PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL ON)
  # The load-time goal of issue 17 is measured, not tested (a timed test fails on a busy machine
  # and passes on a fast one): scripts/viewer-timing.cjs, docs/viewer.md.
endif()

# A real full disk on the globe (issue 19): the render from the satellite correlates >= 0.9
# with the MTG-I1 disk it was fitted to (skipped without numpy or ffmpeg).
add_test(NAME geostationary_real_disk COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/geostationary/real_disk_test.sh
         $<TARGET_FILE:nephele> ${PROJECT_SOURCE_DIR})
set_tests_properties(geostationary_real_disk PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# A GOES-R ABI NetCDF file (issue 19): the satellite, the sweep and the disk come from its
# goes_imager_projection and packed x/y scan angles, and markers at known latitudes and
# longitudes land there (tests/geostationary/make_goesr_netcdf.py, goesr_check.py; skipped
# without netCDF4 for python).
add_test(NAME geostationary_goesr_netcdf COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/geostationary/goesr_netcdf_test.sh
         $<TARGET_FILE:nephele> ${PROJECT_SOURCE_DIR})
set_tests_properties(geostationary_goesr_netcdf PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# The Blue Marble ground on the sphere lines up with the MTG-I1 disk's coasts (issue 19): on 8
# landmarks the shift is within 1 px of the Earth's flattening's, and a ground rolled 3 map
# pixels fails (skipped without numpy or ffmpeg).
add_test(NAME geostationary_landmarks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/geostationary/landmarks_test.sh
         $<TARGET_FILE:nephele> ${PROJECT_SOURCE_DIR})
set_tests_properties(geostationary_landmarks PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
# A sea cooler than the land around it is not cloud with --surface-map (issue 15 item 1): the
# clear eastern Mediterranean of the MTG-I1 disk (skipped without numpy or ffmpeg).
add_test(NAME geostationary_sea_background COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/geostationary/sea_background_test.sh
         $<TARGET_FILE:nephele> ${PROJECT_SOURCE_DIR})
set_tests_properties(geostationary_sea_background PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
