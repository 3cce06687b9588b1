# The CLI: parse, validate, call one library function, write the result.
add_executable(nephele
  main.cpp
  huge_pages.h huge_pages.cpp
  commands.h
  common_flags.h common_flags.cpp
  fit_command.cpp
  render_command.cpp
  animate_command.cpp
  background_command.cpp
  mosaic_command.cpp
  export_command.cpp
  mask_command.cpp
  demo_command.cpp
  view_command.cpp
)
target_link_libraries(nephele PRIVATE nephele_lib CLI11::CLI11 nephele_warnings)
target_compile_definitions(nephele PRIVATE
  NEPHELE_VERSION="${PROJECT_VERSION}"
  NEPHELE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  NEPHELE_VIEWER_PAGE_DIR="${PROJECT_BINARY_DIR}/web/page")
