# The library: all the real work. Header and source of each module on one line.
add_library(nephele_lib STATIC
  # util/: the leaf layer; its headers include nothing outside util/ (scripts/check-layers.py).
  util/error.h        util/error.cpp
  util/flag_check.h   util/flag_check.cpp
  util/check.h
  util/file_io.h      util/file_io.cpp
  util/limits.h       util/limits.cpp
  util/interrupt.h    util/interrupt.cpp
  util/progress.h     util/progress.cpp
  util/plot.h         util/plot.cpp
  util/max_tracker.h  util/max_tracker.cpp
  util/vec3.h
  util/zero_alloc.h
  util/bilinear.h
  util/base64.h       util/base64.cpp
  util/module.h       util/module.cpp
  # core/: the model and the math every stage shares (Eq. 1, 6-8; the sphere; images; lattices).
  core/metaball.h     core/metaball.cpp
  core/model.h        core/model.cpp
  core/geo.h          core/geo.cpp
  core/mosaic.h       core/mosaic.cpp
  core/image.h        core/image.cpp
  core/synthesis.h    core/synthesis.cpp
  core/volume.h       core/volume.cpp
  core/noise.h        core/noise.cpp
  core/curve.h        core/curve.cpp
  # io/: files in and out, one heavy dependency each (GDAL and OpenVDB through their modules,
  # libpng, OpenEXR).
  io/gdal_api.h       io/gdal_session.h
  io/image_io.h       io/image_io.cpp
  io/georef.h         io/georef.cpp
  io/netcdf_header.h  io/netcdf_header.cpp
  io/png.h            io/png.cpp
  io/exr.h            io/exr.cpp
  io/background_file.h io/background_file.cpp
  io/mosaic_files.h   io/mosaic_files.cpp
  io/vdb_api.h
  io/vdb_export.h     io/vdb_export.cpp
  io/flow_file.h      io/flow_file.cpp
  io/colour_table.h   io/colour_table.cpp
  # fit/: from an image to metaballs (Sect. 2-3).
  fit/fit_options.h
  fit/classify.h      fit/classify.cpp
  fit/surface_grid.h  fit/surface_grid.cpp
  fit/heights.h       fit/heights.cpp
  fit/map_sector.h    fit/map_sector.cpp
  fit/background.h    fit/background.cpp
  fit/overlay_mask.h  fit/overlay_mask.cpp
  fit/detail.h        fit/detail.cpp
  fit/paper_fit.h     fit/paper_fit.cpp
  fit/refined_fit.h   fit/refined_fit.cpp
  fit/fit.h           fit/fit.cpp
  # render/: from metaballs to pictures (Eq. 3-5; the globe with its atmosphere).
  render/render_options.h render/render_options.cpp
  render/camera.h     render/camera.cpp
  render/shading.h    render/shading.cpp
  render/slab_factor.h render/slab_factor.cpp
  render/tonemap.h    render/tonemap.cpp
  render/ground.h     render/ground.cpp
  render/atmosphere.h render/atmosphere.cpp
  render/globe.h      render/globe.cpp
  render/render.h     render/render.cpp
  render/viewer_export.h render/viewer_export.cpp
  render/viewer_globe.h render/viewer_globe.cpp
  render/viewer_streams.h render/viewer_streams.cpp
  # animate/: from a sequence of models to frames (Sect. 4).
  animate/flow.h      animate/flow.cpp
  animate/cv_api.h
  animate/optical_flow.h animate/optical_flow.cpp
  animate/animate.h   animate/animate.cpp
  animate/coherent.h  animate/coherent.cpp
)
target_include_directories(nephele_lib PUBLIC ${PROJECT_SOURCE_DIR}/src)

# The bundled colour tables (data/colour_tables/, with their sources) compiled in as text.
file(READ ${PROJECT_SOURCE_DIR}/data/colour_tables/geoips-infrared.csv NEPHELE_GEOIPS_INFRARED_CSV)
configure_file(io/colour_tables_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/colour_tables_data.cpp @ONLY)
target_sources(nephele_lib PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/colour_tables_data.cpp)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/colour_tables/geoips-infrared.csv)

target_link_libraries(nephele_lib
  PUBLIC nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog TBB::tbb
  PRIVATE PNG::PNG ZLIB::ZLIB OpenEXR::OpenEXR tinyxml2::tinyxml2 nephele_warnings
  # util/module.cpp opens the modules of src/modules (GDAL, OpenCV, OpenVDB) with dlopen.
  PUBLIC ${CMAKE_DL_LIBS})
# The modules are built with the library, so that everything linking it finds them.
add_dependencies(nephele_lib ${NEPHELE_MODULES})
# Where util/module.cpp looks after $NEPHELE_MODULE_DIR and its own folder (this file only, so
# that the path does not enter every compile command).
set_property(SOURCE util/module.cpp APPEND PROPERTY COMPILE_DEFINITIONS
             NEPHELE_MODULE_BUILD_DIR="${NEPHELE_MODULE_BUILD_DIR}")

# Floating point keeps IEEE order and rounding everywhere: no -ffast-math or -fassociative-math,
# and no contraction into FMA (which -march=native builds would otherwise do). The same source
# then gives the same bits in every code path the compiler makes of a loop (vector body, vector
# epilogue, scalar remainder, versions for pointers that may alias), so no result can depend on
# which thread ran a piece of work. The fit's float sums keep SIMD speed through explicit lanes
# (laneSums in refined_fit.cpp); docs/reliability.md, "Determinism".
target_compile_options(nephele_lib PRIVATE -ffp-contract=off)
# The footprint and ray loops: sqrt inlined, floating point free of side effects.
set_source_files_properties(fit/refined_fit.cpp core/volume.cpp render/render.cpp render/globe.cpp render/atmosphere.cpp PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-fno-trapping-math")
