find_package(benchmark REQUIRED)
add_executable(nephele_bench fit_bench.cpp)
target_link_libraries(nephele_bench PRIVATE nephele_lib benchmark::benchmark nephele_warnings)
target_compile_definitions(nephele_bench PRIVATE NEPHELE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(nephele_render_bench render_bench.cpp)
target_link_libraries(nephele_render_bench PRIVATE nephele_lib benchmark::benchmark nephele_warnings)
target_compile_definitions(nephele_render_bench PRIVATE NEPHELE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
