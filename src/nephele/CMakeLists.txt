# The library: all the real work. Header and source of each module on one line.
add_library(nephele_lib STATIC
  error.h        error.cpp
  file_io.h      file_io.cpp
  image.h        image.cpp
  metaball.h     metaball.cpp
  model.h        model.cpp
  synthesis.h    synthesis.cpp
  classify.h     classify.cpp
  max_tracker.h  max_tracker.cpp
  fit.h          fit.cpp
  paper_fit.h    paper_fit.cpp
  overlay_mask.h overlay_mask.cpp
  progress.h     progress.cpp
)
target_include_directories(nephele_lib PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(nephele_lib
  PUBLIC nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog TBB::tbb
  PRIVATE GDAL::GDAL PNG::PNG nephele_warnings)
