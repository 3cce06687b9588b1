# The library: all the real work. Header and source of each module on one line.
add_library(nephele_lib STATIC
  error.h        error.cpp
  file_io.h      file_io.cpp
  image.h        image.cpp
  netcdf_header.h netcdf_header.cpp
  metaball.h     metaball.cpp
  model.h        model.cpp
  synthesis.h    synthesis.cpp
  classify.h     classify.cpp
  max_tracker.h  max_tracker.cpp
  surface_grid.h surface_grid.cpp
  fit.h          fit.cpp
  paper_fit.h    paper_fit.cpp
  refined_fit.h  refined_fit.cpp
  overlay_mask.h overlay_mask.cpp
  progress.h     progress.cpp
  vec3.h
  bilinear.h
  camera.h       camera.cpp
  volume.h       volume.cpp
  render.h       render.cpp
  flow.h         flow.cpp
  animate.h      animate.cpp
  background.h   background.cpp
  vdb_export.h   vdb_export.cpp
  heights.h      heights.cpp
  plot.h         plot.cpp
  interrupt.h    interrupt.cpp
  limits.h       limits.cpp
  geo.h          geo.cpp
  atmosphere.h   atmosphere.cpp
  globe.h        globe.cpp
)
target_include_directories(nephele_lib PUBLIC ${PROJECT_SOURCE_DIR}/src)

# OpenVDB ships only a Find module (Debian's libopenvdb-dev); it needs boost iostreams.
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED COMPONENTS openvdb)
target_link_libraries(nephele_lib
  PUBLIC nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog TBB::tbb
  PRIVATE GDAL::GDAL PNG::PNG OpenEXR::OpenEXR tinyxml2::tinyxml2 ${OpenCV_LIBS} OpenVDB::openvdb nephele_warnings)

# Floating point keeps IEEE order and rounding everywhere: no -ffast-math or -fassociative-math,
# and no contraction into FMA (which -march=native builds would otherwise do). The same source
# then gives the same bits in every code path the compiler makes of a loop (vector body, vector
# epilogue, scalar remainder, versions for pointers that may alias), so no result can depend on
# which thread ran a piece of work. The fit's float sums keep SIMD speed through explicit lanes
# (laneSums in refined_fit.cpp); docs/reliability.md, "Determinism".
target_compile_options(nephele_lib PRIVATE -ffp-contract=off)
# The footprint and ray loops: sqrt inlined, floating point free of side effects.
set_source_files_properties(refined_fit.cpp volume.cpp render.cpp globe.cpp atmosphere.cpp PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-fno-trapping-math")
