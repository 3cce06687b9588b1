# The plug-in modules: the heavy libraries (GDAL, OpenCV, OpenVDB), each behind a small C
# interface in src/nephele (io/gdal_api.h, animate/cv_api.h, io/vdb_api.h) that the library
# opens with dlopen on first use (util/module.h), so a command that needs none of them starts
# without loading them. They link their library only, never nephele_lib: the Python extension
# is loaded RTLD_LOCAL, so a module could not resolve the library's symbols from it.
# All go to one folder of the build tree, which util/module.cpp knows.
set(NEPHELE_MODULE_BUILD_DIR ${PROJECT_BINARY_DIR}/modules CACHE INTERNAL "Where the build puts nephele's modules")

function(nephele_add_module name)
  add_library(${name} MODULE ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(${name} PRIVATE -ffp-contract=off)  # as nephele_lib (docs/reliability.md)
  target_link_libraries(${name} PRIVATE nephele_warnings)
  set_target_properties(${name} PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                           LIBRARY_OUTPUT_DIRECTORY ${NEPHELE_MODULE_BUILD_DIR})
endfunction()

nephele_add_module(nephele_gdal gdal_module.cpp)
target_link_libraries(nephele_gdal PRIVATE GDAL::GDAL)

nephele_add_module(nephele_cv cv_module.cpp)
target_link_libraries(nephele_cv PRIVATE ${OpenCV_LIBS})

# OpenVDB ships only a Find module (Debian's libopenvdb-dev); it needs boost iostreams.
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED COMPONENTS openvdb)
nephele_add_module(nephele_vdb vdb_module.cpp)
target_link_libraries(nephele_vdb PRIVATE OpenVDB::openvdb)
# Default visibility: OpenVDB's header templates keep static members (a tree's type name) that
# must be one object with libopenvdb's; hidden copies leave openvdb::initialize() reading null.
set_target_properties(nephele_vdb PROPERTIES CXX_VISIBILITY_PRESET default VISIBILITY_INLINES_HIDDEN OFF)

set(NEPHELE_MODULES nephele_gdal nephele_cv nephele_vdb CACHE INTERNAL "nephele's plug-in modules")
