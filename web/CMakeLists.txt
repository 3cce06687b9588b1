# The browser viewer's page (nephele view, docs/viewer.md): three.js and esbuild from npm, pinned
# by package-lock.json and installed by `npm ci` into the build folder; the bundle is built here,
# never committed. Without node and npm the rest of nephele builds; `nephele view` then says the
# page is missing.
find_program(NEPHELE_NODE node)
find_program(NEPHELE_NPM npm)
if(NOT NEPHELE_NODE OR NOT NEPHELE_NPM)
  message(STATUS "nephele viewer: node or npm not found: the viewer's page (nephele view) is not built")
  return()
endif()

set(npm_dir ${CMAKE_CURRENT_BINARY_DIR}/npm)
set(page_dir ${CMAKE_CURRENT_BINARY_DIR}/page)
set(NEPHELE_VIEWER_NODE_MODULES ${npm_dir}/node_modules PARENT_SCOPE)
set(NEPHELE_VIEWER_NODE ${NEPHELE_NODE} PARENT_SCOPE)

set(sources src/main.js src/shader.js src/camera.js src/physics.js src/flags.js src/globe.js src/globe_shader.js src/frame.js src/slab.js src/textures.js
    index.html
    package.json package-lock.json
    build-page.sh)
list(TRANSFORM sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
add_custom_command(
  OUTPUT ${page_dir}/viewer.js ${page_dir}/index.html
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/build-page.sh ${CMAKE_CURRENT_SOURCE_DIR} ${npm_dir} ${page_dir}
  DEPENDS ${sources}
  COMMENT "The viewer's page: npm ci (web/package-lock.json: three, esbuild, playwright-core), esbuild web/src"
  VERBATIM)
add_custom_target(nephele_viewer_page ALL DEPENDS ${page_dir}/viewer.js ${page_dir}/index.html)
add_dependencies(nephele nephele_viewer_page)  # `nephele view` copies the page
