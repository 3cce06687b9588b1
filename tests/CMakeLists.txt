find_package(GTest REQUIRED)
include(GoogleTest)

# One test file per library module (tests/nephele mirrors src/nephele).
add_executable(nephele_tests
  nephele/test_util.h nephele/test_util.cpp
  nephele/metaball_test.cpp
  nephele/synthesis_test.cpp
  nephele/image_test.cpp
  nephele/netcdf_header_test.cpp
  nephele/model_test.cpp
  nephele/classify_test.cpp
  nephele/max_tracker_test.cpp
  nephele/file_io_test.cpp
  nephele/paper_fit_test.cpp
  nephele/refined_fit_test.cpp
  nephele/surface_grid_test.cpp
  nephele/fit_test.cpp
  nephele/overlay_mask_test.cpp
  nephele/render_test.cpp
  nephele/flow_test.cpp
  nephele/animate_test.cpp
  nephele/background_test.cpp
  nephele/vdb_export_test.cpp
  nephele/heights_test.cpp
  nephele/geo_test.cpp
  nephele/atmosphere_test.cpp
  nephele/globe_test.cpp
)
find_package(ZLIB REQUIRED)
target_link_libraries(nephele_tests PRIVATE nephele_lib GDAL::GDAL ZLIB::ZLIB OpenEXR::OpenEXR GTest::gtest GTest::gtest_main nephele_warnings)
target_compile_definitions(nephele_tests PRIVATE
  NEPHELE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  NEPHELE_SAMPLES="${PROJECT_SOURCE_DIR}/data/samples")
gtest_discover_tests(nephele_tests DISCOVERY_TIMEOUT 60)

# The command line: exit codes, messages and no partial outputs (tests/cli/cli_test.sh).
add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:nephele>
         ${PROJECT_SOURCE_DIR}/data/samples)

# A real client: Blender imports the OpenVDB export and renders it (skipped without Blender).
add_test(NAME blender COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/blender/blender_test.sh $<TARGET_FILE:nephele>
         ${PROJECT_SOURCE_DIR}/data/samples ${PROJECT_SOURCE_DIR}/scripts/blender_render_vdb.py)
set_tests_properties(blender PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# The catalogue of bad inputs (tests/bad/catalogue.txt): one ctest per line, bad/NAME.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/bad/catalogue.txt bad_cases REGEX "^[a-z_0-9]+ \\| ")
foreach(line IN LISTS bad_cases)
  string(REGEX MATCH "^[a-z_0-9]+" case "${line}")
  add_test(NAME bad/${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bad/run_case.sh $<TARGET_FILE:nephele>
           ${PROJECT_SOURCE_DIR} ${case})
endforeach()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bad/catalogue.txt)
